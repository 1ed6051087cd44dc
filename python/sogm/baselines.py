"""The paper's baselines for path decoding (computed in the Rust core).

- :func:`majority`: every step gets the most frequent training class;
- :func:`stratified`: every step is drawn from the training class distribution (seeded);
- :func:`kmeans`: k-means with ``k = C`` started at the hand-chosen class means (on the
  logits of the observations), so that cluster ``c`` is class ``c``;
- :func:`nearest_mean`: every step on its own gets the class whose hand-chosen mean is
  nearest: the Bakis HMM's initial emissions without its sequence model, which measures
  what the sequence model adds.
"""

from __future__ import annotations

from typing import Literal, cast

import numpy as np
import numpy.typing as npt

from . import _checks, _core
from .errors import InvalidArgumentError

__all__ = ["kmeans", "majority", "nearest_mean", "stratified"]


def majority(train_classes: npt.ArrayLike, n_classes: int, n: int) -> npt.NDArray[np.int64]:
    """The majority-class baseline.

    Parameters
    ----------
    train_classes : array_like of int, shape (T_train,)
        The classes of the training steps, in ``0..C-1``.
    n_classes : int
        ``C``.
    n : int
        Number of steps to decode.

    Returns
    -------
    ndarray of int64, shape (n,)
        The most frequent training class everywhere (the lowest class on ties).
    """
    n = _checks.integer(n, "n", 0, 2**63)  # numpy lengths are int64
    return np.full(
        n,
        _core.majority_class(train_classes, _checks.integer(n_classes, "n_classes", 1)),
        dtype=np.int64,
    )


def stratified(
    train_classes: npt.ArrayLike, n_classes: int, n: int, seed: int
) -> npt.NDArray[np.int64]:
    """The stratified random baseline.

    Parameters
    ----------
    train_classes : array_like of int, shape (T_train,)
        The classes of the training steps, in ``0..C-1``.
    n_classes : int
        ``C``.
    n : int
        Number of steps to decode.
    seed : int
        The same seed gives the same classes.

    Returns
    -------
    ndarray of int64, shape (n,)
        Classes drawn independently from the training class distribution.
    """
    return _core.stratified_random(
        train_classes,
        _checks.integer(n_classes, "n_classes", 1),
        _checks.integer(n, "n"),
        _checks.seed(seed),
    )


def kmeans(
    observations: npt.ArrayLike,
    class_means: npt.ArrayLike,
    transform: Literal["identity", "logit"] = "logit",
    eps: float = _core.DEFAULT_EPS,
    max_iter: int = 100,
) -> npt.NDArray[np.int64]:
    """The k-means baseline: Lloyd's k-means with ``k = C``, started at the class means
    so that cluster ``c`` is class ``c``.

    Parameters
    ----------
    observations : array_like, shape (T, F)
        The observation of every step (probabilities with ``transform="logit"``).
    class_means : array_like, shape (C, F)
        The hand-chosen mean of every class, in observation space.
    transform : {"logit", "identity"}, default "logit"
        The space the distances are measured in (the HMM's emission space).
    eps : float, default DEFAULT_EPS
        Probabilities are clipped to ``[eps, 1 - eps]`` before the logit.
    max_iter : int, default 100
        Most Lloyd iterations (0: :func:`nearest_mean`). They stop earlier where no
        centre moved farther than 1e-9 times the observations' spread (the root mean
        feature variance in the chosen space), whatever the observations' unit.

    Returns
    -------
    ndarray of int64, shape (T,)
        The cluster (= class) of every step.
    """
    transform = cast(
        Literal["identity", "logit"],
        _checks.choice(transform, "transform", ("logit", "identity")),
    )
    x = _checks.reals(observations, "observations")
    m = _checks.reals(class_means, "class_means")
    if x.ndim != 2 or m.ndim != 2 or x.shape[1] != m.shape[1]:
        raise InvalidArgumentError(
            f"observations/class_means: expected (T, F) and (C, F), got {x.shape} and {m.shape}"
        )
    for name, values, rows in (("observations", x, "step"), ("class_means", m, "class")):
        if values.shape[0] == 0:
            raise InvalidArgumentError(f"{name}: expected at least one {rows}, got none")
        if not np.isfinite(values).all():
            raise InvalidArgumentError(f"{name}: expected finite values")
        if transform == "logit" and ((values < 0) | (values > 1)).any():
            raise InvalidArgumentError(
                f"{name}: expected probabilities in [0, 1] with transform='logit'"
            )
    z = _core.transform(x, transform, eps)
    zm = _core.transform(m, transform, eps)
    return _core.kmeans(z, zm, _checks.integer(max_iter, "max_iter"), 1e-9)[1]


def nearest_mean(
    observations: npt.ArrayLike,
    class_means: npt.ArrayLike,
    transform: Literal["identity", "logit"] = "logit",
    eps: float = _core.DEFAULT_EPS,
) -> npt.NDArray[np.int64]:
    """Class of each observation ``(T, F)`` taken step by step: the nearest of
    ``class_means`` ``(C, F)`` (observation space) in the transformed space, the lowest
    class on ties.

    It is :func:`kmeans` with no iteration. Up to the small symmetry-breaking jitter of
    the state means, it is also what a :class:`~sogm.hmm.BakisHMM` with one component per
    state, one variance everywhere and the emissions kept at the class means would decode
    if its transitions carried no information. So the HMM's gain over it is what the
    sequence model (and with it the Bakis length) adds.

    Parameters
    ----------
    observations : array_like, shape (T, F)
        The observation of every step (probabilities with ``transform="logit"``).
    class_means : array_like, shape (C, F)
        The hand-chosen mean of every class, in observation space.
    transform : {"logit", "identity"}, default "logit"
        The space the distances are measured in (the HMM's emission space).
    eps : float, default DEFAULT_EPS
        Probabilities are clipped to ``[eps, 1 - eps]`` before the logit.

    Returns
    -------
    ndarray of int64, shape (T,)
    """
    return kmeans(observations, class_means, transform, eps, max_iter=0)
