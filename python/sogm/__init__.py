"""sogm: semantic occupancy grid maps and path decoding.

Build semantic occupancy grid maps (one log-odds layer per classifier) from a robot's
observations, and read, fuse, crop, save and export them.

>>> import sogm
>>> grid = sogm.SemanticGrid(200, 200, 0.01)
>>> grid.layers
('anomaly', 'corner', 'obstacle')
"""

from __future__ import annotations

from . import baselines, errors, hmm, metrics, path, sim, supercell
from ._core import (
    DEFAULT_EPS,
    GRID_FORMAT_VERSION,
    InverseSensorModel,
    SemanticGrid,
    __version__,
)
from .errors import (
    ArgumentTypeError,
    FileFormatError,
    GeometryMismatchError,
    ImpossibleSequenceError,
    InvalidArgumentError,
    OutOfMapError,
    SogmError,
    UnknownLayerError,
    UnsupportedVersionError,
)
from .hmm import GMMHMM, BakisHMM, GaussianHMM
from .pretrained import pretrained
from .supercell import Supercells, slic

__all__ = [
    "DEFAULT_EPS",
    "GMMHMM",
    "GRID_FORMAT_VERSION",
    "ArgumentTypeError",
    "BakisHMM",
    "FileFormatError",
    "GaussianHMM",
    "GeometryMismatchError",
    "ImpossibleSequenceError",
    "InvalidArgumentError",
    "InverseSensorModel",
    "OutOfMapError",
    "SemanticGrid",
    "SogmError",
    "Supercells",
    "UnknownLayerError",
    "UnsupportedVersionError",
    "__version__",
    "baselines",
    "errors",
    "hmm",
    "metrics",
    "path",
    "pretrained",
    "sim",
    "slic",
    "supercell",
]
