"""IFDS: the modulated flow keeps off a sphere and reaches the target."""

import numpy as np

from planner.baselines.ifds import IfdsParams, modulated_velocity, streamline
from planner.shapes import Sphere


def test_flow_is_straight_without_obstacles():
    v = modulated_velocity(np.array([0.0, 0, 0]), np.array([10.0, 0, 0]), [], np.array([]), 0.0, IfdsParams())
    assert np.allclose(v, [1, 0, 0])


def test_flow_has_no_inward_component_on_the_surface():
    s = Sphere((5.0, 0.0, 0.0), 2.0)
    p = np.array([3.0, 0.01, 0.0])
    v = modulated_velocity(p, np.array([10.0, 0, 0]), [s], np.array([2.0]), 0.0, IfdsParams())
    normal = (p - np.array(s.center)) / np.linalg.norm(p - np.array(s.center))
    assert v @ normal > -1e-3


def test_streamline_passes_a_sphere():
    s = Sphere((5.0, 0.0, 0.0), 2.0)
    line = streamline(np.array([0.0, 0.1, 0]), np.array([10.0, 0, 0]), [s], 0.0, None, IfdsParams(step=0.05))
    assert line is not None and np.allclose(line[-1], [10, 0, 0])
    assert s.signed_distance(line).min() >= -1e-3
