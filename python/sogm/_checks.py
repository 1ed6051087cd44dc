"""Checks of the plain arguments the Python wrappers pass on to the compiled core."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import ArgumentTypeError, InvalidArgumentError


def _is_integer(value: Any) -> bool:
    """A Python or numpy integer, and not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def integer(value: Any, name: str, lo: int = 0, hi: int | None = None) -> int:
    """``value`` as an ``int`` if it is a Python or numpy integer (not a bool) in
    ``[lo, hi)``; otherwise an ``InvalidArgumentError`` naming ``name``.

    A float such as ``2.7`` or a string such as ``"3"`` is refused, never truncated or
    parsed.
    """
    if _is_integer(value) and int(value) >= lo and (hi is None or int(value) < hi):
        return int(value)
    bound = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi})"
    raise InvalidArgumentError(f"{name}: expected {bound}, got {value!r:.80}")


def whole(value: Any, name: str) -> int:
    """``value`` as an ``int`` if it is a Python or numpy integer (not a bool), whatever
    its sign (the core checks the range); otherwise an ``InvalidArgumentError``."""
    if _is_integer(value):
        return int(value)
    raise InvalidArgumentError(f"{name}: expected an integer, got {value!r:.80}")


def seed(value: Any, name: str = "seed") -> int:
    """A seed: an integer in ``[0, 2**64)``."""
    if _is_integer(value) and 0 <= int(value) < 2**64:
        return int(value)
    raise InvalidArgumentError(f"{name}: expected an integer in [0, 2**64), got {value!r:.80}")


def optional_seed(value: Any, name: str) -> int | None:
    """A seed or ``None`` (hmmlearn's ``random_state``)."""
    if value is None:
        return None
    if _is_integer(value) and 0 <= int(value) < 2**64:
        return int(value)
    raise InvalidArgumentError(
        f"{name}: expected None or an integer in [0, 2**64), got {value!r:.80}"
    )


def number(value: Any, name: str) -> float:
    """``value`` as a ``float`` if it is a Python or numpy real number (not a bool);
    otherwise an ``InvalidArgumentError`` naming ``name``. Its range is the caller's or
    the core's to check.

    A string such as ``"0.5"`` is refused, never parsed; so is ``True``.
    """
    if _is_integer(value) or isinstance(value, (float, np.floating)):
        return float(value)
    raise InvalidArgumentError(f"{name}: expected a real number, got {value!r:.80}")


def flag(value: Any, name: str) -> bool:
    """``value`` if it is ``True`` or ``False`` (Python or numpy); otherwise an
    ``InvalidArgumentError``: ``"no"`` is not taken for true."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InvalidArgumentError(f"{name}: expected True or False, got {value!r:.80}")


def _holds_bool(value: Any, depth: int = 2) -> bool:
    """A list or tuple with a bool among its elements (or theirs, ``depth`` levels down),
    which numpy would turn into 1 or 0 beside the numbers."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if depth and isinstance(value, (list, tuple)):
        return any(_holds_bool(v, depth - 1) for v in value)
    return False


def reals(value: Any, name: str, *, bools: bool = False) -> npt.NDArray[np.float64]:
    """``value`` as a float array if its elements are real numbers (strings, complex
    numbers and ragged lists are refused, not converted; bools too unless ``bools``,
    also as elements of a list or tuple, such as ``(True, 0.5)``)."""
    try:
        arr = np.asarray(value)
    except ValueError:  # ragged nested sequences
        arr = np.asarray(None)
    if not bools and _holds_bool(value):
        arr = np.asarray(None)
    if arr.dtype.kind not in ("fiub" if bools else "fiu"):
        raise InvalidArgumentError(f"{name}: expected real numbers, got {value!r:.80}")
    return arr.astype(np.float64)


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    """``value`` if it is one of the strings ``options``; otherwise an
    ``InvalidArgumentError`` that lists them (an array or a list is refused, not
    compared element by element)."""
    if isinstance(value, str) and value in options:
        return value
    raise InvalidArgumentError(f"{name}: expected one of {options}, got {value!r:.80}")


def names(value: Any, name: str, what: str = "names", n: int | None = None) -> list[str]:
    """``value`` as a list if it is a 1-D list, tuple or array of strings, ``n`` of them
    (or at least one); otherwise an ``InvalidArgumentError`` (a single string is refused,
    not split into letters)."""
    if (
        (isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1))
        and all(isinstance(v, str) for v in value)
        and (len(value) == n if n is not None else len(value) >= 1)
    ):
        return list(value)
    want = f"{n} {what}" if n is not None else f"a sequence of {what}"
    raise InvalidArgumentError(f"{name}: expected {want}, got {value!r:.80}")


def instance(value: Any, cls: type | tuple[type, ...], name: str, what: str) -> None:
    """An ``ArgumentTypeError`` naming ``name`` unless ``value`` is a ``cls``."""
    if not isinstance(value, cls):
        raise ArgumentTypeError(f"{name}: expected {what}, got {type(value).__name__}")


def path(value: Any, name: str) -> Path:
    """``value`` as a ``Path`` if it is a ``str`` or an ``os.PathLike``; otherwise an
    ``ArgumentTypeError`` naming ``name``."""
    if isinstance(value, (str, os.PathLike)):
        if os.fspath(value) == "":  # Path("") would be the working directory
            raise InvalidArgumentError(f"{name}: expected a path, got an empty string")
        return Path(value)
    raise ArgumentTypeError(
        f"{name}: expected a path (str or os.PathLike), got {type(value).__name__}"
    )
