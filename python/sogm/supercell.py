"""Supercells: SLIC segmentation of (semantic) grids.

:func:`slic` takes scikit-image's parameter names and returns its kind of result (an
integer label array), running multi-channel SLIC in the Rust core on float input with any
number of channels.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import InvalidArgumentError

__all__ = ["slic"]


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

    Returns
    -------
    numpy.ndarray of int64, shape (H, W)
        Labels ``start_label .. start_label + L - 1``; ``-1`` for masked cells.

    Differences from ``skimage.segmentation.slic``: no colour conversion or smoothing
    (``convert2lab``/``sigma``), the search window is the original paper's ``2S x 2S``
    (scikit-image searches ``4S x 4S``), seeds move to the lowest gradient of their
    3 x 3 neighbourhood, masked cells are ``-1``.
    """
    arr = np.asarray(image)
    if arr.dtype.kind not in "fiub":
        raise InvalidArgumentError(f"image: expected real numbers, got dtype {arr.dtype}")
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
        s = np.asarray(spacing, dtype=float).ravel()
        if s.shape != (2,):
            raise InvalidArgumentError(f"spacing: expected (sy, sx), got {spacing!r}")
        sp = (float(s[0]), float(s[1]))
    weights = None
    if feature_weights is not None:
        weights = [float(v) for v in np.asarray(feature_weights, dtype=float).ravel()]
    labels, _ = _core.slic(
        arr,
        int(n_segments),
        float(compactness),
        int(max_num_iter),
        sp,
        weights,
        bool(slic_zero),
        bool(enforce_connectivity),
        float(min_size_factor),
        float(max_size_factor),
        float(tol),
        None if mask is None else np.asarray(mask),
    )
    if start_label:
        labels[labels >= 0] += int(start_label)
    return labels
