"""Tightening: vertices slide to shorter positions the collision world accepts."""

import math

import numpy as np

from planner.collision import CollisionWorld
from planner.geometry import path_length
from planner.refine.tighten import tighten, tighten_path
from planner.shapes import Box, Sphere
from planner.subgoal.helpers3d import edge_lines


def test_vertex_on_box_edge_slides_to_theorem_41_optimum():
    box = Box((10.0, 0.0, 2.0), (4.0, 4.0, 4.0))
    world = CollisionWorld([box], 0.0, 3)
    margin = 1e-4
    path = np.array([[0.0, -1.0, 0.0], [8.0 - margin, 2.0 + margin, 3.5], [14.0, 4.0, 3.0]])
    assert world.path_free(path)
    out = tighten(world, path, lines_for=edge_lines([box], margin))
    assert world.path_free(out)
    assert path_length(out) < path_length(path)
    zs = np.linspace(0, 4, 4001)
    best = min(
        np.linalg.norm(path[0] - [8 - margin, 2 + margin, z])
        + np.linalg.norm([8 - margin, 2 + margin, z] - path[2])
        for z in zs
    )
    assert path_length(out) <= best + 1e-3


def test_path_round_a_sphere_approaches_the_great_circle():
    sphere = Sphere((20.0, 20.0, 5.0), 3.0)
    world = CollisionWorld([sphere], 0.0, 3)
    r = 3.0 / math.cos(math.radians(45))  # a coarse detour: one corner over the circumscribed square
    path = np.array([[5.0, 20.0, 5.0], [20.0, 20.0 + r, 5.0], [35.0, 20.0, 5.0]])
    assert world.path_free(path)
    out = tighten_path(world, path, 1e-4)
    d, rho = 15.0, 3.0
    exact = 2 * math.sqrt(d * d - rho * rho) + rho * (math.pi - 2 * math.acos(rho / d))
    assert world.path_free(out)
    assert exact - 1e-6 <= path_length(out) < path_length(path)
    assert path_length(out) <= exact * 1.002


def test_free_chord_collapses_to_straight_line():
    world = CollisionWorld([], 0.0, 2)
    out = tighten(world, np.array([[0.0, 0.0], [5.0, 3.0], [10.0, 0.0]]))
    assert abs(path_length(out) - 10.0) < 1e-6
