"""Quality of segmentations and of decoded classes (computed in the Rust core).

All functions take ``(H, W)`` integer rasters; cells labelled ``-1`` in ``labels`` are
left out. See ``sogm_core::supercell::metrics`` for the definitions.
"""

from __future__ import annotations

from typing import Any

import numpy.typing as npt

from . import _checks, _core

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
    """ASA: the accuracy of the best labelling that is constant on each supercell.

    Parameters
    ----------
    labels : array_like of int, shape (H, W)
        Supercell labels; ``-1`` cells are left out.
    truth : array_like of int, shape (H, W)
        Ground-truth classes (or segments) of the same cells.

    Returns
    -------
    float
        In ``[0, 1]``, higher is better: each supercell takes its most frequent true
        class.
    """
    return _core.segmentation_metric("asa", labels, truth)


def undersegmentation_error(labels: npt.ArrayLike, truth: npt.ArrayLike) -> float:
    """Undersegmentation error after Neubert and Protzel.

    Parameters
    ----------
    labels : array_like of int, shape (H, W)
        Supercell labels; ``-1`` cells are left out.
    truth : array_like of int, shape (H, W)
        Ground-truth classes (or segments) of the same cells.

    Returns
    -------
    float
        ``>= 0``, lower is better: the share of cells by which supercells leak over
        the true segments they overlap (the smaller side of each overlap counted).
    """
    return _core.segmentation_metric("ue", labels, truth)


def boundary_recall(labels: npt.ArrayLike, truth: npt.ArrayLike, tol: int = 2) -> float:
    """Boundary recall: the share of ground-truth boundary cells near a supercell
    boundary.

    Parameters
    ----------
    labels : array_like of int, shape (H, W)
        Supercell labels; ``-1`` cells are left out.
    truth : array_like of int, shape (H, W)
        Ground-truth classes (or segments) of the same cells.
    tol : int, default 2
        How far (in cells, Chebyshev distance) a supercell boundary may lie.

    Returns
    -------
    float
        In ``[0, 1]``, higher is better.
    """
    tol = _checks.integer(tol, "tol", 0)
    return _core.segmentation_metric("boundary_recall", labels, truth, tol=tol)


def explained_variation(labels: npt.ArrayLike, features: npt.ArrayLike) -> float:
    """Explained variation: the share of the features' variance that the supercell
    means explain.

    Parameters
    ----------
    labels : array_like of int, shape (H, W)
        Supercell labels; ``-1`` cells are left out.
    features : array_like, shape (H, W, F) or (H, W)
        The features segmented.

    Returns
    -------
    float
        In ``[0, 1]``, higher is better (1: every supercell is constant).
    """
    return _core.segmentation_metric("explained_variation", labels, features=features)


def compactness(labels: npt.ArrayLike) -> float:
    """Schick et al.'s compactness: the size-weighted isoperimetric quotient.

    Parameters
    ----------
    labels : array_like of int, shape (H, W)
        Supercell labels; ``-1`` cells are left out.

    Returns
    -------
    float
        In ``(0, 1]``, higher is more compact (1: discs).
    """
    return _core.segmentation_metric("compactness", labels)


def classification_scores(
    truth: npt.ArrayLike, predicted: npt.ArrayLike, n_classes: int
) -> dict[str, Any]:
    """Per-class and macro scores of decoded classes.

    Parameters
    ----------
    truth, predicted : array_like of int, shape (T,)
        True and decoded class of every step, in ``0..C-1``.
    n_classes : int
        ``C``; a class that never occurs still counts (with F1 0).

    Returns
    -------
    dict
        ``confusion`` ``(C, C)`` (rows true, columns decoded), ``precision``, ``recall``
        and ``f1`` ``(C,)``, and ``macro_f1``: scikit-learn's ``f1_score(average="macro",
        labels=range(C), zero_division=0)``.
    """
    return _core.classification_scores(truth, predicted, _checks.integer(n_classes, "n_classes", 1))


def macro_f1(truth: npt.ArrayLike, predicted: npt.ArrayLike, n_classes: int) -> float:
    """Macro F1: the mean F1 over the classes, the experiment's score.

    Parameters
    ----------
    truth, predicted : array_like of int, shape (T,)
        True and decoded class of every step, in ``0..C-1``.
    n_classes : int
        ``C``.

    Returns
    -------
    float
        As :func:`classification_scores`'s ``macro_f1``.
    """
    return float(classification_scores(truth, predicted, n_classes)["macro_f1"])
