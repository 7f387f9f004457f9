"""Benchmarks and the results report (paper Sec. 5).

- `timing`: scene folders (bundled, optional shared) and one cold timed plan;
- `bench`: methods x scenes -> rows -> table; `scaling`: time against obstacle count;
- `results_doc`, `results_figures`: docs/results.md and its figures; `command`: `planner bench`.
"""
