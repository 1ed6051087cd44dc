"""sogm.slic: coverage, connectivity, masks, determinism, quality against scikit-image."""

from __future__ import annotations

import numpy as np
import pytest
import skimage.color
import skimage.segmentation as skimage_seg
from scipy import ndimage

import sogm


def sogm_like(
    rng: np.random.Generator, h: int = 120, w: int = 160
) -> tuple[np.ndarray, np.ndarray]:
    """A smooth-but-noisy 3-layer probability grid with a known class raster."""
    truth = np.zeros((h, w), dtype=int)
    truth[20:100, 30:130] = 1  # a table
    yy, xx = np.mgrid[:h, :w]
    for cy, cx, r in ((50, 60, 12), (70, 105, 9), (40, 110, 7)):
        truth[(yy - cy) ** 2 + (xx - cx) ** 2 <= r * r] = 2  # objects
    levels = np.array([[0.3, 0.8, 0.7], [0.2, 0.2, 0.15], [0.85, 0.6, 0.9]])
    p = levels[truth] + rng.normal(0, 0.08, (h, w, 3))
    return np.clip(p, 0.01, 0.99), truth


def asa(labels: np.ndarray, truth: np.ndarray) -> float:
    """Achievable segmentation accuracy: each segment votes for its majority class."""
    total = 0
    for s in np.unique(labels[labels >= 0]):
        total += np.bincount(truth[labels == s]).max()
    return total / (labels >= 0).sum()


@pytest.mark.parametrize("stride", [1, 3])
def test_labels_cover_every_cell_and_each_is_one_connected_piece(stride: int, rng) -> None:
    img, _ = sogm_like(rng)
    labels = sogm.slic(img, n_segments=150, compactness=0.3, subsample_stride=stride)
    assert labels.shape == img.shape[:2] and labels.dtype == np.int64
    assert labels.min() == 0
    ids = np.unique(labels)
    np.testing.assert_array_equal(ids, np.arange(ids.size))
    for s in ids:
        _, pieces = ndimage.label(labels == s)
        assert pieces == 1, f"label {s} in {pieces} pieces"
    sizes = np.bincount(labels.ravel())
    segment = img.shape[0] * img.shape[1] / 150
    assert sizes.min() >= int(0.5 * segment)
    assert sizes.max() <= int(3 * segment)


def test_masked_cells_get_minus_one_and_take_no_part(rng) -> None:
    img, _ = sogm_like(rng)
    mask = np.ones(img.shape[:2], bool)
    mask[:, :40] = False
    labels = sogm.slic(img, n_segments=100, compactness=0.3, mask=mask, start_label=1)
    assert (labels[~mask] == -1).all()
    assert (labels[mask] >= 1).all()
    changed = img.copy()
    changed[~mask] = 0.5
    np.testing.assert_array_equal(
        sogm.slic(changed, n_segments=100, compactness=0.3, mask=mask, start_label=1), labels
    )


def test_deterministic_and_identical_across_runs(rng) -> None:
    img, _ = sogm_like(rng)
    a = sogm.slic(img, n_segments=80, compactness=0.2, slic_zero=True)
    b = sogm.slic(
        img.astype(np.float32).astype(np.float64), n_segments=80, compactness=0.2, slic_zero=True
    )
    np.testing.assert_array_equal(a, sogm.slic(img, n_segments=80, compactness=0.2, slic_zero=True))
    assert a.shape == b.shape


@pytest.mark.parametrize("seed", range(3))
def test_asa_at_least_that_of_scikit_image(seed: int) -> None:
    rng = np.random.default_rng(seed)
    img, truth = sogm_like(rng)
    logits = np.log(img / (1 - img))
    for n_segments, compactness in ((100, 1.0), (300, 0.5)):
        ours = sogm.slic(logits, n_segments=n_segments, compactness=compactness)
        subsampled = sogm.slic(
            logits, n_segments=n_segments, compactness=compactness, subsample_stride=3
        )
        theirs = skimage_seg.slic(
            logits,
            n_segments=n_segments,
            compactness=compactness,
            convert2lab=False,
            channel_axis=-1,
            start_label=0,
        )
        a_ours, a_theirs = asa(ours, truth), asa(theirs, truth)
        a_sub = asa(subsampled, truth)
        print(
            f"n={n_segments} m={compactness}: ASA sogm {a_ours:.4f}, "
            f"subsampled {a_sub:.4f}, skimage {a_theirs:.4f}"
        )
        assert a_ours >= a_theirs - 0.02
        assert a_sub >= a_theirs - 0.02
        assert not np.array_equal(subsampled, ours)  # the option does change the iterations
        # Similar numbers of segments.
        assert 0.5 < (ours.max() + 1) / (theirs.max() + 1) < 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_segments": 0}, "n_segments"),
        ({"n_segments": 10**9}, "n_segments"),
        ({"compactness": 0.0}, "compactness"),
        ({"compactness": -1.0}, "compactness"),
        ({"mask": np.ones((3, 3), bool)}, "mask"),
        ({"spacing": (1.0,)}, "spacing"),
        ({"spacing": (0.0, 1.0)}, "spacing"),  # with the default sigma = 0 too
        ({"feature_weights": [1.0, 2.0]}, "feature_weights"),
        ({"min_size_factor": 5.0}, "size_factor"),
        ({"sigma": -1.0}, "sigma"),
        ({"sigma": (1.0, 2.0, 3.0)}, "sigma"),
        ({"sigma": float("nan")}, "sigma"),
        ({"convert2lab": "yes"}, "convert2lab"),
        ({"subsample_stride": 0}, "subsample_stride: expected an integer >= 1, got 0"),
        ({"subsample_stride": -2}, "subsample_stride: expected an integer >= 1, got -2"),
        # integers, never truncated or parsed
        ({"subsample_stride": 2.5}, "subsample_stride: expected an integer, got 2.5"),
        ({"max_num_iter": 9.9}, "max_num_iter: expected an integer, got 9.9"),
        ({"max_num_iter": "10"}, "max_num_iter: expected an integer, got '10'"),
        ({"start_label": 1.0}, r"start_label: expected an integer in \[-\d+, \d+\), got 1.0"),
        ({"start_label": True}, r"start_label: expected an integer in \[-\d+, \d+\), got True"),
        ({"start_label": 2**63}, r"start_label: expected an integer in \[-\d+, \d+\), got 9223"),
        ({"channel_axis": 3}, r"channel_axis: expected an integer in \[-3, 3\), got 3"),
        ({"channel_axis": 1.0}, r"channel_axis: expected an integer in \[-3, 3\), got 1.0"),
        ({"n_segments": 20.5}, "n_segments: expected an integer, got 20.5"),
        ({"n_segments": "20"}, "n_segments: expected an integer, got '20'"),
        # real numbers and flags, never parsed from strings
        ({"compactness": "10"}, "compactness: expected a real number, got '10'"),
        ({"min_size_factor": None}, "min_size_factor: expected a real number, got None"),
        ({"max_size_factor": True}, "max_size_factor: expected a real number, got True"),
        ({"tol": "0"}, "tol: expected a real number, got '0'"),
        ({"spacing": ("1", "1")}, r"spacing: expected real numbers, got \('1', '1'\)"),
        ({"feature_weights": ["a", "b", "c"]}, "feature_weights: expected real numbers"),
        ({"sigma": "1"}, "sigma: expected real numbers, got '1'"),
        ({"slic_zero": "no"}, "slic_zero: expected True or False, got 'no'"),
        ({"enforce_connectivity": None}, "enforce_connectivity: expected True or False"),
    ],
)
def test_bad_input_is_refused(kwargs, match, rng) -> None:
    img, _ = sogm_like(rng, 30, 40)
    with pytest.raises(sogm.InvalidArgumentError, match=match):
        sogm.slic(img, **{"n_segments": 20, **kwargs})


def test_bad_images_are_refused(rng) -> None:
    img, _ = sogm_like(rng, 30, 40)
    bad = img.copy()
    bad[3, 4, 1] = np.nan
    with pytest.raises(sogm.InvalidArgumentError, match="finite"):
        sogm.slic(bad)
    with pytest.raises(sogm.InvalidArgumentError, match=r"C >= 1|at least one channel"):
        sogm.slic(np.zeros((10, 10, 0)))
    with pytest.raises(sogm.InvalidArgumentError, match="shape"):
        sogm.slic(np.zeros((10, 10)))
    assert sogm.slic(img[..., 0], n_segments=10, channel_axis=None).shape == (30, 40)
    with pytest.raises(sogm.InvalidArgumentError, match="real numbers"):
        sogm.slic(np.full((5, 5, 1), "a"))


THREAD_SCRIPT = """
import hashlib, numpy as np, sogm
rng = np.random.default_rng(3)
img = rng.normal(size=(300, 260, 3)).cumsum(axis=1) * 0.05
for stride in (1, 3):
    labels = sogm.slic(
        img, n_segments=400, compactness=0.2, slic_zero=True, subsample_stride=stride
    )
    print(hashlib.sha256(labels.tobytes()).hexdigest(), labels.max())
"""


def test_identical_with_one_and_two_threads() -> None:
    import os
    import subprocess
    import sys

    out = []
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        r = subprocess.run(
            [sys.executable, "-c", THREAD_SCRIPT],
            capture_output=True,
            text=True,
            env=env,
            check=True,
        )
        out.append(r.stdout)
    assert out[0] == out[1]
    assert len(set(out[0].splitlines())) == 2  # two strides, two segmentations


def test_negative_counts_name_the_argument(rng) -> None:
    image = rng.random((20, 20, 3))
    labels = sogm.slic(image, n_segments=6, compactness=0.1)
    cells = sogm.Supercells(labels, image)
    for call, name in (
        (lambda: sogm.slic(image, n_segments=6, compactness=0.1, max_num_iter=-1), "max_num_iter"),
        (lambda: cells.refine(max_rounds=-1), "max_rounds"),
        (lambda: sogm.metrics.boundary_recall(labels, labels, tol=-1), "tol"),
    ):
        with pytest.raises(sogm.InvalidArgumentError, match=f"^{name}: expected .*got -1"):
            call()
    with pytest.raises(sogm.InvalidArgumentError, match=r"^max_rounds: expected an integer"):
        cells.refine(split_variance=0.01, max_rounds=2.5)  # never truncated to 2


@pytest.mark.parametrize("sigma", [0.6, 1.0, (2.5, 0.8), (0.0, 3.0)])
def test_gaussian_filter_equals_scipy_with_reflected_borders(sigma, rng) -> None:
    img = rng.normal(size=(23, 31, 2))
    pair = sigma if isinstance(sigma, tuple) else (sigma, sigma)
    want = ndimage.gaussian_filter(img, (*pair, 0), mode="reflect", truncate=4.0)
    np.testing.assert_allclose(sogm.supercell.gaussian_filter(img, sigma), want, rtol=1e-12)
    np.testing.assert_allclose(
        sogm.supercell.gaussian_filter(img[..., 0], sigma), want[..., 0], rtol=1e-12
    )
    # Wider than the grid: mirrored again, as scipy does.
    tiny = rng.normal(size=(3, 2, 1))
    np.testing.assert_allclose(
        sogm.supercell.gaussian_filter(tiny, 2.0),
        ndimage.gaussian_filter(tiny, (2.0, 2.0, 0), mode="reflect"),
        rtol=1e-12,
    )


@pytest.mark.parametrize("shape", [(0, 5, 3), (5, 0, 3), (4, 4, 0)])
def test_gaussian_filter_of_an_empty_grid_is_empty(shape) -> None:
    out = sogm.supercell.gaussian_filter(np.zeros(shape), 1.0)
    assert out.shape == shape


def test_rgb_to_lab_equals_scikit_image(rng) -> None:
    color = skimage.color
    rgb = rng.random((17, 13, 3))
    rgb[0, 0] = 0.0  # black, and values around both knees of the curves
    rgb[0, 1] = 1.0
    rgb[1, :, :] = np.linspace(0.0, 0.1, 13)[:, None]
    np.testing.assert_allclose(
        sogm.supercell.rgb_to_lab(rgb), color.rgb2lab(rgb), rtol=1e-12, atol=1e-12
    )
    with pytest.raises(sogm.InvalidArgumentError, match="3 channels"):
        sogm.supercell.rgb_to_lab(rgb[..., :2])


def colour_scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """An sRGB picture of coloured discs on a background, with sensor noise."""
    h, w = 120, 160
    truth = np.zeros((h, w), dtype=int)
    yy, xx = np.mgrid[:h, :w]
    for k, (cy, cx, r) in enumerate(((40, 50, 25), (80, 110, 30), (30, 125, 18)), start=1):
        truth[(yy - cy) ** 2 + (xx - cx) ** 2 <= r * r] = k
    colours = np.array([[0.2, 0.5, 0.2], [0.8, 0.2, 0.2], [0.2, 0.3, 0.8], [0.85, 0.8, 0.3]])
    return np.clip(colours[truth] + rng.normal(0, 0.1, (h, w, 3)), 0, 1), truth


@pytest.mark.parametrize("seed", range(2))
def test_lab_and_smoothing_give_the_asa_of_scikit_image(seed: int) -> None:
    rng = np.random.default_rng(seed)
    img, truth = colour_scene(rng)
    kw = {"n_segments": 150, "compactness": 10.0, "start_label": 0, "sigma": 1.0}
    ours = sogm.slic(img, convert2lab=True, **kw)
    theirs = skimage_seg.slic(img, convert2lab=True, channel_axis=-1, **kw)
    a_ours, a_theirs = asa(ours, truth), asa(theirs, truth)
    print(f"Lab + sigma 1: ASA sogm {a_ours:.4f}, skimage {a_theirs:.4f}")
    assert a_ours >= a_theirs - 0.02
    assert 0.5 < (ours.max() + 1) / (theirs.max() + 1) < 2
    # The conversion is applied (compactness 10 means something else in Lab units).
    raw = sogm.slic(img, n_segments=150, compactness=10.0, sigma=1.0)
    assert not np.array_equal(raw, ours)
    # Smoothing helps on this noisy picture.
    rough = sogm.slic(img, convert2lab=True, n_segments=150, compactness=10.0)
    assert a_ours >= asa(rough, truth) - 0.005
    with pytest.raises(sogm.InvalidArgumentError, match="convert2lab"):
        sogm.slic(img[..., :2], convert2lab=True, n_segments=20)
