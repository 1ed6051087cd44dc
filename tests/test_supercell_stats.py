"""Supercell statistics, clustered grid, point cloud, refinement and metrics, each
against an independent numpy implementation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

import sogm
from sogm import metrics


def random_case(rng: np.random.Generator, h: int = 24, w: int = 30, f: int = 2):
    blocks = rng.integers(0, 6, size=(h // 6, w // 6))
    labels = np.kron(blocks, np.ones((6, 6), dtype=int))
    labels[rng.random((h, w)) < 0.05] = -1
    # Relabel 0..L-1 (every block id present).
    ids = np.unique(labels[labels >= 0])
    remap = {v: i for i, v in enumerate(ids)}
    labels = np.vectorize(lambda v: remap.get(v, -1))(labels)
    feats = rng.normal(size=(h, w, f))
    return labels, feats


def test_statistics_equal_numpy(rng) -> None:
    labels, feats = random_case(rng)
    sc = sogm.Supercells(labels, feats, resolution=0.5, origin=(1.0, -2.0), feature_space="other")
    yy, xx = np.mgrid[: labels.shape[0], : labels.shape[1]]
    for s in range(sc.n):
        m = labels == s
        assert sc.size[s] == m.sum()
        np.testing.assert_allclose(sc.mean[s], feats[m].mean(axis=0))
        np.testing.assert_allclose(sc.var[s], feats[m].var(axis=0), atol=1e-12)
        np.testing.assert_allclose(sc.centroid[s], [xx[m].mean() + 0.5, yy[m].mean() + 0.5])
        np.testing.assert_allclose(
            sc.centroid_world[s], np.array([1.0, -2.0]) + 0.5 * sc.centroid[s]
        )
        np.testing.assert_array_equal(
            sc.bbox[s], [xx[m].min(), yy[m].min(), xx[m].max(), yy[m].max()]
        )
        grown = ndimage.binary_dilation(m, structure=ndimage.generate_binary_structure(2, 1))
        neighbours = sorted(set(labels[grown & ~m]) - {-1, s})
        assert sc.adjacency[s] == neighbours
    assert repr(sc) == (
        f"Supercells(n={sc.n}, grid=(24, 30), features=2, feature_space='other', "
        "resolution=0.5, origin=(1.0, -2.0))"
    )


def test_clustered_grid_and_probability_statistics(rng) -> None:
    labels, feats = random_case(rng)
    sc = sogm.Supercells(labels, feats)
    clustered = sc.clustered()
    inside = labels >= 0
    np.testing.assert_allclose(clustered[inside], sc.mean[labels[inside]])
    assert np.isnan(clustered[~inside]).all()
    assert (sc.clustered(fill=0.0)[~inside] == 0).all()
    probs = 1 / (1 + np.exp(-feats))
    for s in range(sc.n):
        np.testing.assert_allclose(sc.mean_probability[s], probs[labels == s].mean(axis=0))


def test_point_cloud_nearest_equals_brute_force(rng) -> None:
    labels, feats = random_case(rng, 60, 60)
    sc = sogm.Supercells(labels, feats, resolution=0.1)
    cloud = sc.point_cloud()
    assert cloud["xy"].shape == (sc.n, 2)
    q = rng.uniform(-1.0, 7.0, size=(2000, 2))
    got = sc.nearest(q)
    d = ((q[:, None, :] - cloud["xy"][None]) ** 2).sum(-1)
    np.testing.assert_array_equal(got, cloud["label"][d.argmin(axis=1)])


@pytest.mark.parametrize("shape", [(7, 1), (1, 50), (40, 2)])
def test_nearest_is_exact_for_supercells_on_a_line_and_far_queries(rng, shape) -> None:
    """Centroids on a line (a one-cell-wide grid) once made a bucket grid of 4096 buckets
    for 7 points, and a query far outside it scanned every ring square by square (it
    hung); the answers must equal brute force, also for queries far from the points."""
    h, w = shape
    labels = np.arange(h * w).reshape(h, w)
    sc = sogm.Supercells(labels, rng.normal(size=(h, w, 2)))
    xy = sc.point_cloud()["xy"]
    q = np.concatenate([rng.uniform(-1, 50, (400, 2)), rng.uniform(-1e4, 1e4, (100, 2))])
    d = ((q[:, None, :] - xy[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(sc.nearest(q), d.argmin(axis=1))


def test_refinement_split_lowers_within_variance_and_merge_joins_equals() -> None:
    rng = np.random.default_rng(1)
    h, w = 20, 40
    truth = (np.arange(w)[None, :] >= 17).astype(int).repeat(h, 0)
    feats = truth[..., None] * 4.0 + rng.normal(0, 0.1, (h, w, 1))
    labels = np.zeros((h, w), int)  # one supercell over two flat regions
    sc = sogm.Supercells(labels, feats, feature_space="other")
    split = sc.refine(split_variance=0.5)
    assert split.n >= 2
    before = np.average(sc.var[:, 0], weights=sc.size)
    after = np.average(split.var[:, 0], weights=split.size)
    assert after < before / 10
    # Merging: four quadrants (means 0.6 left, 4 right) become two supercells.
    quad = (np.arange(h)[:, None] >= 10) * 2 + (np.arange(w)[None, :] >= 20)
    halves = sogm.Supercells(quad, truth[..., None] * 4.0, feature_space="other")
    merged = halves.refine(merge_difference=0.5)
    assert merged.n == 2  # the two left quadrants join, and so do the two right ones
    for s in range(merged.n):
        _, pieces = ndimage.label(merged.labels == s)
        assert pieces == 1


def np_asa(lab, truth):
    return (
        sum(np.bincount(truth[lab == s]).max() for s in np.unique(lab[lab >= 0])) / (lab >= 0).sum()
    )


def np_ue(lab, truth):
    m = lab >= 0
    total = 0
    for g in np.unique(truth[m]):
        for s in np.unique(lab[m & (truth == g)]):
            inside = ((lab == s) & (truth == g)).sum()
            total += min(inside, (lab == s).sum() - inside)
    return total / m.sum()


def np_boundary(lab):
    b = np.zeros(lab.shape, bool)
    b[:, 1:] |= lab[:, 1:] != lab[:, :-1]
    b[:, :-1] |= lab[:, 1:] != lab[:, :-1]
    b[1:, :] |= lab[1:, :] != lab[:-1, :]
    b[:-1, :] |= lab[1:, :] != lab[:-1, :]
    return b


def np_br(lab, truth, tol):
    sb = ndimage.maximum_filter(np_boundary(lab).astype(int), size=2 * tol + 1) > 0
    tb = np_boundary(truth)
    return (sb & tb).sum() / tb.sum()


def np_ev(lab, feats):
    m = lab >= 0
    mu = feats[m].mean(axis=0)
    total = ((feats[m] - mu) ** 2).sum()
    expl = sum(
        (lab == s).sum() * ((feats[lab == s].mean(axis=0) - mu) ** 2).sum()
        for s in np.unique(lab[m])
    )
    return expl / total


def np_co(lab):
    m = lab >= 0
    padded = np.pad(lab, 1, constant_values=-2)
    total = 0.0
    for s in np.unique(lab[m]):
        inside = padded == s
        p = sum((inside & ~np.roll(inside, sh, axis=ax)).sum() for ax in (0, 1) for sh in (1, -1))
        a = inside.sum()
        total += a / m.sum() * 4 * np.pi * a / p**2
    return total


@pytest.mark.parametrize("seed", range(4))
def test_metrics_equal_independent_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    labels, feats = random_case(rng, 18, 24)
    truth = (rng.random((3, 4)) < 0.5).astype(int)
    truth = np.kron(truth, np.ones((6, 6), dtype=int))
    truth[5:9, 7:15] = 2
    full = np.where(labels < 0, 0, labels)  # boundary metrics on a complete raster
    assert metrics.achievable_segmentation_accuracy(labels, truth) == pytest.approx(
        np_asa(labels, truth)
    )
    assert metrics.undersegmentation_error(labels, truth) == pytest.approx(np_ue(labels, truth))
    for tol in (0, 1, 2):
        assert metrics.boundary_recall(full, truth, tol) == pytest.approx(np_br(full, truth, tol))
    assert metrics.explained_variation(labels, feats) == pytest.approx(np_ev(labels, feats))
    assert metrics.compactness(labels) == pytest.approx(np_co(labels))


def test_bad_supercell_input_is_refused(rng) -> None:
    labels, feats = random_case(rng)
    with pytest.raises(sogm.InvalidArgumentError, match="same H, W"):
        sogm.Supercells(labels[:, :5], feats)
    with pytest.raises(sogm.InvalidArgumentError, match="labels"):
        sogm.Supercells(labels - 5, feats)
    bad = feats.copy()
    bad[0, 0, 0] = np.inf
    with pytest.raises(sogm.InvalidArgumentError, match="finite"):
        sogm.Supercells(labels, bad)
    with pytest.raises(sogm.InvalidArgumentError, match="truth"):
        metrics.achievable_segmentation_accuracy(labels, labels[:3])
    with pytest.raises(sogm.InvalidArgumentError, match="threshold"):
        sogm.Supercells(labels, feats).refine(split_variance=-1.0)


def test_segment_refuses_strings_for_numbers_and_flags() -> None:
    grid = sogm.SemanticGrid(12, 10, 0.1, layers=["anomaly", "corner", "obstacle"])
    grid.add_log_odds(np.arange(12), np.full(12, 4), 2, 0.85)
    for kwargs, message in (
        ({"cells_per_supercell": "20"}, "cells_per_supercell: expected a real number, got '20'"),
        ({"cells_per_supercell": 0}, "cells_per_supercell: expected a number >= 1, got 0"),
        ({"cells_per_supercell": 0.5}, "cells_per_supercell: expected a number >= 1, got 0.5"),
        ({"mask_unobserved": "no"}, "mask_unobserved: expected True or False, got 'no'"),
    ):
        with pytest.raises(sogm.InvalidArgumentError) as info:
            sogm.Supercells.segment(grid, **kwargs)
        assert str(info.value) == message
    cells = sogm.Supercells.segment(grid, cells_per_supercell=np.float32(20.0))
    assert cells.labels.shape == (10, 12)
    assert cells.labels.max() >= 0
