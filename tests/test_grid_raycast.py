"""Ray casting on a layer (OctoMap's castRay): closed-form distances, the unknown-cell
rule, a sampling reference, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

import sogm


@pytest.fixture
def room() -> sogm.SemanticGrid:
    """1 m x 1 m at 1 cm: a wall along row 50, free floor observed below row 40."""
    g = sogm.SemanticGrid(100, 100, 0.01)
    xs = np.arange(100)
    g.add_log_odds(xs, np.full(100, 50), "obstacle", 2.0)
    for row in range(40):
        g.add_log_odds(xs, np.full(100, row), "obstacle", -1.0)
    return g


def test_distances_and_the_unknown_rule_in_closed_form(room: sogm.SemanticGrid) -> None:
    up, down, right = [0.0, 1.0], [0.0, -1.0], [1.0, 0.0]
    r = room.cast_rays([0.505, 0.205], [up, down, right], max_range=2.0)
    # Up: the first never-observed cell is row 40, entered at y = 0.40.
    assert r["unknown"].tolist() == [True, False, False]
    assert r["hit"].tolist() == [False, False, False]
    np.testing.assert_array_equal(r["cell"], [[50, 40], [-1, -1], [-1, -1]])
    np.testing.assert_allclose(r["distance"], [0.195, 0.205, 0.495], atol=1e-12)
    np.testing.assert_allclose(r["point"], [[0.505, 0.40], [0.505, 0.0], [1.0, 0.205]], atol=1e-12)
    # Ignoring unknown cells, the ray reaches the wall at y = 0.50.
    r = room.cast_rays([0.505, 0.205], [up], max_range=2.0, ignore_unknown=True)
    assert r["hit"].tolist() == [True]
    np.testing.assert_array_equal(r["cell"], [[50, 50]])
    np.testing.assert_allclose(r["distance"], [0.295], atol=1e-12)
    # Too short to reach it: free, checked to max_range.
    r = room.cast_rays([0.505, 0.205], [up], max_range=0.1, ignore_unknown=True)
    assert not r["hit"][0] and r["distance"][0] == pytest.approx(0.1)
    # Any range, however long, gives the same answer (the walk ends past the map).
    for huge in (1e6, 1e300, 1.7e308):
        r = room.cast_rays([0.505, 0.205], [[0.3, 1.0]], huge, ignore_unknown=True)
        near = room.cast_rays([0.505, 0.205], [[0.3, 1.0]], 2.0, ignore_unknown=True)
        assert r["hit"][0] and r["distance"][0] == pytest.approx(near["distance"][0], rel=1e-12)
    # A threshold above the wall's probability (sigmoid(2) = 0.88) lets the ray through.
    r = room.cast_rays([0.505, 0.205], [up], 2.0, threshold=0.9, ignore_unknown=True)
    assert not r["hit"][0] and r["distance"][0] == pytest.approx(0.795)


def test_random_rays_stop_at_the_first_sampled_occupied_cell(rng) -> None:
    g = sogm.SemanticGrid(60, 40, 0.05, origin=(-1.0, 0.5))
    occupied = rng.random((40, 60)) < 0.05
    iy, ix = np.nonzero(occupied)
    g.add_log_odds(ix, iy, "corner", 2.0)
    iy, ix = np.nonzero(~occupied)
    g.add_log_odds(ix, iy, "corner", -1.0)
    origins = rng.uniform([-1.0, 0.5], [2.0, 2.5], size=(200, 2))
    angles = rng.uniform(0, 2 * np.pi, size=200)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    r = g.cast_rays(origins, dirs, max_range=3.0, layer="corner")
    assert r["hit"].sum() > 100 and not r["unknown"].any()
    # Reference: sample every ray at 0.05 mm and take the first occupied cell.
    t = np.linspace(0.0, 3.0, 60_001)
    for k in range(200):
        pts = origins[k] + t[:, None] * dirs[k]
        cells = np.floor((pts - np.array([-1.0, 0.5])) / 0.05).astype(int)
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < 60) & (cells[:, 1] >= 0) & (cells[:, 1] < 40)
        stop = np.zeros(len(t), bool)
        stop[inside] = occupied[cells[inside, 1], cells[inside, 0]]
        if stop.any():
            first = np.argmax(stop)
            assert r["hit"][k]
            np.testing.assert_array_equal(r["cell"][k], cells[first])
            assert t[first] - 1e-4 <= r["distance"][k] <= t[first] + 1e-9
        else:
            assert not r["hit"][k]


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"directions": [[0.0, 0.0]]}, sogm.InvalidArgumentError, "directions"),
        ({"directions": [1.0, 0.0]}, sogm.InvalidArgumentError, r"directions.*\(n, 2\)"),
        ({"origins": [[0.1, 0.1]] * 2}, sogm.InvalidArgumentError, "origins"),
        ({"origins": [np.nan, 0.1]}, sogm.InvalidArgumentError, "origins"),
        ({"origins": [1e300, 0.1]}, sogm.InvalidArgumentError, "origins.*within"),
        ({"max_range": -1.0}, sogm.InvalidArgumentError, "max_range"),
        ({"threshold": 1.5}, sogm.InvalidArgumentError, "threshold"),
        ({"layer": "walls"}, sogm.UnknownLayerError, "walls"),
    ],
)
def test_bad_rays_are_refused(room: sogm.SemanticGrid, kwargs, error, match) -> None:
    call = {"origins": [0.5, 0.2], "directions": [[1.0, 0.0]] * 3, "max_range": 1.0, **kwargs}
    with pytest.raises(error, match=match):
        room.cast_rays(**call)
