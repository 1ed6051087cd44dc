"""Paths through a grid: steps in order, their observations and true classes.

The paper reads the observation of every step of a trajectory from one of three sources:

- ``"cell"``: the cell's own layer probabilities (cell-wise input);
- ``"clustered"``: the statistics of the cell's supercell (the clustered grid);
- ``"point_cloud"``: the supercell point nearest to the cell centre, ignoring the
  supercells' shapes (the topometric point cloud).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _checks, _core
from .errors import InvalidArgumentError
from .supercell import Supercells

if TYPE_CHECKING:
    from .hmm import BakisHMM

__all__ = ["SOURCES", "decode", "observations", "traverse", "true_classes"]

SOURCES = ("cell", "clustered", "point_cloud")


def traverse(
    grid: _core.SemanticGrid, path: npt.ArrayLike
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """The cells a polyline passes, in order.

    Parameters
    ----------
    grid : SemanticGrid
    path : array_like, shape (P, 2)
        World points inside the map.

    Returns
    -------
    cells : ndarray of int64, shape (T, 2)
        ``(ix, iy)`` of each step.
    distance : ndarray, shape (T,)
        Metres along the path.
    """
    _checks.instance(grid, _core.SemanticGrid, "grid", "a SemanticGrid")
    return grid.traverse(path)


def _sigmoid(z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * z)))


def observations(
    grid: _core.SemanticGrid,
    cells: npt.ArrayLike,
    source: str = "cell",
    supercells: Supercells | None = None,
) -> npt.NDArray[np.float64]:
    """The observation (layer probabilities) of each step.

    Parameters
    ----------
    grid : SemanticGrid
    cells : array_like of int, shape (T, 2)
        ``(ix, iy)`` of the steps (from :func:`traverse`).
    source : {"cell", "clustered", "point_cloud"}, default "cell"
    supercells : Supercells, optional
        Needed for ``"clustered"`` and ``"point_cloud"``; its statistics must be of
        logits (``Supercells.from_grid``). Cells outside every supercell read 0.5.

    Returns
    -------
    ndarray, shape (T, N)
        Probabilities in the grid's layer order.
    """
    _checks.instance(grid, _core.SemanticGrid, "grid", "a SemanticGrid")
    _checks.choice(source, "source", SOURCES)
    if supercells is not None:
        _checks.instance(supercells, Supercells, "supercells", "Supercells")
    c = np.asarray(cells)
    if c.ndim != 2 or c.shape[1] != 2 or c.dtype.kind not in "iu":
        raise InvalidArgumentError(f"cells: expected integers of shape (T, 2), got {c.shape}")
    if (c < 0).any() or (c[:, 0] >= grid.width).any() or (c[:, 1] >= grid.height).any():
        raise InvalidArgumentError("cells: expected cells inside the map")
    ix, iy = c[:, 0], c[:, 1]
    if source == "cell":
        return grid.probabilities_of_cells(c)
    if supercells is None:
        raise InvalidArgumentError(f"supercells: source {source!r} needs the Supercells")
    if supercells.labels.shape != (grid.height, grid.width):
        raise InvalidArgumentError("supercells: expected supercells of this grid's shape")
    if supercells.feature_space != "logit":
        raise InvalidArgumentError("supercells: expected statistics of logits (from_grid)")
    if source == "clustered":
        labels = supercells.labels[iy, ix]
    else:
        centres = grid.cell_to_world(c)
        labels = supercells.nearest(centres)
    out = np.full((len(c), supercells.mean.shape[1]), 0.5)
    inside = labels >= 0
    out[inside] = _sigmoid(supercells.mean[labels[inside]])
    return out


def true_classes(truth: npt.ArrayLike, cells: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """The true class of each step of a path.

    Parameters
    ----------
    truth : array_like of int, shape (H, W)
        The class raster (for example ``simulate_mapping``'s ``truth``).
    cells : array_like of int, shape (T, 2)
        The path's cells ``(ix, iy)``, as :func:`traverse` lists them.

    Returns
    -------
    ndarray of int64, shape (T,)
        ``truth[iy, ix]`` of every step.
    """
    t = np.asarray(truth)
    c = np.asarray(cells)
    if t.ndim != 2:
        raise InvalidArgumentError(f"truth: expected an (H, W) raster, got shape {t.shape}")
    if c.ndim != 2 or c.shape[1] != 2 or c.dtype.kind not in "iu":
        raise InvalidArgumentError(f"cells: expected integers of shape (T, 2), got {c.shape}")
    if (c[:, 0] >= t.shape[1]).any() or (c[:, 1] >= t.shape[0]).any() or (c < 0).any():
        raise InvalidArgumentError("cells: expected cells inside the truth raster")
    return np.asarray(t[c[:, 1], c[:, 0]], dtype=np.int64)


def decode(
    grid: _core.SemanticGrid,
    path: npt.ArrayLike,
    model: BakisHMM | None = None,
    source: str = "clustered",
    supercells: Supercells | None = None,
) -> dict[str, Any]:
    """Decodes the class of every step of a planned path through a SOGM.

    Parameters
    ----------
    grid : SemanticGrid
        A map with the layers (anomaly, corner, obstacle) for the pretrained model, or
        the layers ``model`` was trained on.
    path : array_like, shape (P, 2)
        World points of the polyline, inside the map.
    model : BakisHMM, optional
        Default: ``sogm.pretrained("table-top")``.
    source : {"clustered", "cell", "point_cloud"}, default "clustered"
        Where each step's observation comes from.
    supercells : Supercells, optional
        For ``"clustered"`` and ``"point_cloud"``; default: ``Supercells.segment(grid)``.

    Returns
    -------
    dict
        ``cells`` ``(T, 2)`` int64 (ix, iy), ``points`` ``(T, 2)`` cell centres,
        ``distance`` ``(T,)`` metres along the path, ``observations`` ``(T, N)``,
        ``classes`` ``(T,)`` int64 (Viterbi), ``class_names`` list of str,
        ``proba`` ``(T, C)`` class posteriors.
    """
    from .hmm import BakisHMM

    _checks.instance(grid, _core.SemanticGrid, "grid", "a SemanticGrid")
    _checks.choice(source, "source", SOURCES)
    if supercells is not None:
        _checks.instance(supercells, Supercells, "supercells", "Supercells")
    if model is None:
        from .pretrained import pretrained

        model = pretrained("table-top")
    _checks.instance(model, BakisHMM, "model", "a BakisHMM")
    cells, distance = traverse(grid, path)
    if len(cells) == 0:
        raise InvalidArgumentError("path: expected a path that passes at least one cell")
    if source != "cell" and supercells is None:
        supercells = Supercells.segment(grid)
    obs = observations(grid, cells, source, supercells)
    return {
        "cells": cells,
        "points": grid.cell_to_world(cells),
        "distance": distance,
        "observations": obs,
        "classes": model.predict_classes(obs),
        "class_names": list(model.classes_),
        "proba": model.predict_class_proba(obs),
    }
