"""The paper's baselines for path decoding (computed in the Rust core).

- :func:`majority`: every step gets the most frequent training class;
- :func:`stratified`: every step is drawn from the training class distribution (seeded);
- :func:`kmeans`: k-means with ``k = C`` started at the hand-chosen class means (on the
  logits of the observations), so that cluster ``c`` is class ``c``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import InvalidArgumentError

__all__ = ["kmeans", "majority", "stratified"]


def majority(train_classes: npt.ArrayLike, n_classes: int, n: int) -> npt.NDArray[np.int64]:
    """``n`` steps of the majority class of ``train_classes``."""
    return np.full(int(n), _core.majority_class(train_classes, int(n_classes)), dtype=np.int64)


def stratified(
    train_classes: npt.ArrayLike, n_classes: int, n: int, seed: int
) -> npt.NDArray[np.int64]:
    """``n`` steps drawn from the class distribution of ``train_classes``, seeded."""
    return _core.stratified_random(train_classes, int(n_classes), int(n), int(seed))


def kmeans(
    observations: npt.ArrayLike,
    class_means: npt.ArrayLike,
    transform: Literal["identity", "logit"] = "logit",
    eps: float = _core.DEFAULT_EPS,
    max_iter: int = 100,
) -> npt.NDArray[np.int64]:
    """Cluster index (= class) of each observation ``(T, F)``, from ``class_means``
    ``(C, F)`` in observation space."""
    x = np.asarray(observations, dtype=float)
    m = np.asarray(class_means, dtype=float)
    if x.ndim != 2 or m.ndim != 2 or x.shape[1] != m.shape[1]:
        raise InvalidArgumentError(
            f"observations/class_means: expected (T, F) and (C, F), got {x.shape} and {m.shape}"
        )
    z = _core.transform(x, transform, eps)
    zm = _core.transform(m, transform, eps)
    return _core.kmeans(z, zm, int(max_iter), 1e-9)[1]
