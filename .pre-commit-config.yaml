# `pre-commit install` once; the same checks as pyproject.toml's [tool.ruff] and [tool.mypy].
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff
        args: [--fix]
      - id: ruff-format
  - repo: https://github.com/pre-commit/mirrors-mypy
    rev: v1.19.1
    hooks:
      - id: mypy
        args: [--config-file=pyproject.toml]
        files: ^(planner|companion)/
        additional_dependencies: [numpy>=1.24]
