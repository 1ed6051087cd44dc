"""Paths, observation sources, scores and baselines."""

from __future__ import annotations

import numpy as np
import pytest
import sklearn.metrics as sk_metrics

import sogm
from sogm import baselines, metrics
from sogm.path import observations, traverse, true_classes


def brute_force_cells(grid: sogm.SemanticGrid, path: np.ndarray) -> list[tuple[int, int]]:
    """Exact reference per segment (rational arithmetic, see test_grid_traversal),
    joined without consecutive repeats."""
    from test_grid_traversal import grid_coords, reference_cells

    out: list[tuple[int, int]] = []
    for a, b in zip(path[:-1], path[1:]):
        for c in reference_cells(grid_coords(grid, tuple(a)), grid_coords(grid, tuple(b))):
            if not out or out[-1] != c:
                out.append(c)
    return out


def test_traversal_equals_a_brute_force_reference(rng) -> None:
    grid = sogm.SemanticGrid(60, 40, 0.05, origin=(-1.0, -0.5))
    for _ in range(30):
        path = rng.uniform([-0.99, -0.49], [1.99, 1.49], size=(rng.integers(2, 5), 2))
        cells, dist = traverse(grid, path)
        assert [tuple(c) for c in cells] == brute_force_cells(grid, path)
        assert (np.diff(dist) >= -1e-9).all() or len(path) > 2  # monotone per segment
        assert (
            dist[0] == pytest.approx(0.0, abs=0.05)
            and dist.max() <= np.linalg.norm(np.diff(path, axis=0), axis=1).sum() + 1e-9
        )


def test_paths_outside_the_map_are_refused() -> None:
    grid = sogm.SemanticGrid(10, 10, 0.1)
    with pytest.raises(sogm.OutOfMapError, match="point 1"):
        traverse(grid, [[0.5, 0.5], [1.5, 0.5]])
    with pytest.raises(sogm.InvalidArgumentError, match="path"):
        traverse(grid, [[0.5, np.nan]])


def hand_made() -> tuple[sogm.SemanticGrid, np.ndarray, np.ndarray]:
    """A 12 x 4 grid: left half one supercell of low probability, right half high."""
    grid = sogm.SemanticGrid(12, 4, 1.0, layers=["a", "b"])
    ix, iy = np.meshgrid(np.arange(12), np.arange(4))
    value = np.where(ix.ravel() < 6, -1.5, 2.0)
    value = value + np.where(ix.ravel() % 2 == 0, 0.3, -0.3)  # cell-wise texture
    grid.add_log_odds(ix.ravel(), iy.ravel(), "a", value)
    grid.add_log_odds(ix.ravel(), iy.ravel(), "b", -value)
    labels = (ix >= 6).astype(int)
    truth = (ix >= 6).astype(int)
    return grid, labels, truth


def test_the_three_sources_read_what_their_definitions_say() -> None:
    grid, labels, truth = hand_made()
    sc = sogm.Supercells.from_grid(grid, labels)
    cells, _ = traverse(grid, [[0.5, 1.5], [11.5, 1.5]])
    cellwise = observations(grid, cells, "cell")
    np.testing.assert_allclose(cellwise, grid.probabilities()[cells[:, 1], cells[:, 0]])
    clustered = observations(grid, cells, "clustered", sc)
    sig = 1 / (1 + np.exp(-sc.mean))
    np.testing.assert_allclose(clustered, sig[labels[cells[:, 1], cells[:, 0]]])
    # The point cloud reads the supercell whose centroid is nearest to the cell centre.
    cloud = observations(grid, cells, "point_cloud", sc)
    centres = grid.cell_to_world(cells)
    nearest = np.argmin(((centres[:, None] - sc.centroid_world[None]) ** 2).sum(-1), axis=1)
    np.testing.assert_allclose(cloud, sig[nearest])
    np.testing.assert_array_equal(true_classes(truth, cells), (cells[:, 0] >= 6).astype(int))
    with pytest.raises(sogm.InvalidArgumentError, match="supercells"):
        observations(grid, cells, "clustered")
    with pytest.raises(sogm.InvalidArgumentError, match="source"):
        observations(grid, cells, "voxels", sc)


def test_a_hand_made_grid_and_path_decode_to_the_known_classes() -> None:
    grid, labels, truth = hand_made()
    sc = sogm.Supercells.from_grid(grid, labels)
    cells, _ = traverse(grid, [[0.5, 0.5], [11.5, 0.5], [11.5, 3.5], [0.5, 3.5]])
    obs = observations(grid, cells, "clustered", sc)
    y = true_classes(truth, cells)
    low, high = 1 / (1 + np.exp(1.5)), 1 / (1 + np.exp(-2.0))
    model = sogm.BakisHMM(
        classes=("free", "object"),
        n_states=2,
        class_means={"free": [low, high], "object": [high, low]},
        n_iter=5,
        random_state=0,
    ).fit(obs)
    np.testing.assert_array_equal(model.predict_classes(obs), y)


@pytest.mark.parametrize("seed", range(5))
def test_scores_equal_scikit_learn(seed: int) -> None:
    rng = np.random.default_rng(seed)
    y = rng.integers(0, 3, 200)
    p = np.where(rng.random(200) < 0.6, y, rng.integers(0, 3, 200))
    if seed == 4:
        p[p == 2] = 1  # a class never predicted: zero_division
    s = metrics.classification_scores(y, p, 3)
    np.testing.assert_array_equal(
        s["confusion"], sk_metrics.confusion_matrix(y, p, labels=[0, 1, 2])
    )
    want = sk_metrics.f1_score(y, p, average=None, labels=[0, 1, 2], zero_division=0)
    np.testing.assert_allclose(s["f1"], want)
    assert s["macro_f1"] == pytest.approx(
        sk_metrics.f1_score(y, p, average="macro", labels=[0, 1, 2], zero_division=0)
    )
    np.testing.assert_allclose(
        s["precision"],
        sk_metrics.precision_score(y, p, average=None, labels=[0, 1, 2], zero_division=0),
    )
    np.testing.assert_allclose(
        s["recall"], sk_metrics.recall_score(y, p, average=None, labels=[0, 1, 2], zero_division=0)
    )
    with pytest.raises(sogm.InvalidArgumentError, match="class 5"):
        metrics.classification_scores([5], [0], 3)


def test_baselines() -> None:
    train = np.array([0, 1, 1, 2, 1, 0])
    np.testing.assert_array_equal(baselines.majority(train, 3, 4), [1, 1, 1, 1])
    a = baselines.stratified(train, 3, 6000, seed=1)
    np.testing.assert_array_equal(a, baselines.stratified(train, 3, 6000, seed=1))
    assert not np.array_equal(a, baselines.stratified(train, 3, 6000, seed=2))
    np.testing.assert_allclose(np.bincount(a) / 6000, [2 / 6, 3 / 6, 1 / 6], atol=0.02)
    obs = np.array([[0.1, 0.9], [0.12, 0.85], [0.9, 0.1], [0.88, 0.2]])
    np.testing.assert_array_equal(baselines.kmeans(obs, [[0.2, 0.8], [0.8, 0.2]]), [0, 0, 1, 1])


def test_counts_and_seeds_must_be_integers_never_truncated_or_parsed() -> None:
    train = np.array([0, 1, 1, 2])
    obs = np.array([[0.1, 0.9], [0.9, 0.1]])
    scene = sogm.sim.Scene.random(1)
    calls = [
        (lambda v: baselines.majority(train, 3, v), "n"),
        (lambda v: baselines.majority(train, v, 4), "n_classes"),
        (lambda v: baselines.stratified(train, 3, v, 0), "n"),
        (lambda v: baselines.stratified(train, 3, 4, v), "seed"),
        (lambda v: baselines.kmeans(obs, [[0.2, 0.8], [0.8, 0.2]], max_iter=v), "max_iter"),
        (lambda v: sogm.sim.random_paths(scene, v, 0), "n"),
        (lambda v: sogm.sim.random_paths(scene, 3, v), "seed"),
    ]
    for call, name in calls:
        for value in (2.7, 3.0, "3", True, -1, None):
            with pytest.raises(sogm.InvalidArgumentError, match=f"^{name}: expected an integer"):
                call(value)
        assert len(np.atleast_1d(call(np.int64(3)))) > 0  # numpy integers are integers
    with pytest.raises(sogm.InvalidArgumentError, match="n_classes"):
        baselines.majority(train, 0, 4)


def test_kmeans_matches_scikit_learn_and_clusters_alike_at_any_scale() -> None:
    from sklearn.cluster import KMeans

    rng = np.random.default_rng(5)
    centres = np.array([[0.0, 0.0, 0.0], [3.0, 0.5, -1.0], [-2.0, 4.0, 1.0]])
    x = np.concatenate([c + rng.normal(0, 0.8, (300, 3)) for c in centres])
    init = centres + 0.5
    ours = sogm.baselines.kmeans(x, init, transform="identity", max_iter=300)
    peer = KMeans(3, init=init, n_init=1, max_iter=300, tol=0.0, algorithm="lloyd").fit(x)
    np.testing.assert_array_equal(ours, peer.labels_)
    # Values whose squared distances overflow (found by fuzzing: every point went to
    # the first cluster) cluster like the same values at an ordinary scale.
    for scale in (2.0**500, 2.0**1000):
        big = sogm.baselines.kmeans(x * scale, init * scale, transform="identity", max_iter=300)
        np.testing.assert_array_equal(big, ours)
    # And values so small that an absolute tolerance stopped them after the first step,
    # or whose squared distances underflow (every point went to the first cluster).
    for scale in (2.0**-40, 2.0**-600):
        small = sogm.baselines.kmeans(x * scale, init * scale, transform="identity", max_iter=300)
        np.testing.assert_array_equal(small, ours)


def test_the_nearest_mean_baseline_takes_the_nearest_class_mean_in_logit_space() -> None:
    rng = np.random.default_rng(3)
    obs = rng.uniform(0.01, 0.99, size=(500, 3))
    means = np.array([[0.5, 0.5, 0.5], [0.39, 0.4, 0.38], [0.62, 0.4, 0.78]])
    logit = lambda p: np.log(p / (1 - p))  # noqa: E731
    brute = ((logit(obs)[:, None, :] - logit(means)[None]) ** 2).sum(-1).argmin(axis=1)
    nearest = baselines.nearest_mean(obs, means)
    np.testing.assert_array_equal(nearest, brute)
    # Unlike k-means, the class means never move: the labels differ where they would.
    assert not np.array_equal(nearest, baselines.kmeans(obs, means))
    # Without the logit, nearness is measured on the probabilities themselves.
    plain = baselines.nearest_mean(obs, means, transform="identity")
    np.testing.assert_array_equal(
        plain, ((obs[:, None, :] - means[None]) ** 2).sum(-1).argmin(axis=1)
    )
    with pytest.raises(sogm.InvalidArgumentError, match="observations/class_means"):
        baselines.nearest_mean(obs, means[:, :2])


def test_absurd_class_counts_and_sample_sizes_are_refused() -> None:
    with pytest.raises(sogm.InvalidArgumentError, match="n_classes"):
        metrics.classification_scores([0, 1], [0, 1], 10**12)
    with pytest.raises(sogm.InvalidArgumentError, match="n"):
        baselines.stratified([0, 1, 1], 2, 10**15, 0)
    # Classes that never occur need no room: the majority of a huge class range.
    assert baselines.majority([2, 2, 1], 10**12, 3).tolist() == [2, 2, 2]


def test_counts_must_be_integers() -> None:
    for call, message in (
        (lambda: metrics.macro_f1([0], [0], 2.5), "n_classes: expected an integer >= 1, got 2.5"),
        (lambda: metrics.macro_f1([0], [0], True), "n_classes: expected an integer >= 1, got True"),
        (lambda: metrics.macro_f1([0], [0], 0), "n_classes: expected an integer >= 1, got 0"),
        (
            lambda: metrics.classification_scores([0], [0], "3"),
            "n_classes: expected an integer >= 1, got '3'",
        ),
        (
            lambda: metrics.boundary_recall(np.zeros((4, 4), int), np.zeros((4, 4), int), 1.5),
            "tol: expected an integer >= 0, got 1.5",
        ),
    ):
        with pytest.raises(sogm.InvalidArgumentError) as info:
            call()
        assert str(info.value) == message
    # numpy integers are integers
    assert metrics.macro_f1([0, 1], [0, 1], np.int64(2)) == 1.0


def test_negative_counts_and_seeds_name_the_argument() -> None:
    for call, name in (
        (lambda: baselines.stratified([0, 1], 2, -1, 0), "n"),
        (lambda: baselines.stratified([0, 1], 2, 3, -1), "seed"),
        (lambda: baselines.majority([0, 1], -1, 3), "n_classes"),
        (lambda: metrics.macro_f1([0], [0], -1), "n_classes"),
        (
            lambda: baselines.kmeans(np.ones((4, 3)) * 0.5, np.ones((3, 3)) * 0.4, max_iter=-1),
            "max_iter",
        ),
    ):
        with pytest.raises(sogm.InvalidArgumentError, match=f"^{name}: expected .*got -1"):
            call()
