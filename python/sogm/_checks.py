"""Checks of the plain arguments the Python wrappers pass on to the compiled core."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import InvalidArgumentError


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
    raise InvalidArgumentError(f"{name}: expected {bound}, got {value!r}")


def whole(value: Any, name: str) -> int:
    """``value`` as an ``int`` if it is a Python or numpy integer (not a bool), whatever
    its sign (the core checks the range); otherwise an ``InvalidArgumentError``."""
    if _is_integer(value):
        return int(value)
    raise InvalidArgumentError(f"{name}: expected an integer, got {value!r}")


def seed(value: Any, name: str = "seed") -> int:
    """A seed: an integer in ``[0, 2**64)``."""
    return integer(value, name, 0, 2**64)
