"""Quality of segmentations and of decoded classes (computed in the Rust core).

All functions take ``(H, W)`` integer rasters; cells labelled ``-1`` in ``labels`` are
left out. See ``sogm_core::supercell::metrics`` for the definitions.
"""

from __future__ import annotations

from typing import Any

import numpy.typing as npt

from . import _core

__all__ = [
    "achievable_segmentation_accuracy",
    "boundary_recall",
    "classification_scores",
    "compactness",
    "explained_variation",
    "macro_f1",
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


def classification_scores(
    truth: npt.ArrayLike, predicted: npt.ArrayLike, n_classes: int
) -> dict[str, Any]:
    """Confusion matrix ``(C, C)`` (rows true, columns decoded), per-class ``precision``,
    ``recall`` and ``f1`` ``(C,)``, and ``macro_f1``, over classes ``0..C-1``
    (scikit-learn's ``f1_score(average="macro", labels=range(C), zero_division=0)``)."""
    return _core.classification_scores(truth, predicted, int(n_classes))


def macro_f1(truth: npt.ArrayLike, predicted: npt.ArrayLike, n_classes: int) -> float:
    """Mean F1 over the classes ``0..C-1``."""
    return float(classification_scores(truth, predicted, n_classes)["macro_f1"])
