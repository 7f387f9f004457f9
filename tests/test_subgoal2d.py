"""The 2D sub-goal rules against hand-worked cases from the paper's figures (Fig. 3-6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.shapes import Circle, Ellipse, Polygon, Rectangle
from planner.subgoal import rules as subgoal_rules
from planner.subgoal.rules2d import (
    hull,
    paper_curve,
    paper_polygon,
    paper_rectangle,
    polygon_candidates,
    tangent_indices,
)

RECT = Rectangle(center=(5.0, 5.0), size=(4.0, 2.0))  # O1 (3,4), O2 (7,4), O3 (7,6), O4 (3,6)


def _p(*xy):
    return np.array(xy, float)


def test_fig3a_nearest_vertex_of_first_edge():
    # SF enters the bottom edge near O2 = (7, 4) and O2 -> F clears the rectangle: path S O2 F.
    s, f = _p(6.2, 0.0), _p(7.2, 10.0)
    sub = paper_rectangle(RECT, s, f, None, 0.0)
    np.testing.assert_allclose(sub, [7.0, 4.0])


def test_fig3b_second_vertex_when_o2f_still_hits():
    # Both diagonals cross SF; O2 is nearer P; O2 -> F crosses the rectangle: path S O2 O3 F.
    s, f = _p(6.0, 0.0), _p(6.5, 10.0)
    sub = paper_rectangle(RECT, s, f, None, 0.0)
    np.testing.assert_allclose(sub, [[7.0, 4.0], [7.0, 6.0]])


def test_fig3c_diagonal_test_overrides_the_nearer_vertex():
    # SF enters near O1 = (3, 4) but leaves by the right edge: only O2O4 crosses SF, so O2.
    s, f = _p(0.0, 2.1), _p(10.5, 7.8)
    sub = paper_rectangle(RECT, s, f, None, 0.0)
    np.testing.assert_allclose(sub, [7.0, 4.0])


def test_rectangle_subgoal_is_outside_the_grown_rectangle():
    s, f = _p(6.2, 0.0), _p(7.2, 10.0)
    sub = np.atleast_2d(paper_rectangle(RECT, s, f, None, 0.5))
    assert np.all(RECT.signed_distance(sub) >= 0.5 - 1e-9)


def test_fig4a_trapezoid_ellipse_rule_picks_the_smaller_focal_sum():
    trap = Polygon(points=((2.0, 0.0), (8.0, 0.0), (6.0, 3.0), (4.0, 3.0)))
    s, f = _p(1.0, -10.0), _p(9.0, 3.0)
    sub = paper_polygon(trap, s, f, None, 0.0)
    cost = {v: np.linalg.norm(_p(*v) - s) + np.linalg.norm(f - _p(*v)) for v in [(2.0, 0.0), (8.0, 0.0)]}
    assert min(cost, key=cost.get) == (8.0, 0.0)
    np.testing.assert_allclose(sub, [8.0, 0.0])


def test_fig4b_triangle_second_vertex():
    # (0,0) has the smaller |Sv| + |vF| (Theorems 3.1/3.2); (0,0) -> F enters the triangle,
    # so the other end (3, 5) of the edge at (0,0) follows.
    tri = Polygon(points=((0.0, 0.0), (6.0, 0.0), (3.0, 5.0)))
    sub = paper_polygon(tri, _p(-1.0, -4.0), _p(5.0, 6.0), None, 0.0)
    np.testing.assert_allclose(sub, [[0.0, 0.0], [3.0, 5.0]], atol=1e-9)


def test_fig5_theorem_vertex_inside_the_ellipse_is_better():
    # Fig. 5: with foci S, F and O1 on the ellipse, a vertex O2 inside it has the smaller sum.
    s, f = _p(0.0, 0.0), _p(10.0, 0.0)
    o1 = _p(5.0, 3.0)
    o2 = _p(6.0, 2.0)
    total = np.linalg.norm(o1 - s) + np.linalg.norm(f - o1)
    assert np.linalg.norm(o2 - s) + np.linalg.norm(f - o2) < total
    tri = Polygon(points=((4.0, -1.0), (6.0, 2.0), (5.0, 3.0)))
    # SF crosses the edge (4,-1)-(6,2); between its ends the rule keeps the smaller focal sum.
    sub = paper_polygon(tri, s, f, None, 0.0)
    ends = [_p(4.0, -1.0), _p(6.0, 2.0)]
    best = min(ends, key=lambda v: np.linalg.norm(v - s) + np.linalg.norm(f - v))
    np.testing.assert_allclose(np.atleast_2d(sub)[0], best)


def test_fig6a_circle_tangent_intersection():
    circle = Circle(center=(5.0, 0.0), radius=2.0)
    s, f = _p(0.0, 0.0), _p(10.0, 0.0)
    sub = paper_curve(circle, s, f, None, 0.0)
    y = 5.0 * math.tan(math.asin(2.0 / 5.0))
    assert sub[0] == pytest.approx(5.0, abs=0.02)
    assert abs(sub[1]) == pytest.approx(y, abs=0.02)


def test_fig6a_circle_takes_the_shorter_side():
    circle = Circle(center=(5.0, -0.7), radius=2.0)
    sub = paper_curve(circle, _p(0.0, 0.0), _p(10.0, 0.0), None, 0.3)
    assert sub[1] > 0
    # S -> P and P -> F keep the margin from the circle.
    for a, b in ((_p(0.0, 0.0), sub), (sub, _p(10.0, 0.0))):
        ts = np.linspace(0, 1, 400)[:, None]
        assert circle.signed_distance(a + ts * (b - a)).min() >= 0.3 - 1e-6


def test_fig6b_ellipse_tangent_intersection_is_outside_and_symmetric():
    ell = Ellipse(center=(5.0, 0.0), axes=(2.0, 1.0), yaw=0.0)
    sub = paper_curve(ell, _p(0.0, 0.0), _p(10.0, 0.0), None, 0.0)
    assert sub[0] == pytest.approx(5.0, abs=0.02)
    assert ell.signed_distance(sub[None, :])[0] > 0


@pytest.mark.parametrize(
    "obstacle",
    [
        RECT,
        Circle((5.0, 5.0), 2.0),
        Ellipse((5.0, 5.0), (3.0, 1.0), 30.0),
        Polygon(((3.0, 3.0), (8.0, 4.0), (4.0, 7.0))),
    ],
)
@pytest.mark.parametrize("margin", [0.0, 0.5])
def test_hull_circumscribes_the_grown_obstacle(obstacle, margin):
    h = hull(obstacle, margin)
    # every hull edge keeps the margin
    a, b = h, np.roll(h, -1, axis=0)
    ts = np.linspace(0, 1, 50)
    pts = (a[:, None, :] + ts[None, :, None] * (b - a)[:, None, :]).reshape(-1, 2)
    assert obstacle.signed_distance(pts).min() >= margin - 1e-9
    # and hugs it: no hull vertex far from the grown boundary
    assert obstacle.signed_distance(h).max() <= margin + 0.2 * max(1.0, margin) + 0.25


def test_candidates_are_both_sides_and_end_in_view_of_f():
    s, f = _p(5.0, 0.0), _p(5.0, 10.0)
    chains = subgoal_rules.candidates(RECT, s, f, 0.1)
    assert len(chains) == 2
    ends = sorted(float(np.atleast_2d(c)[-1][0]) for c in chains)
    assert ends[0] < 3.0 and ends[1] > 7.0
    for c in chains:
        end = np.atleast_2d(c)[-1]
        ts = np.linspace(0, 1, 200)[:, None]
        assert RECT.signed_distance(end + ts * (f - end)).min() >= 0.1 - 1e-9


def test_tangents_from_inside_are_empty_and_candidates_fall_back_to_all_vertices():
    h = hull(RECT, 0.0)
    assert tangent_indices(h, _p(5.0, 5.0)) == []
    assert len(polygon_candidates(h, _p(5.0, 5.0), _p(20.0, 5.0))) == len(h)


def test_every_2d_class_has_a_rule():
    rules = subgoal_rules.registered()
    for cls in (Rectangle, Polygon, Circle, Ellipse):
        assert cls in rules and rules[cls].paper is not None
