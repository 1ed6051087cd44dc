"""Supercells: SLIC segmentation of (semantic) grids.

:func:`slic` takes scikit-image's parameter names and returns its kind of result (an
integer label array), running multi-channel SLIC in the Rust core on float input with any
number of channels.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _checks, _core
from .errors import InvalidArgumentError

__all__ = ["Supercells", "gaussian_filter", "rgb_to_lab", "slic"]


def slic(
    image: npt.ArrayLike,
    n_segments: int = 100,
    compactness: float = 10.0,
    max_num_iter: int = 10,
    spacing: Any = None,
    enforce_connectivity: bool = True,
    min_size_factor: float = 0.5,
    max_size_factor: float = 3,
    slic_zero: bool = False,
    start_label: int = 0,
    mask: npt.ArrayLike | None = None,
    *,
    channel_axis: int | None = -1,
    feature_weights: npt.ArrayLike | None = None,
    tol: float = 0.0,
    sigma: float | Sequence[float] = 0.0,
    convert2lab: bool | None = None,
    subsample_stride: int = 1,
) -> npt.NDArray[np.int64]:
    """Segments a 2-D grid into supercells with SLIC.

    Parameters
    ----------
    image : array_like, shape (H, W, C) or (H, W)
        Features of every cell, any real dtype (no colour conversion: the features are
        used as they are; for SOGMs pass the logits of the layer probabilities).
    n_segments : int, default 100
        Approximate number of supercells, ``1 <= n_segments <=`` the unmasked cells.
    compactness : float, default 10.0
        scikit-image's meaning: the distance is ``|f - mu|^2 / compactness^2 +
        |p - p_k|^2 / S^2`` with ``S = sqrt(N / n_segments)``.
    max_num_iter : int, default 10
    spacing : (float, float), optional
        Cell spacing along ``(y, x)``.
    enforce_connectivity : bool, default True
        Every label one 4-connected piece; pieces under ``min_size_factor * N / K``
        cells join a neighbour, none grows beyond ``max_size_factor * N / K``.
    min_size_factor, max_size_factor : float, default 0.5, 3
    slic_zero : bool, default False
        SLICO: adaptive compactness per supercell.
    start_label : int, default 0
        The first label.
    mask : array_like of bool, shape (H, W), optional
        Cells to segment; the others (for example never-observed cells) get label ``-1``
        (scikit-image gives them 0).
    channel_axis : int or None, default -1
        Axis of the features; None for a single-channel ``(H, W)`` image.
    feature_weights : array_like, shape (C,), optional
        Weight of each feature in the distance.
    tol : float, default 0.0
        Stop early when no centre moves more than ``tol`` cells.
    sigma : float or (float, float), default 0.0
        Width of a Gaussian smoothing of the (rescaled) features before segmenting, in
        cells; a single value is divided by ``spacing``, a pair ``(sigma_y, sigma_x)`` is
        taken as given (scikit-image's rules; see :func:`gaussian_filter`).
    convert2lab : bool or None, default None
        ``True``: the three channels are sRGB and are segmented in CIELAB (see
        :func:`rgb_to_lab`), with ``compactness`` in Lab units as in scikit-image.
        ``None`` and ``False``: the features are used as they are.
    subsample_stride : int, default 1
        Subsampled iterations, fast-slic's idea: every iteration ``i`` but the last
        assigns, and updates the centres from, only the rows ``y % subsample_stride ==
        i % subsample_stride``; the last assigns every row to the final centres, so that
        as in plain SLIC the labels are those of the ``max_num_iter``-th assignment. 1
        is plain SLIC; 3 (fast-slic's default) takes about 55 % of its time, at better
        quality on the README's W-SLIC benchmark.

    Returns
    -------
    numpy.ndarray of int64, shape (H, W)
        Labels ``start_label .. start_label + L - 1``; ``-1`` for masked cells.

    Differences from ``skimage.segmentation.slic``: ``convert2lab=None`` converts nothing
    (scikit-image converts any 3-channel image, which a 3-layer SOGM is not), the search
    window is the original paper's ``2S x 2S`` (scikit-image searches ``4S x 4S``), seeds
    move to the lowest gradient of their 3 x 3 neighbourhood, masked cells are ``-1``,
    ``start_label`` may be any integer, and the counts must be integers, the other numbers
    real numbers and the switches ``True`` or ``False`` (scikit-image converts a string
    or a float it is given; here ``"10"`` or ``20.5`` is refused). As in scikit-image the
    features are first rescaled jointly to ``[0, 1]``, then converted to Lab, then smoothed.
    """
    arr = np.asarray(image)
    if arr.dtype.kind not in "fiub":
        raise InvalidArgumentError(f"image: expected real numbers, got dtype {arr.dtype}")
    if channel_axis is not None:
        _checks.integer(channel_axis, "channel_axis", -3, 3)
    if channel_axis is None:
        if arr.ndim != 2:
            raise InvalidArgumentError(
                f"image: expected an (H, W) array with channel_axis=None, got shape {arr.shape}"
            )
        arr = arr[..., None]
    else:
        if arr.ndim != 3:
            raise InvalidArgumentError(f"image: expected an (H, W, C) array, got shape {arr.shape}")
        arr = np.moveaxis(arr, channel_axis, -1)
    if arr.shape[2] == 0:
        raise InvalidArgumentError("image: expected at least one channel (C >= 1), got C = 0")
    if spacing is None:
        sp = (1.0, 1.0)
    else:
        s = _checks.reals(spacing, "spacing").ravel()
        if s.shape != (2,):
            raise InvalidArgumentError(f"spacing: expected (sy, sx), got {spacing!r}")
        sp = (float(s[0]), float(s[1]))
    weights = None
    if feature_weights is not None:
        weights = [float(v) for v in _checks.reals(feature_weights, "feature_weights").ravel()]
    widths = _sigma_arg(sigma, sp)
    if not (convert2lab is None or isinstance(convert2lab, (bool, np.bool_))):
        raise InvalidArgumentError(
            f"convert2lab: expected True, False or None, got {convert2lab!r:.80}"
        )
    # Labels stay int64: a start beyond +-2^62 would overflow them.
    start = _checks.integer(start_label, "start_label", -(2**62), 2**62)
    labels, _ = _core.slic(
        arr,
        _checks.whole(n_segments, "n_segments"),
        _checks.number(compactness, "compactness"),
        _checks.whole(max_num_iter, "max_num_iter"),
        sp,
        weights,
        _checks.flag(slic_zero, "slic_zero"),
        _checks.flag(enforce_connectivity, "enforce_connectivity"),
        _checks.number(min_size_factor, "min_size_factor"),
        _checks.number(max_size_factor, "max_size_factor"),
        _checks.number(tol, "tol"),
        None if mask is None else np.asarray(mask),
        widths,
        bool(convert2lab),
        _checks.whole(subsample_stride, "subsample_stride"),
    )
    if start:
        labels[labels >= 0] += start
    return labels


def _sigma_arg(sigma: Any, spacing: tuple[float, float]) -> tuple[float, float]:
    """scikit-image's rule: one width is divided by the spacing, a pair is as given."""
    s = _checks.reals(sigma, "sigma")
    if s.ndim == 0:
        v = float(s)
        # A bad spacing is left to the spacing check, with its own message.
        scale = all(np.isfinite(d) and d > 0 for d in spacing)
        widths = (v / spacing[0], v / spacing[1]) if v and scale else (v, v)
    elif s.shape == (2,):
        widths = (float(s[0]), float(s[1]))
    else:
        raise InvalidArgumentError(
            f"sigma: expected a number or a pair (sigma_y, sigma_x), got {sigma!r}"
        )
    if not all(np.isfinite(w) and w >= 0 for w in widths):
        raise InvalidArgumentError(f"sigma: expected finite widths >= 0, got {sigma!r}")
    return widths


def gaussian_filter(
    image: npt.ArrayLike, sigma: float | Sequence[float]
) -> npt.NDArray[np.float64]:
    """Gaussian smoothing of every channel of a grid, as ``slic(sigma=...)`` does.

    Parameters
    ----------
    image : array_like, shape (H, W, C) or (H, W)
    sigma : float or (float, float)
        Standard deviation in cells, for both axes or as ``(sigma_y, sigma_x)``.

    Returns
    -------
    numpy.ndarray of float64, the shape of ``image``
        scipy's ``gaussian_filter(image, (sigma_y, sigma_x, 0), mode="reflect",
        truncate=4.0)``: a kernel truncated at 4 standard deviations, the grid mirrored
        about its border.
    """
    arr = _checks.reals(image, "image", bools=True)
    flat = arr.ndim == 2
    if flat:
        arr = arr[..., None]
    widths = _sigma_arg(sigma, (1.0, 1.0))
    out = _core.gaussian_filter(arr, widths)
    return out[..., 0] if flat else out


def rgb_to_lab(image: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """sRGB to CIELAB (D65 white, 2° observer), as scikit-image's ``rgb2lab``.

    Parameters
    ----------
    image : array_like, shape (H, W, 3)
        sRGB in ``[0, 1]``.

    Returns
    -------
    numpy.ndarray of float64, shape (H, W, 3)
        ``L`` in ``[0, 100]``, ``a`` and ``b``.
    """
    return _core.rgb_to_lab(_checks.reals(image, "image", bools=True))


def _sigmoid(z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * z)))


class Supercells:
    """Supercells of a grid: per-supercell statistics, the clustered grid, the point cloud.

    Parameters
    ----------
    labels : array_like of int, shape (H, W)
        Labels ``0..L-1``; ``-1`` for cells outside every supercell (masked).
    features : array_like, shape (H, W, F) or (H, W)
        The features the statistics are taken of.
    resolution : float, default 1.0
        Metres per cell, for world coordinates.
    origin : (float, float), default (0.0, 0.0)
        World coordinates of the corner of cell ``(0, 0)``.
    feature_space : {"logit", "probability", "other"}, default "logit"
        What ``features`` are; with ``"logit"`` the statistics are also given as
        probabilities (``mean_probability``, ``var_probability``: of the cells'
        probabilities).

    Attributes
    ----------
    n : int
        Number of supercells ``L``.
    size : ndarray of int64, shape (L,)
    centroid : ndarray, shape (L, 2)
        ``(x, y)`` in cell units (cell centres at ``+0.5``).
    centroid_world : ndarray, shape (L, 2)
    mean, var : ndarray, shape (L, F)
    mean_probability, var_probability : ndarray, shape (L, F) or None
    bbox : ndarray of int64, shape (L, 4)
        ``[ix_min, iy_min, ix_max, iy_max]``, inclusive.
    adjacency : list of list of int
    """

    def __init__(
        self,
        labels: npt.ArrayLike,
        features: npt.ArrayLike,
        resolution: float = 1.0,
        origin: Sequence[float] | npt.NDArray[np.floating[Any]] = (0.0, 0.0),
        feature_space: str = "logit",
    ) -> None:
        try:
            lab = np.asarray(labels)
        except ValueError:  # ragged nested sequences
            lab = np.asarray(None)
        if lab.dtype.kind not in "iu":
            raise InvalidArgumentError(
                f"labels: expected integer supercell labels, got {labels!r:.80}"
            )
        feat = _checks.reals(features, "features")
        if feat.ndim == 2:
            feat = feat[..., None]
        if lab.ndim != 2 or feat.ndim != 3 or feat.shape[:2] != lab.shape:
            raise InvalidArgumentError(
                f"labels/features: expected (H, W) and (H, W, F) of the same H, W, "
                f"got {lab.shape} and {np.shape(features)}"
            )
        res = _checks.number(resolution, "resolution")
        if not (np.isfinite(res) and res > 0):
            raise InvalidArgumentError(f"resolution: expected a number > 0, got {resolution!r}")
        corner = _checks.reals(origin, "origin")
        if corner.shape != (2,) or not np.all(np.isfinite(corner)):
            raise InvalidArgumentError(
                f"origin: expected a finite point (x, y), got {origin!r:.80}"
            )
        _checks.choice(feature_space, "feature_space", ("logit", "probability", "other"))
        stats = _core.supercell_stats(lab, feat)
        self.labels = np.asarray(lab, dtype=np.int64)
        self.features = feat
        self.resolution = res
        self.origin = (float(corner[0]), float(corner[1]))
        self.feature_space = feature_space
        self.size = stats["size"]
        self.centroid = stats["centroid"]
        self.mean = stats["mean"]
        self.var = stats["var"]
        self.bbox = stats["bbox"]
        self.adjacency = stats["adjacency"]
        self.n = int(self.size.shape[0])
        self.centroid_world = np.asarray(self.origin) + self.centroid * self.resolution
        self.mean_probability: npt.NDArray[np.float64] | None = None
        self.var_probability: npt.NDArray[np.float64] | None = None
        if feature_space == "logit":
            pstats = _core.supercell_stats(lab, _sigmoid(feat))
            self.mean_probability = pstats["mean"]
            self.var_probability = pstats["var"]

    def __repr__(self) -> str:
        h, w = self.labels.shape
        return (
            f"Supercells(n={self.n}, grid=({h}, {w}), features={self.features.shape[-1]}, "
            f"feature_space={self.feature_space!r}, resolution={self.resolution}, "
            f"origin={self.origin})"
        )

    @classmethod
    def from_grid(
        cls, grid: _core.SemanticGrid, labels: npt.ArrayLike, eps: float = _core.DEFAULT_EPS
    ) -> Supercells:
        """Supercells over a grid's layers from a segmentation made elsewhere.

        Parameters
        ----------
        grid : SemanticGrid
            The map; the statistics are taken of the logits of its layer probabilities,
            and world coordinates come from its geometry.
        labels : array_like of int, shape (H, W)
            Supercell labels ``0..L-1`` of the grid's cells, ``-1`` outside every one.
        eps : float, default DEFAULT_EPS
            Probabilities are clipped to ``[eps, 1 - eps]`` before the logit.

        Returns
        -------
        Supercells
            With ``feature_space="logit"``.
        """
        _checks.instance(grid, _core.SemanticGrid, "grid", "a SemanticGrid")
        logits = _core.transform(grid.probabilities(), "logit", eps)
        return cls(labels, logits, grid.resolution, grid.origin, "logit")

    @classmethod
    def segment(
        cls,
        grid: _core.SemanticGrid,
        cells_per_supercell: float = 150,
        compactness: float = 0.3,
        mask_unobserved: bool = True,
        eps: float = _core.DEFAULT_EPS,
        subsample_stride: int = 1,
    ) -> Supercells:
        """Segments a grid into supercells the way the experiment does: SLIC on the
        logits of the layer probabilities with about ``cells_per_supercell`` cells per
        supercell, never-observed cells masked out (label -1) unless
        ``mask_unobserved=False``.

        Parameters
        ----------
        grid : SemanticGrid
        cells_per_supercell : float, default 150
            Number of (observed) cells divided by the number of seeds, at least 1
            (``inf``: one supercell).
        compactness : float, default 0.3
            As in :func:`slic` (the features are first rescaled jointly to [0, 1]).
        mask_unobserved : bool, default True
        eps : float
            Clipping of the probabilities before the logit.
        subsample_stride : int, default 1
            As in :func:`slic`: 3 runs fast-slic's subsampled iterations.

        Returns
        -------
        Supercells
            Statistics of the logits, labels of shape ``(H, W)``.
        """
        _checks.instance(grid, _core.SemanticGrid, "grid", "a SemanticGrid")
        if not _checks.number(cells_per_supercell, "cells_per_supercell") >= 1:
            raise InvalidArgumentError(
                f"cells_per_supercell: expected a number >= 1, got {cells_per_supercell!r}"
            )
        logits = _core.transform(grid.probabilities(), "logit", eps)
        observed = grid.observed
        masked = _checks.flag(mask_unobserved, "mask_unobserved")
        n_cells = int(observed.sum()) if masked else observed.size
        labels = slic(
            logits,
            n_segments=max(1, int(n_cells / cells_per_supercell)),
            compactness=compactness,
            mask=observed if masked else None,
            subsample_stride=subsample_stride,
        )
        return cls(labels, logits, grid.resolution, grid.origin, "logit")

    def clustered(self, fill: float = np.nan) -> npt.NDArray[np.float64]:
        """The clustered grid: every cell reads its supercell's mean.

        Parameters
        ----------
        fill : float, default nan
            The value of cells outside every supercell (label -1).

        Returns
        -------
        ndarray, shape (H, W, F)
            In the space of ``features`` (logits for ``feature_space="logit"``).
        """
        out = np.full(self.features.shape, _checks.number(fill, "fill"), dtype=np.float64)
        inside = self.labels >= 0
        out[inside] = self.mean[self.labels[inside]]
        return out

    def point_cloud(self) -> dict[str, npt.NDArray[Any]]:
        """The topometric point cloud: one point per non-empty supercell, its shape
        forgotten.

        Returns
        -------
        dict of str to ndarray
            ``label`` ``(P,)``, ``xy`` ``(P, 2)`` (world coordinates of the centroid),
            ``size`` ``(P,)``, ``mean`` and ``var`` ``(P, F)``, and for logit features
            also ``mean_probability`` and ``var_probability`` ``(P, F)``.
        """
        keep = np.nonzero(self.size > 0)[0]
        cloud: dict[str, npt.NDArray[Any]] = {
            "label": keep,
            "xy": self.centroid_world[keep],
            "size": self.size[keep],
            "mean": self.mean[keep],
            "var": self.var[keep],
        }
        if self.mean_probability is not None and self.var_probability is not None:
            cloud["mean_probability"] = self.mean_probability[keep]
            cloud["var_probability"] = self.var_probability[keep]
        return cloud

    def nearest(self, points: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """The supercell whose centroid is nearest to each world point (the point-cloud
        reading of a path: it ignores the supercells' shapes).

        Parameters
        ----------
        points : array_like, shape (n, 2)
            World coordinates ``(x, y)``.

        Returns
        -------
        ndarray of int64, shape (n,)
            Supercell labels (lowest label on ties).
        """
        keep = np.nonzero(self.size > 0)[0]
        idx = _core.nearest_points(self.centroid_world[keep], _checks.reals(points, "points"))
        return np.asarray(keep[idx], dtype=np.int64)

    def refine(
        self,
        split_variance: float | None = None,
        merge_difference: float | None = None,
        max_rounds: int = 8,
    ) -> Supercells:
        """Variance-driven refinement: splits, then merges supercells (see
        ``sogm_core::supercell::refine``).

        Parameters
        ----------
        split_variance : float, optional
            Every supercell whose variance exceeds it in some feature is split in two
            by 2-means on its features, repeatedly; no splitting when omitted.
        merge_difference : float, optional
            Adjacent supercells whose means differ by less than it in every feature are
            merged, closest pairs first; no merging when omitted.
        max_rounds : int, default 8
            Most splitting rounds.

        Returns
        -------
        Supercells
            New supercells over the same features; this one is unchanged.
        """
        labels = _core.refine(
            self.labels,
            self.features,
            split_variance,
            merge_difference,
            _checks.whole(max_rounds, "max_rounds"),
        )
        return Supercells(labels, self.features, self.resolution, self.origin, self.feature_space)
