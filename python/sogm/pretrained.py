"""Pretrained models shipped inside the package.

``table-top``
    A :class:`~sogm.hmm.BakisHMM` of the full protocol's default Bakis length (10
    states per class) over the classes ``ground``, ``table``, ``object``, trained
    unsupervised (Baum-Welch from the hand-chosen class means) on the clustered
    (supercell) observations of the paths across the training scenes of repetition 0 of
    the full protocol (``sogm.experiment.DEFAULT_CONFIG``). It decodes paths read from a
    SOGM with the layers in the default order (anomaly, corner, obstacle), as
    probabilities, one row per step.

Regenerate it with ``python scripts/make_pretrained.py`` (it calls
:func:`sogm.experiment.pretrain` and writes ``python/sogm/models/table-top.json``); a
test checks that the shipped file is what that produces.
"""

from __future__ import annotations

from importlib import resources

from .errors import InvalidArgumentError
from .hmm import BakisHMM

__all__ = ["available", "pretrained"]

_MODELS = {"table-top": "table-top.json"}


def available() -> list[str]:
    """Names of the shipped models.

    Returns
    -------
    list of str
        Names :func:`pretrained` accepts, sorted.
    """
    return sorted(_MODELS)


def pretrained(name: str = "table-top") -> BakisHMM:
    """A shipped, trained model.

    Parameters
    ----------
    name : str, default "table-top"
        One of :func:`available`.

    Returns
    -------
    BakisHMM
        Ready to decode: ``model.predict_classes(X)`` with ``X`` of shape
        ``(n_steps, 3)``, layer probabilities (anomaly, corner, obstacle).

    Examples
    --------
    >>> import numpy as np, sogm
    >>> model = sogm.pretrained("table-top")
    >>> model.classes_
    ['ground', 'table', 'object']
    >>> model.predict_classes(np.full((20, 3), 0.5)).shape
    (20,)
    """
    if not isinstance(name, str) or name not in _MODELS:
        raise InvalidArgumentError(f"name: expected one of {available()}, got {name!r:.80}")
    source = resources.files("sogm") / "models" / _MODELS[name]
    with resources.as_file(source) as path:
        return BakisHMM.load(path)
