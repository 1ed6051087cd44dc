# Type stubs of the compiled module sogm._core (crates/sogm-py). Checked against the
# module by `python -m mypy.stubtest sogm._core` in the test command.
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, TypedDict, final, type_check_only

import numpy as np
import numpy.typing as npt

__all__ = [
    "DEFAULT_EPS",
    "GRID_FORMAT_VERSION",
    "MAX_VALUES",
    "SIMULATOR_REVISION",
    "ClassModel",
    "Hmm",
    "InverseSensorModel",
    "OnlineDecoder",
    "Scene",
    "SemanticGrid",
    "__version__",
    "classification_scores",
    "gaussian_filter",
    "kmeans",
    "majority_class",
    "nearest_points",
    "random_paths",
    "refine",
    "rgb_to_lab",
    "segmentation_metric",
    "simulate_mapping",
    "slic",
    "stratified_random",
    "supercell_stats",
    "transform",
]
__version__: str
DEFAULT_EPS: float
GRID_FORMAT_VERSION: int
MAX_VALUES: int
SIMULATOR_REVISION: int

_Layer = str | int
_Path = str | os.PathLike[str]

@type_check_only
class RayCasts(TypedDict):
    hit: npt.NDArray[np.bool_]
    unknown: npt.NDArray[np.bool_]
    cell: npt.NDArray[np.int64]
    distance: npt.NDArray[np.float64]
    point: npt.NDArray[np.float64]

# "class" is a keyword, so this TypedDict takes the functional form.
_SceneRayCasts = TypedDict(
    "_SceneRayCasts",
    {
        "hit": npt.NDArray[np.bool_],
        "distance": npt.NDArray[np.float64],
        "point": npt.NDArray[np.float64],
        "class": npt.NDArray[np.int64],
    },
)

@type_check_only
class ScanUpdate(TypedDict):
    passed_cells: int
    hit_cells: int
    dropped_hits: int

@type_check_only
class OccupancyGridInfo(TypedDict):
    width: int
    height: int
    resolution: float
    origin: tuple[float, float, float]

@final
class InverseSensorModel:
    def __new__(cls, pass_log_odds: float, hit_log_odds: float) -> InverseSensorModel: ...
    @staticmethod
    def from_probabilities(p_pass: float, p_hit: float) -> InverseSensorModel: ...
    @property
    def pass_log_odds(self) -> float: ...
    @property
    def hit_log_odds(self) -> float: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    def __reduce__(self) -> tuple[type[InverseSensorModel], tuple[float, float]]: ...

# A pair of real numbers: a tuple, a list or an array of two (never a bool).
_Pair = Sequence[float] | npt.NDArray[np.floating[Any] | np.integer[Any]]
_Model = InverseSensorModel | _Pair

@final
class SemanticGrid:
    def __new__(
        cls,
        width: int,
        height: int,
        resolution: float,
        origin: _Pair = (0.0, 0.0),
        layers: Sequence[str] | None = None,
        clamp: npt.ArrayLike | None = None,
    ) -> SemanticGrid: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    @property
    def layers(self) -> tuple[str, ...]: ...
    @property
    def shape(self) -> tuple[int, int, int]: ...
    @property
    def clamp(self) -> npt.NDArray[np.float32]: ...
    @property
    def log_odds(self) -> npt.NDArray[np.float32]: ...
    @property
    def counts(self) -> npt.NDArray[np.uint32]: ...
    @property
    def observed(self) -> npt.NDArray[np.bool_]: ...
    def probabilities(self) -> npt.NDArray[np.float64]: ...
    def layer_index(self, name: str) -> int: ...
    def add_log_odds(
        self,
        ix: npt.ArrayLike,
        iy: npt.ArrayLike,
        layer: _Layer,
        value: npt.ArrayLike,
    ) -> None: ...
    def integrate_ray(
        self,
        start: npt.ArrayLike,
        end: npt.ArrayLike,
        hit: bool,
        models: Mapping[_Layer, _Model],
    ) -> ScanUpdate: ...
    def integrate_scan(
        self,
        origin: npt.ArrayLike,
        endpoints: npt.ArrayLike,
        hits: npt.ArrayLike,
        models: Mapping[_Layer, _Model],
    ) -> ScanUpdate: ...
    def world_to_cell(self, points: npt.ArrayLike) -> npt.NDArray[np.int64]: ...
    def cell_to_world(self, cells: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def contains(self, points: npt.ArrayLike) -> npt.NDArray[np.bool_]: ...
    def probabilities_at(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def probabilities_of_cells(self, cells: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def cast_rays(
        self,
        origins: npt.ArrayLike,
        directions: npt.ArrayLike,
        max_range: float,
        layer: _Layer | None = None,
        threshold: float = 0.5,
        ignore_unknown: bool = False,
    ) -> RayCasts: ...
    def fuse(self, other: SemanticGrid) -> None: ...
    def copy(self) -> SemanticGrid: ...
    def crop(self, ix: int, iy: int, width: int, height: int) -> SemanticGrid: ...
    def reframe(self, ix: int, iy: int, width: int, height: int) -> SemanticGrid: ...
    def grown_to_cover(self, points: npt.ArrayLike, margin: float = 0.0) -> SemanticGrid: ...
    def save(self, path: _Path) -> None: ...
    @staticmethod
    def load(path: _Path) -> SemanticGrid: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes) -> SemanticGrid: ...
    def __reduce__(self) -> tuple[Callable[[bytes], SemanticGrid], tuple[bytes]]: ...
    def __copy__(self) -> SemanticGrid: ...
    def __deepcopy__(self, memo: object) -> SemanticGrid: ...
    def to_occupancy_grid(
        self, layer: _Layer
    ) -> tuple[npt.NDArray[np.int8], OccupancyGridInfo]: ...
    def save_map_server(
        self,
        layer: _Layer,
        yaml_path: _Path,
        mode: Literal["trinary", "scale"] = "trinary",
        occupied_thresh: float = 0.65,
        free_thresh: float = 0.196,
    ) -> None: ...
    def set_prior_from_map_server(
        self, /, layer: _Layer, yaml_path: _Path, eps: float = 1e-06
    ) -> None: ...
    def set_prior_from_occupancy_grid(
        self, /, layer: _Layer, data: npt.ArrayLike, eps: float = 1e-06
    ) -> None: ...
    @staticmethod
    def from_occupancy_grid(
        data: npt.ArrayLike,
        info: Mapping[str, Any],
        layer: str = "obstacle",
        layers: Sequence[str] | None = None,
        clamp: npt.ArrayLike | None = None,
        eps: float = 1e-06,
    ) -> SemanticGrid: ...
    @staticmethod
    def from_map_server(
        yaml_path: _Path,
        layer: str = "obstacle",
        layers: Sequence[str] | None = None,
        clamp: npt.ArrayLike | None = None,
        eps: float = 1e-06,
    ) -> SemanticGrid: ...
    def traverse(
        self, path: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

_F64 = npt.NDArray[np.float64]
_I64 = npt.NDArray[np.int64]

@final
class Hmm:
    def __new__(
        cls,
        startprob: npt.ArrayLike,
        transmat: npt.ArrayLike,
        weights: npt.ArrayLike,
        means: npt.ArrayLike,
        covars: npt.ArrayLike,
        transform: Literal["identity", "logit"] = "identity",
        eps: float = 1e-06,
        covariance_type: Literal["spherical", "diag", "full", "tied"] | None = None,
    ) -> Hmm: ...
    @property
    def n_states(self) -> int: ...
    @property
    def startprob(self) -> _F64: ...
    @property
    def transmat(self) -> _F64: ...
    @property
    def weights(self) -> _F64: ...
    @property
    def means(self) -> _F64: ...
    @property
    def covars(self) -> _F64: ...
    def score(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> float: ...
    def score_samples(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> tuple[float, _F64]: ...
    def viterbi(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> tuple[float, _I64]: ...
    def sample(self, n: int, seed: int, currstate: int | None = None) -> tuple[_F64, _I64]: ...
    def fit(
        self,
        X: npt.ArrayLike,
        lengths: npt.ArrayLike | None = None,
        n_iter: int = 10,
        tol: float = 0.01,
        params: str = "stmcw",
        startprob_prior: float = 1.0,
        transmat_prior: float = 1.0,
        weights_prior: float = 1.0,
        min_covar: float = 0.001,
        tie: Sequence[int] | None = None,
        shared_covariance: bool = False,
        means_prior: Sequence[float] | None = None,
        means_weight: Sequence[float] | None = None,
        covars_prior: Sequence[float] | None = None,
        covars_weight: Sequence[float] | None = None,
        callback: Callable[[int, float], Any] | None = None,
    ) -> tuple[list[float], bool]: ...

def kmeans(
    data: npt.ArrayLike, init: npt.ArrayLike, max_iter: int, relative_tol: float
) -> tuple[_F64, _I64, float]: ...
def transform(
    X: npt.ArrayLike, kind: Literal["identity", "logit"] = "logit", eps: float = 1e-06
) -> _F64: ...

@final
class ClassModel:
    def __new__(
        cls,
        startprob: npt.ArrayLike,
        transmat: npt.ArrayLike,
        weights: npt.ArrayLike,
        means: npt.ArrayLike,
        covars: npt.ArrayLike,
        classes: Sequence[str],
        state_class: Sequence[int],
        transform: Literal["identity", "logit"] = "logit",
        eps: float = 1e-06,
        covariance_type: Literal["spherical", "diag", "full", "tied"] | None = None,
    ) -> ClassModel: ...
    @property
    def classes(self) -> list[str]: ...
    @property
    def state_class(self) -> list[int]: ...
    @property
    def transform(self) -> Literal["identity", "logit"]: ...
    @property
    def eps(self) -> float: ...
    @property
    def startprob(self) -> _F64: ...
    @property
    def transmat(self) -> _F64: ...
    @property
    def weights(self) -> _F64: ...
    @property
    def means(self) -> _F64: ...
    @property
    def covars(self) -> _F64: ...
    def class_posteriors(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> tuple[float, _F64]: ...
    def decode_classes(
        self,
        X: npt.ArrayLike,
        lengths: npt.ArrayLike | None = None,
        algorithm: str = "viterbi",
    ) -> _I64: ...
    def save(self, path: _Path, metadata: str | None = None) -> None: ...
    @staticmethod
    def load(path: _Path) -> tuple[ClassModel, str | None]: ...
    def online(self, lag: int = 0) -> OnlineDecoder: ...

@final
class OnlineDecoder:
    def push(self, x: npt.ArrayLike) -> tuple[int, int, _F64] | None: ...
    @property
    def filtered(self) -> _F64: ...
    @property
    def filtered_class(self) -> int: ...
    @property
    def steps(self) -> int: ...
    @property
    def lag(self) -> int: ...
    @property
    def log_likelihood(self) -> float: ...
    def reset(self) -> None: ...
    def to_json(self) -> str: ...
    @staticmethod
    def from_json(text: str) -> OnlineDecoder: ...
    def __reduce__(self) -> tuple[Callable[[str], OnlineDecoder], tuple[str]]: ...
    def __copy__(self) -> OnlineDecoder: ...
    def __deepcopy__(self, memo: object) -> OnlineDecoder: ...

def slic(
    image: npt.ArrayLike,
    n_segments: int,
    compactness: float,
    max_num_iter: int,
    spacing: _Pair,
    feature_weights: Sequence[float] | None,
    slic_zero: bool,
    enforce_connectivity: bool,
    min_size_factor: float,
    max_size_factor: float,
    tol: float,
    mask: npt.ArrayLike | None,
    sigma: _Pair = ...,
    convert2lab: bool = False,
    subsample_stride: int = 1,
) -> tuple[_I64, int]: ...
def gaussian_filter(image: npt.ArrayLike, sigma: _Pair) -> _F64: ...
def rgb_to_lab(image: npt.ArrayLike) -> _F64: ...
def supercell_stats(labels: npt.ArrayLike, features: npt.ArrayLike) -> dict[str, Any]: ...
def nearest_points(points: npt.ArrayLike, queries: npt.ArrayLike) -> _I64: ...
def refine(
    labels: npt.ArrayLike,
    features: npt.ArrayLike,
    split_variance: float | None = None,
    merge_difference: float | None = None,
    max_rounds: int = 8,
) -> _I64: ...
def segmentation_metric(
    name: str,
    labels: npt.ArrayLike,
    truth: npt.ArrayLike | None = None,
    features: npt.ArrayLike | None = None,
    tol: int = 2,
) -> float: ...
def classification_scores(
    truth: npt.ArrayLike, predicted: npt.ArrayLike, n_classes: int
) -> dict[str, Any]: ...
def majority_class(train_classes: npt.ArrayLike, n_classes: int) -> int: ...
def stratified_random(train_classes: npt.ArrayLike, n_classes: int, n: int, seed: int) -> _I64: ...

@final
class Scene:
    @staticmethod
    def random(
        seed: int,
        n_objects: int = 6,
        table_size: _Pair = (1.2, 1.8),
        table_height: float = 0.72,
        floor_margin: float = 0.4,
        clearance: float = 0.15,
        walls: bool = False,
    ) -> Scene: ...
    @staticmethod
    def from_json(text: str) -> Scene: ...
    def to_json(self) -> str: ...
    @staticmethod
    def from_file(path: _Path) -> Scene: ...
    def to_file(self, path: _Path) -> None: ...
    def __reduce__(self) -> tuple[Callable[[str], Scene], tuple[str]]: ...
    def __copy__(self) -> Scene: ...
    def __deepcopy__(self, memo: object) -> Scene: ...
    @property
    def n_objects(self) -> int: ...
    @property
    def table(self) -> dict[str, Any]: ...
    @property
    def floor(self) -> tuple[float, float]: ...
    @property
    def walls(self) -> bool: ...
    @property
    def objects(self) -> list[dict[str, Any]]: ...
    def class_at(self, points: npt.ArrayLike) -> _I64: ...
    def cast_rays(
        self, origins: npt.ArrayLike, directions: npt.ArrayLike, max_range: float = 5.0
    ) -> _SceneRayCasts: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

def simulate_mapping(
    scene: Scene,
    resolution: float = 0.01,
    seed: int = 0,
    max_duration: float = 600.0,
    row_spacing: float = 0.12,
    odometry_noise: float = 0.005,
    heading_noise: float = 0.002,
    camera_calibration_error: _Pair = (0.01, -0.01),
    beams: int = 683,
    laser_noise: float = 0.01,
    hit_rate: float = 0.85,
    false_positive_rate: float = 0.03,
    texture: dict[str, float] | None = None,
    progress: Callable[[int, int], Any] | None = None,
) -> tuple[SemanticGrid, npt.NDArray[np.uint8], dict[str, Any]]: ...
def random_paths(scene: Scene, n: int, seed: int) -> npt.NDArray[np.float64]: ...
