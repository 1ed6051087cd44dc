"""Log-odds arithmetic, clamping, the once-per-scan rule, fusion and cropping."""

from __future__ import annotations

import numpy as np
import pytest

import sogm


def logit(p: float) -> float:
    return float(np.log(p / (1 - p)))


def test_a_new_grid_is_unobserved_at_probability_one_half(grid: sogm.SemanticGrid) -> None:
    assert grid.shape == (30, 40, 3)
    assert grid.layers == ("anomaly", "corner", "obstacle")
    np.testing.assert_array_equal(grid.probabilities(), 0.5)
    assert not grid.observed.any()
    np.testing.assert_array_equal(grid.clamp, [[-2.0, 3.5]] * 3)


def test_updates_add_and_clamp_in_closed_form(grid: sogm.SemanticGrid) -> None:
    hit = logit(0.7)
    for k in range(1, 8):
        grid.add_log_odds(3, 4, "obstacle", hit)
        expected = min(k * hit, 3.5)
        assert grid.log_odds[4, 3, 2] == pytest.approx(expected, rel=1e-6)
        assert grid.probabilities()[4, 3, 2] == pytest.approx(1 / (1 + np.exp(-expected)))
    for _ in range(30):
        grid.add_log_odds(3, 4, 2, -0.4)
    assert grid.log_odds[4, 3, 2] == pytest.approx(-2.0)
    assert grid.counts[4, 3, 2] == 37
    assert grid.counts.sum() == 37
    assert grid.observed[4, 3] and grid.observed.sum() == 1


def test_vectorised_updates_apply_in_order_with_repeats(grid: sogm.SemanticGrid) -> None:
    ix = np.array([1, 2, 1, 1], dtype=np.int32)
    iy = [0, 0, 0, 0]
    grid.add_log_odds(ix, iy, "corner", np.array([3.0, 1.0, 3.0, -1.0], dtype=np.float16))
    # 3 + 3 clamps at 3.5, then -1: clamping happens after every update.
    assert grid.log_odds[0, 1, 1] == pytest.approx(2.5)
    assert grid.log_odds[0, 2, 1] == pytest.approx(1.0)
    assert grid.counts[0, 1, 1] == 3
    grid.add_log_odds([5, 6], [7, 8], "anomaly", 0.25)  # one value for all cells
    assert grid.log_odds[7, 5, 0] == grid.log_odds[8, 6, 0] == pytest.approx(0.25)


def test_per_layer_clamping_bounds() -> None:
    g = sogm.SemanticGrid(2, 2, 1.0, layers=["a", "b"], clamp=[[-1.0, 1.0], [-5.0, 5.0]])
    g.add_log_odds([0, 0], [0, 0], "a", [4.0, 4.0])
    g.add_log_odds([0, 0], [0, 0], "b", [4.0, 4.0])
    assert g.log_odds[0, 0, 0] == 1.0 and g.log_odds[0, 0, 1] == 5.0


def test_a_scan_updates_each_cell_once_and_a_hit_wins() -> None:
    g = sogm.SemanticGrid(20, 20, 0.1, layers=["obstacle"])
    model = sogm.InverseSensorModel(-0.4, 0.85)
    origin = (0.05, 1.05)
    # Many beams to nearly the same point cross the same cells; one ends at (1.05, 1.05),
    # a cell that other beams cross.
    ends = np.array([[1.85, 1.05], [1.85, 1.06], [1.05, 1.05], [1.95, 1.04], [1.55, 1.05]])
    hits = np.array([False, False, True, False, False])
    update = g.integrate_scan(origin, ends, hits, {"obstacle": model})
    counts = g.counts[:, :, 0]
    assert counts.max() == 1
    assert g.log_odds[10, 10, 0] == pytest.approx(0.85)
    passed = (counts == 1) & (g.log_odds[:, :, 0] < 0)
    assert update["passed_cells"] == passed.sum()
    assert update["hit_cells"] == 1
    np.testing.assert_allclose(g.log_odds[:, :, 0][passed], -0.4)
    # A max-range end cell is left alone (cell 19 is only the end of the 1.95 beam);
    # cell 18, the end of the 1.85 beams, is still passed by the 1.95 beam.
    assert counts[10, 19] == 0 and counts[10, 18] == 1
    # Integrating each beam on its own instead counts shared cells several times.
    h = sogm.SemanticGrid(20, 20, 0.1, layers=["obstacle"])
    for e, hit in zip(ends, hits):
        h.integrate_ray(origin, e, bool(hit), {"obstacle": model})
    assert h.counts.max() > 1


def test_long_beams_from_beside_the_map_end_at_its_border() -> None:
    # From just below the map, beams of 10^9 m: those that point away touch nothing (they
    # used to be walked cell by cell to their ends, which never finished), those that
    # point into the map pass its cells up to the border.
    g = sogm.SemanticGrid(68, 51, 1.0, origin=(0.64, 0.10))
    model = sogm.InverseSensorModel(-0.4, 0.85)
    origin = (2.36, -0.71)
    away = [(-1.0e8, -6.9e8), (1e9, -1e9), (-1e9, -0.71)]
    into = [(2.36 + 1e8, 1e9)]
    update = g.integrate_scan(origin, away + into, [True] * 4, {"obstacle": model})
    assert update["hit_cells"] == 0 and update["dropped_hits"] == 4
    counts = g.counts[:, :, 2]
    assert counts.max() == 1 and update["passed_cells"] == counts.sum() > 0
    # The beam into the map rises 10 cells per cell to the right: from x = 1.72 in grid
    # coordinates below row 0 to x = 6.9 at the top border, row 50.
    rows, cols = np.nonzero(counts)
    assert rows.min() == 0 and rows.max() == 50 and set(cols) == set(range(1, 7))


def test_a_scan_writes_only_the_modelled_layers(grid: sogm.SemanticGrid) -> None:
    grid.integrate_scan(
        (0.0, 0.0),
        [[1.0, 1.0], [2.0, -0.4]],
        [True, True],
        {"corner": (-0.2, 0.6), 2: sogm.InverseSensorModel.from_probabilities(0.4, 0.7)},
    )
    assert grid.counts[..., 0].sum() == 0
    assert grid.counts[..., 1].sum() == grid.counts[..., 2].sum() > 0
    assert grid.log_odds[..., 1].max() == pytest.approx(0.6)
    assert grid.log_odds[..., 2].max() == pytest.approx(logit(0.7), rel=1e-6)


def test_probabilities_at_world_points(grid: sogm.SemanticGrid) -> None:
    grid.add_log_odds(10, 5, "obstacle", 2.0)
    # Cell (10, 5) spans x in [0.0, 0.1), y in [0.0, 0.1).
    p = grid.probabilities_at([[0.05, 0.05], [0.0, 0.0], [-0.95, -0.45]])
    assert p.shape == (3, 3)
    np.testing.assert_allclose(p[0], [0.5, 0.5, 1 / (1 + np.exp(-2.0))], rtol=1e-6)
    np.testing.assert_allclose(p[1], p[0])
    np.testing.assert_allclose(p[2], 0.5)


def test_probabilities_of_cells_equal_the_whole_map_there(grid: sogm.SemanticGrid) -> None:
    grid.add_log_odds([10, 3, 39], [5, 29, 0], "corner", [2.0, -1.3, 0.4])
    cells = np.array([[10, 5], [3, 29], [39, 0], [0, 0], [10, 5]])
    p = grid.probabilities_of_cells(cells)
    assert p.shape == (5, 3)
    np.testing.assert_array_equal(p, grid.probabilities()[cells[:, 1], cells[:, 0]])
    assert grid.probabilities_of_cells(np.zeros((0, 2), dtype=int)).shape == (0, 3)


def test_world_cell_conversion(grid: sogm.SemanticGrid) -> None:
    cells = grid.world_to_cell([[-1.0, -0.5], [0.0, 0.0], [-1.01, 2.55], [2.99, 2.49]])
    np.testing.assert_array_equal(cells, [[0, 0], [10, 5], [-1, 30], [39, 29]])
    np.testing.assert_allclose(
        grid.cell_to_world([[0, 0], [10, 5]]), [[-0.95, -0.45], [0.05, 0.05]]
    )
    np.testing.assert_array_equal(grid.contains([[0.0, 0.0], [3.0, 0.0], [-1.0, -0.5]]), [1, 0, 1])


def test_fusion_sums_independent_evidence(grid: sogm.SemanticGrid) -> None:
    other = grid.copy()
    grid.add_log_odds(1, 1, 0, 2.0)
    other.add_log_odds(1, 1, 0, 2.0)
    other.add_log_odds(2, 2, 1, -0.5)
    grid.fuse(other)
    assert grid.log_odds[1, 1, 0] == 3.5
    assert grid.log_odds[2, 2, 1] == -0.5
    assert grid.counts[1, 1, 0] == 2
    assert other.log_odds[1, 1, 0] == 2.0


def test_a_grid_fused_with_itself_fuses_a_copy_of_itself(grid: sogm.SemanticGrid) -> None:
    grid.add_log_odds(1, 1, 0, 1.25)
    grid.add_log_odds(2, 2, 1, -0.5)
    twice = grid.copy()
    twice.fuse(grid.copy())
    grid.fuse(grid)  # raised "Already mutably borrowed" (a RuntimeError) before
    assert grid == twice
    assert grid.log_odds[1, 1, 0] == 2.5 and grid.counts[2, 2, 1] == 2
    with pytest.raises(sogm.ArgumentTypeError, match="other: expected a SemanticGrid"):
        grid.fuse("a map")


def test_crop_keeps_values_at_their_world_positions(grid: sogm.SemanticGrid) -> None:
    grid.add_log_odds(12, 7, "corner", 1.5)
    window = grid.crop(10, 5, 8, 6)
    assert window.shape == (6, 8, 3)
    assert window.origin == pytest.approx((0.0, 0.0))
    np.testing.assert_array_equal(window.log_odds, grid.log_odds[5:11, 10:18])
    np.testing.assert_array_equal(window.counts, grid.counts[5:11, 10:18])
    centre = grid.cell_to_world([[12, 7]])
    np.testing.assert_array_equal(window.world_to_cell(centre), [[2, 2]])


def test_log_odds_is_a_read_only_live_view(grid: sogm.SemanticGrid) -> None:
    view = grid.log_odds
    assert not view.flags.writeable
    assert view.dtype == np.float32 and view.shape == (30, 40, 3)
    with pytest.raises(ValueError):
        view[0, 0, 0] = 1.0
    grid.add_log_odds(0, 0, 0, 1.0)
    assert view[0, 0, 0] == 1.0  # the same memory
    del grid
    assert view[0, 0, 0] == 1.0  # the view keeps the grid alive


def test_inputs_of_any_real_dtype_and_layout_are_accepted(grid: sogm.SemanticGrid) -> None:
    ends = np.asfortranarray(np.array([[1.0, 1.0], [2.0, 2.0], [0.5, 2.0]], dtype=np.float32))
    a = grid.copy()
    b = grid.copy()
    a.integrate_scan((0, 0), ends, np.array([1, 0, 1], dtype=np.uint8), {"obstacle": (-0.4, 0.8)})
    b.integrate_scan(
        [0.0, 0.0], ends.astype(np.float64).tolist(), [True, False, True], {"obstacle": (-0.4, 0.8)}
    )
    assert a == b
    strided = np.zeros((3, 4))[:, ::2] + ends.astype(np.float64)
    c = grid.copy()
    c.integrate_scan((0, 0), strided, [True, False, True], {"obstacle": (-0.4, 0.8)})
    assert c == a
    # A model's pair of log-odds is a pair like any other: a list or an array of two.
    for pair in ([-0.4, 0.8], np.array([-0.4, 0.8], dtype=np.float32), (np.float64(-0.4), 0.8)):
        d = grid.copy()
        d.integrate_scan((0, 0), ends, [True, False, True], {"obstacle": pair})
        assert d == a
