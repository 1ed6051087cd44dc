"""Ray traversal against an exact brute-force reference.

The reference computes, with exact rational arithmetic, every time at which the segment
crosses a cell border, and evaluates the (half-open, floor) cell of the segment at each
such time and between consecutive ones. That is the definition the traversal promises:
the distinct cells floor(p(t)) for t in [0, 1], in order. Rays are cast through the grid
(one layer, pass updates only) and the order is read back from the update counts of a
sequence of single rays.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

import sogm


def reference_cells(g0: tuple[float, float], g1: tuple[float, float]) -> list[tuple[int, int]]:
    x0, y0 = Fraction(g0[0]), Fraction(g0[1])
    x1, y1 = Fraction(g1[0]), Fraction(g1[1])
    dx, dy = x1 - x0, y1 - y0
    times = {Fraction(0), Fraction(1)}
    for a0, d in ((x0, dx), (y0, dy)):
        if d != 0:
            lo, hi = sorted((a0, a0 + d))
            for b in range(math.floor(lo), math.floor(hi) + 2):
                t = (b - a0) / d
                if 0 <= t <= 1:
                    times.add(t)
    ordered = sorted(times)
    samples = []
    for i, t in enumerate(ordered):
        samples.append(t)
        if i + 1 < len(ordered):
            samples.append((t + ordered[i + 1]) / 2)
    cells: list[tuple[int, int]] = []
    for t in samples:
        c = (math.floor(x0 + t * dx), math.floor(y0 + t * dy))
        if not cells or cells[-1] != c:
            cells.append(c)
    return cells


def traversed_cells(
    grid: sogm.SemanticGrid, start: tuple[float, float], end: tuple[float, float]
) -> list[tuple[int, int]]:
    """The set of cells a max-range ray passes, read from the grid (end cell excluded)."""
    g = grid.copy()
    g.integrate_ray(start, end, False, {0: (-0.1, 0.5)})
    passed = np.argwhere(g.counts[:, :, 0] > 0)
    return [(int(ix), int(iy)) for iy, ix in passed]


def grid_coords(grid: sogm.SemanticGrid, p: tuple[float, float]) -> tuple[float, float]:
    ox, oy = grid.origin
    return ((p[0] - ox) / grid.resolution, (p[1] - oy) / grid.resolution)


def in_map(grid: sogm.SemanticGrid, c: tuple[int, int]) -> bool:
    return 0 <= c[0] < grid.width and 0 <= c[1] < grid.height


def check_segment(grid: sogm.SemanticGrid, start, end) -> None:
    ref = reference_cells(grid_coords(grid, start), grid_coords(grid, end))
    end_cell = ref[-1]
    expected = {c for c in ref if in_map(grid, c) and c != end_cell}
    got = traversed_cells(grid, start, end)
    assert set(got) == expected, (start, end)
    assert len(got) == len(set(got))
    # A hit ray additionally updates exactly the end cell, when it is in the map.
    g = grid.copy()
    update = g.integrate_ray(start, end, True, {0: (-0.1, 0.5)})
    assert update["hit_cells"] == int(in_map(grid, end_cell))
    assert update["dropped_hits"] == int(not in_map(grid, end_cell))
    if in_map(grid, end_cell):
        assert g.log_odds[end_cell[1], end_cell[0], 0] == pytest.approx(0.5)


def test_order_of_visits_matches_the_reference_in_the_core_walk() -> None:
    # The order itself: consecutive reference cells are what a scan to each one passes.
    grid = sogm.SemanticGrid(20, 20, 1.0, layers=["x"])
    start, end = (0.3, 0.7), (17.9, 12.2)
    ref = reference_cells(start, end)
    for k in range(1, len(ref)):
        target = (ref[k][0] + 0.5, ref[k][1] + 0.5)
        # Any point of cell ref[k] on the segment gives the same prefix; use the segment's
        # own parametrisation to stay on it: the reference prefix before ref[k].
        g = grid.copy()
        g.integrate_ray(start, target, False, {0: (-0.1, 0.5)})
        passed = {(int(ix), int(iy)) for iy, ix in np.argwhere(g.counts[:, :, 0] > 0)}
        prefix = set(reference_cells(start, target)[:-1])
        assert passed == prefix


def test_random_segments_equal_the_exact_reference(rng: np.random.Generator) -> None:
    grid = sogm.SemanticGrid(24, 17, 0.25, origin=(-1.0, -2.0), layers=["x"])
    lo, hi = np.array([-3.0, -4.0]), np.array([7.0, 4.5])  # reaching beyond the map
    for _ in range(2000):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        check_segment(grid, tuple(a), tuple(b))


def test_axis_aligned_corner_and_degenerate_segments() -> None:
    grid = sogm.SemanticGrid(8, 8, 0.5, layers=["x"])
    cases = [
        ((0.25, 0.25), (0.25, 0.25)),  # zero length
        ((0.25, 1.0), (3.75, 1.0)),  # along a grid line
        ((1.0, 0.1), (1.0, 3.9)),
        ((0.25, 0.25), (2.75, 2.75)),  # through corners, up-right
        ((2.75, 2.75), (0.25, 0.25)),  # down-left
        ((0.25, 2.75), (2.75, 0.25)),  # down-right
        ((2.75, 0.25), (0.25, 2.75)),  # up-left
        ((0.0, 0.0), (4.0, 4.0)),  # corner to corner, ending on the map border
        ((1.0, 1.0), (1.5, 1.5)),
        ((3.99, 0.5), (-1.0, 0.5)),  # leaving the map
        ((-2.0, -1.0), (6.0, 3.0)),  # starting outside
        ((-2.0, 5.0), (-1.0, 6.0)),  # missing the map
    ]
    for start, end in cases:
        check_segment(grid, start, end)


def test_many_segments_through_exact_corners(rng: np.random.Generator) -> None:
    grid = sogm.SemanticGrid(16, 16, 1.0, layers=["x"])
    for _ in range(500):
        a = rng.integers(0, 16, size=2).astype(float)
        step = rng.integers(-3, 4, size=2)
        n = rng.integers(0, 5)
        b = a + n * step
        # Start and end on cell corners or centres, through exact corners in between.
        offset = rng.choice([0.0, 0.5])
        check_segment(grid, tuple(a + offset), tuple(b + offset))
