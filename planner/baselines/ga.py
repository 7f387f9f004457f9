"""A genetic algorithm over grid waypoint sequences, the paper's Sec. 5.2.1 baseline.

In the spirit of the paper's ref. [28] (Korayem et al.): an individual is a
fixed number of intermediate waypoints on the grid's nodes between start and
goal; its cost is

    length + w_collision * (length of the path inside obstacles) + w_smooth * (sum of turn angles)

and the population evolves by tournament selection, one-point crossover on
the waypoint sequence, Gaussian mutation of single waypoints whose spread
shrinks over the generations (the dynamic mutation that keeps early search
wide and late search fine), and elitism. Everything per generation is one
vectorised numpy evaluation of the whole population.

The collision term samples each segment at half-cell spacing and looks the
margin up at the nearest grid node; a sample counts as inside when that
margin is below half a cell diagonal, which is conservative (the true
distance can differ from the node's by at most that much). The best
individual is still only a candidate: the caller certifies it with the
collision world, and a GA that ran out of generations while still touching
an obstacle is reported as `Status.INVALID`, as the issue requires.

Runs repeat: the generator is seeded (`seed`, 0 by default).
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from planner.baselines.grid import OccupancyGrid, rasterise
from planner.result import PlanResult, PlanStats
from planner.scene import Scene

NAME = "ga"


def _costs(
    genomes: np.ndarray,
    grid: OccupancyGrid,
    start: np.ndarray,
    goal: np.ndarray,
    w_collision: float,
    w_smooth: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Cost and in-obstacle length of each individual; genomes are node indices (P, K, dim)."""
    pop = genomes.shape[0]
    pts = grid.point_of(genomes)
    paths = np.concatenate(
        [np.broadcast_to(start, (pop, 1, start.size)), pts, np.broadcast_to(goal, (pop, 1, goal.size))],
        axis=1,
    )
    seg = np.diff(paths, axis=1)  # (P, K+1, dim)
    seg_len = np.linalg.norm(seg, axis=2)
    length = seg_len.sum(axis=1)

    samples = int(min(256, max(2, np.ceil(seg_len.max() / (0.5 * grid.resolution)))))
    t = (np.arange(samples) + 0.5) / samples
    probe = paths[:, :-1, None, :] + t[None, None, :, None] * seg[:, :, None, :]
    margin = grid.margin_at(probe.reshape(-1, start.size)).reshape(pop, -1, samples)
    inside = margin < 0.5 * grid.resolution * np.sqrt(grid.dim)
    collision = (inside.mean(axis=2) * seg_len).sum(axis=1)

    # Turn angle at each interior vertex (0 where a segment has no length).
    a, b = seg[:, :-1], seg[:, 1:]
    na, nb = np.linalg.norm(a, axis=2), np.linalg.norm(b, axis=2)
    ok = (na > 0) & (nb > 0)
    cos = np.einsum("pkd,pkd->pk", a, b) / np.where(ok, na * nb, 1.0)
    turns = np.where(ok, np.arccos(np.clip(cos, -1.0, 1.0)), 0.0).sum(axis=1)
    return length + w_collision * collision + w_smooth * turns, collision


def plan_ga(
    scene: Scene,
    population: int = 100,
    generations: int = 300,
    waypoints: int | None = None,
    resolution: float = 1.0,
    seed: int = 0,
    crossover_rate: float = 0.9,
    mutation_rate: float = 0.2,
    elite: int = 2,
    tournament: int = 3,
    w_collision: float = 100.0,
    w_smooth: float = 0.5,
) -> PlanResult:
    """Evolve `population` individuals of `waypoints` grid waypoints for `generations` generations."""
    t0 = perf_counter()
    rng = np.random.default_rng(seed)
    grid = rasterise(scene, resolution)
    start, goal = scene.start_point, scene.goal_point
    dim = scene.dim
    k = waypoints if waypoints is not None else (6 if dim == 2 else 8)
    upper = np.asarray(grid.shape) - 1
    span = float(np.linalg.norm(goal - start)) / resolution  # in cells

    def clip(g: np.ndarray) -> np.ndarray:
        return np.clip(g, 0, upper)

    # Initial population: evenly spaced along start -> goal, scattered with
    # spreads from a few cells up to half the start-goal distance.
    frac = (np.arange(1, k + 1) / (k + 1))[:, None]
    line = ((start + frac * (goal - start)) - grid.origin) / resolution
    spread = rng.uniform(0.02, 0.5, size=(population, 1, 1)) * span
    genomes = clip(np.rint(line[None] + rng.normal(size=(population, k, dim)) * spread).astype(int))

    cost, collision = _costs(genomes, grid, start, goal, w_collision, w_smooth)
    history = []
    for gen in range(generations):
        order = np.argsort(cost, kind="stable")
        history.append(float(cost[order[0]]))
        elites = genomes[order[:elite]]

        # Tournament selection of two parents per child.
        n_child = population - elite
        entrants = rng.integers(0, population, size=(2, n_child, tournament))
        winners = np.take_along_axis(entrants, np.argmin(cost[entrants], axis=2)[..., None], axis=2)[..., 0]
        mum, dad = genomes[winners[0]], genomes[winners[1]]

        # One-point crossover on the waypoint sequence.
        cut = rng.integers(1, k + 1, size=n_child) if k > 1 else np.full(n_child, 1)
        take_dad = (np.arange(k)[None, :] >= cut[:, None]) & (rng.random(n_child) < crossover_rate)[:, None]
        children = np.where(take_dad[..., None], dad, mum)

        # Gaussian mutation, its spread shrinking from a quarter of the span to one cell.
        sigma = max(1.0, 0.25 * span * (1.0 - gen / generations) ** 2)
        mutate = rng.random((n_child, k)) < mutation_rate
        step = np.rint(rng.normal(size=(n_child, k, dim)) * sigma).astype(int)
        children = clip(children + np.where(mutate[..., None], step, 0))

        genomes = np.concatenate([elites, children])
        cost, collision = _costs(genomes, grid, start, goal, w_collision, w_smooth)

    best = int(np.argmin(cost))
    pts = [start, *grid.point_of(genomes[best]), goal]
    path = [pts[0]] + [p for prev, p in zip(pts, pts[1:]) if not np.allclose(p, prev)]
    if len(path) == 1:
        path.append(goal)
    elapsed = perf_counter() - t0
    stats = PlanStats(
        expansions=population * (generations + 1),
        extra={
            "population": population,
            "generations": generations,
            "waypoints": k,
            "seed": seed,
            "best_cost": float(cost[best]),
            "collision_length": float(collision[best]),
            "cost_history": history[:: max(1, generations // 20)],
        },
    )
    return PlanResult.from_path(path, NAME, elapsed, stats=stats)
