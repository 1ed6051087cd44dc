"""Exceptions raised by sogm.

Every error sogm raises derives from :class:`SogmError`, and also from the built-in
exception a caller would expect (``ValueError``, ``KeyError``, ``IndexError``,
``TypeError``), so ``except ValueError`` keeps working. Messages name the argument, what
was expected and what came.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError",
    "FileFormatError",
    "GeometryMismatchError",
    "ImpossibleSequenceError",
    "InvalidArgumentError",
    "OutOfMapError",
    "SogmError",
    "UnknownLayerError",
    "UnsupportedVersionError",
]


class SogmError(Exception):
    """Base class of every sogm error."""


class InvalidArgumentError(SogmError, ValueError):
    """An argument has the right type but a wrong value, shape or range."""


class ImpossibleSequenceError(InvalidArgumentError):
    """Observations of probability zero under an HMM: no state path explains them."""


class ArgumentTypeError(SogmError, TypeError):
    """An argument has a type or dtype sogm cannot convert."""


class GeometryMismatchError(SogmError, ValueError):
    """Two grids (or a grid and a map file) do not share geometry and layers."""


class UnknownLayerError(SogmError, KeyError):
    """A layer name or index the grid does not have."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class OutOfMapError(SogmError, IndexError):
    """A cell or world point outside the map."""


class FileFormatError(SogmError, ValueError):
    """A file is truncated, foreign or inconsistent."""


class UnsupportedVersionError(FileFormatError):
    """A file was written by a newer sogm than this one."""
