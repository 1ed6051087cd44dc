"""Reframing and growing a map: the same cells on the same lattice, a different window."""

from __future__ import annotations

import numpy as np
import pytest

import sogm

MODELS = {"obstacle": (-0.4, 0.85), "corner": (-0.2, 0.6)}


def _mapped_grid() -> sogm.SemanticGrid:
    grid = sogm.SemanticGrid(40, 30, 0.05, origin=(-1.0, -0.75))
    rng = np.random.default_rng(3)
    for _ in range(10):
        angles = rng.uniform(0, 2 * np.pi, 60)
        reach = rng.uniform(0.1, 0.6, 60)
        ends = np.column_stack([reach * np.cos(angles), reach * np.sin(angles)])
        grid.integrate_scan((0.0, 0.0), ends, rng.random(60) < 0.7, MODELS)
    return grid


def test_a_window_beyond_the_map_keeps_its_cells_in_place_and_the_rest_unknown() -> None:
    grid = _mapped_grid()
    window = grid.reframe(-10, 5, 70, 20)
    assert window.shape == (20, 70, 3) and window.layers == grid.layers
    assert window.resolution == grid.resolution
    np.testing.assert_allclose(window.origin, (-1.5, -0.5), atol=1e-12)
    # Rows 5..25 and columns 0..40 of the map sit at rows 0..20 and columns 10..50.
    np.testing.assert_array_equal(window.log_odds[:, 10:50], grid.log_odds[5:25])
    np.testing.assert_array_equal(window.counts[:, 10:50], grid.counts[5:25])
    assert not window.counts[:, :10].any() and not window.counts[:, 50:].any()
    # The same world points read the same probabilities in both.
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-1.0, 1.0, 200), rng.uniform(-0.5, 0.5, 200)])
    np.testing.assert_array_equal(window.probabilities_at(points), grid.probabilities_at(points))
    # Inside the map it is cropping.
    assert grid.reframe(3, 4, 10, 7) == grid.crop(3, 4, 10, 7)


def test_a_grown_map_maps_on_as_a_large_map_from_the_start() -> None:
    small = sogm.SemanticGrid(40, 30, 0.05)
    large = small.reframe(-30, -30, 150, 90)
    rng = np.random.default_rng(1)
    # The robot drives from the middle of the small map to beyond its right edge.
    for x in np.linspace(1.0, 3.5, 12):
        position = np.array([x, 0.75])
        angles = rng.uniform(0, 2 * np.pi, 80)
        ends = position + 0.5 * np.column_stack([np.cos(angles), np.sin(angles)])
        hits = rng.random(80) < 0.6
        small = small.grown_to_cover([position], margin=0.5)
        small.integrate_scan(position, ends, hits, MODELS)
        large.integrate_scan(position, ends, hits, MODELS)
    # The grown map is the part of the large one that was ever needed, cell for cell
    # (its origin is the large map's cell corner, up to that sum's rounding).
    ox, oy = large.world_to_cell([small.cell_to_world([[0, 0]])[0]])[0]
    part = large.crop(int(ox), int(oy), small.width, small.height)
    np.testing.assert_array_equal(small.log_odds, part.log_odds)
    np.testing.assert_array_equal(small.counts, part.counts)
    np.testing.assert_allclose(small.origin, part.origin, atol=1e-12)
    assert small.width > 40 and small.counts[..., 2].sum() == large.counts[..., 2].sum()


def test_covering_what_the_map_covers_gives_an_equal_copy() -> None:
    grid = _mapped_grid()
    same = grid.grown_to_cover([[0.0, 0.0], [0.9, 0.7]], margin=0.02)
    assert same == grid and same is not grid


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda g: g.reframe(0, 0, 0, 3), "window"),
        (lambda g: g.reframe(2**63 - 1, 0, 2, 1), "window"),
        (lambda g: g.reframe(0, 0, 2**20, 2**20), "limit"),
        (lambda g: g.grown_to_cover([[0.0, 0.0]], margin=-1.0), "margin"),
        (lambda g: g.grown_to_cover([[0.0, 0.0]], margin=float("nan")), "margin"),
        (lambda g: g.grown_to_cover([[0.0, np.inf]]), "points"),
        (lambda g: g.grown_to_cover([[1e9, 0.0]]), "points/margin: .* need"),
        (lambda g: g.grown_to_cover([[0.0, 0.0]], margin=1e12), "points/margin"),
        (lambda g: g.grown_to_cover([0.0, 0.0]), "points"),
    ],
)
def test_windows_that_cannot_be_made_are_refused_by_name(call, match: str) -> None:
    grid = _mapped_grid()
    before = grid.copy()
    with pytest.raises(sogm.InvalidArgumentError, match=match):
        call(grid)
    assert grid == before
