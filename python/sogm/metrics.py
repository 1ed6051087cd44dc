"""Quality of a segmentation against ground truth (computed in the Rust core).

All functions take ``(H, W)`` integer rasters; cells labelled ``-1`` in ``labels`` are
left out. See ``sogm_core::supercell::metrics`` for the definitions.
"""

from __future__ import annotations

import numpy.typing as npt

from . import _core

__all__ = [
    "achievable_segmentation_accuracy",
    "boundary_recall",
    "compactness",
    "explained_variation",
    "undersegmentation_error",
]


def achievable_segmentation_accuracy(labels: npt.ArrayLike, truth: npt.ArrayLike) -> float:
    """ASA: accuracy of the best labelling constant on each supercell."""
    return _core.segmentation_metric("asa", labels, truth)


def undersegmentation_error(labels: npt.ArrayLike, truth: npt.ArrayLike) -> float:
    """Undersegmentation error after Neubert and Protzel (lower is better)."""
    return _core.segmentation_metric("ue", labels, truth)


def boundary_recall(labels: npt.ArrayLike, truth: npt.ArrayLike, tol: int = 2) -> float:
    """Fraction of ground-truth boundary cells within ``tol`` cells of a segment boundary."""
    return _core.segmentation_metric("boundary_recall", labels, truth, tol=int(tol))


def explained_variation(labels: npt.ArrayLike, features: npt.ArrayLike) -> float:
    """Share of the features' variance explained by the supercell means."""
    return _core.segmentation_metric("explained_variation", labels, features=features)


def compactness(labels: npt.ArrayLike) -> float:
    """Schick et al.'s compactness: size-weighted isoperimetric quotient."""
    return _core.segmentation_metric("compactness", labels)
