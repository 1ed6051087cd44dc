"""The paper's experiment: path decoding on simulated table-top SOGMs, end to end.

Protocol (one repetition; repetitions differ in every seed):

1. Simulate the training and test scenes and map each with the AMiRo (``sogm.sim``);
   simulated maps are cached by a hash of their configuration.
2. Segment every map into supercells (SLIC on the logits of the layer probabilities,
   never-observed cells masked) and compute their statistics.
3. Draw random straight evaluation paths across each scene and read, for each source
   (``clustered``, ``cell``, ``point_cloud``), the observation of every step, and its true
   class from the ground-truth raster.
4. For every source and Bakis length, train a :class:`~sogm.hmm.BakisHMM` unsupervised
   (Baum-Welch, initialised at the hand-chosen class means with the paper's initial
   variance 0.1) on the training paths and decode the test paths; score with the macro
   F1 over the classes ground, table, object.
5. Baselines on the same test paths: majority class and stratified random (from the
   training classes), k-means started at the class means, and for every source the
   nearest class mean step by step (the HMM's emissions without its sequence model).

:func:`run` writes ``results.csv`` and ``results.json`` (one row per repetition,
condition and method: the macro F1, and per class the F1, precision and recall;
``results.json`` also the confusion matrix), ``summary.md`` (median and interquartile
range of the macro F1 per condition beside the paper's figures, per-class F1, the HMM's
confusion per source) and box plots (``sources.png``, ``bakis.png``).
"""

from __future__ import annotations

import copy
import csv
import hashlib
import json
import math
import multiprocessing
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from . import _checks, _core, baselines, metrics
from .errors import InvalidArgumentError
from .hmm import BakisHMM
from .path import SOURCES, observations, true_classes
from .sim import Scene, random_paths
from .supercell import Supercells

__all__ = [
    "DEFAULT_CONFIG",
    "PAPER",
    "QUICK",
    "bakis_model",
    "config_document",
    "load_config",
    "pretrain",
    "repetition_paths",
    "run",
    "run_repetition",
]

CLASSES = ("ground", "table", "object")

_Observations = dict[str, list[np.ndarray]]  # per source, one (T, 3) array per path

#: The paper's median macro F1 figures, for the summary.
PAPER = {
    "clustered": 0.65,
    "cell": 0.46,
    "point_cloud": 0.61,
    "majority": 0.29,
    "stratified": 0.33,
    "kmeans": 0.58,
    "bakis": {3: 0.50, 5: 0.63, 7: 0.65, 8: 0.65, 9: 0.66, 10: 0.66, 15: 0.63, 20: 0.66, 30: 0.67},
}

#: The full protocol. Every value is documented in ``_COMMENTS``.
DEFAULT_CONFIG: dict[str, Any] = {
    "scenes": {"train": 8, "test": 4, "seed": 0, "n_objects": 6},
    "mapping": {
        "resolution": 0.01,
        "max_duration": 120.0,
        "row_spacing": 0.12,
        "odometry_noise": 0.005,
        "heading_noise": 0.002,
        "camera_calibration_error": [0.01, -0.01],
        "beams": 683,
        "laser_noise": 0.01,
        "hit_rate": 0.85,
        "false_positive_rate": 0.03,
        "texture": {"fraction": 0.12, "patch_size": 0.04, "anomaly_rate": 0.8, "range_bias": 0.03},
    },
    "supercells": {"cells_per_supercell": 150, "compactness": 0.3, "split_variance": None},
    "paths": {"per_scene": 40},
    "hmm": {
        "bakis_lengths": [3, 5, 7, 8, 9, 10, 15, 20, 30],
        "default_length": 10,
        "init_var": 0.1,
        "n_mix": 1,
        "skip": 1,
        "tie": "state",
        "params": "st",
        "n_iter": 10,
        "class_means": {
            "ground": [0.50, 0.50, 0.50],
            "table": [0.39, 0.40, 0.38],
            "object": [0.62, 0.40, 0.78],
        },
    },
    "sources": ["clustered", "cell", "point_cloud"],
    "repetitions": 10,
}

#: Why each value is what it is (written into the results and the summary).
_COMMENTS = {
    "scenes": "8 training and 4 test scenes per repetition (seeds derive from scenes.seed and "
    "the repetition; a test scene is never a training scene); 4 test scenes keep the spread "
    "between repetitions below the differences the protocol compares. Tuning used "
    "scenes.seed 7; the reported figures use seed 0, run only after the configuration was fixed",
    "mapping": "1 cm grid as in the paper's maps; 120 s of coverage (a table of up to "
    "1.8 m is not fully covered: sparse observation); the simulator's sensor defaults "
    "(laser range noise 1 cm, detector hit rate 0.85 and false-positive rate 0.03, "
    "odometry drift 0.5 % of the distance, a 1 cm camera calibration error that "
    "mis-registers the anomaly layer against the laser layers)",
    "mapping.texture": "12 % of the table top in 4 cm patches (stains, tape, glare) that "
    "fool the anomaly detector (fires with 0.8) and the laser (returns 3 cm short, so "
    "the obstacle classifier fires) every time they are seen: the persistent part of a "
    "real SOGM's noise, which repeated observation does not average away. Without it the "
    "simulated maps are cleaner than the paper's and cell-wise input is as good as "
    "clustered input (tuning seed, full protocol, median macro F1: 0.88 vs 0.88; 0.83 vs "
    "0.74 with it)",
    "supercells": "about 150 cells (1.5 dm^2) per supercell, so that a 4 cm patch (16 cells) "
    "is under the minimum supercell size and joins its neighbour; compactness 0.3 on the "
    "jointly [0, 1]-rescaled logits so that supercells follow object contours; "
    "split_variance null: no variance-driven split of the SLIC supercells afterwards "
    "(a number splits every supercell whose logit variance exceeds it in some layer). "
    "Splitting at 2.0 leaves step-to-step noise on clustered input, where long chains "
    "then help a little (0.757 at J = 3, 0.758-0.759 at J = 8-10, 0.773 at J = 30), but "
    "clustered input drops from 0.829 to 0.759 at J = 10, near cell-wise input's 0.736 "
    "(tuning seed, mean of 10 repetitions, examples/bakis_length_ablations.py)",
    "hmm.class_means": "hand-chosen per layer (anomaly, corner, obstacle) by looking at "
    "training maps of the tuning seed, never a test scene: the floor lies below the "
    "tilted laser's reach and reads 0.5 (unobserved), table cells read about 0.4, objects "
    "are high in anomaly (0.6) and obstacle (0.8)",
    "hmm.init_var": "the paper's initial variance 0.1 on the logits",
    "hmm.params": "EM trains the start and transition probabilities ('st'), the emissions "
    "stay at the hand-chosen class means and the paper's variance. With the emissions "
    "trained too ('stmcw'), EM hands a chain's states to whatever explains the data best "
    "(the object chain takes the table around objects, the ground chain the table rims), "
    "the classes lose their meaning and the median macro F1 drops to 0.68 (clustered) and "
    "0.60 (cell) on the tuning seed, below k-means (0.72) and far below 0.83 and 0.74 with "
    "the emissions kept",
    "hmm.skip": "Bakis chains: self, next and skip-one transitions",
    "repetitions": "independent repetitions of the whole protocol with other seeds",
}

#: The quick protocol (under a minute on two cores): fewer scenes, paths and lengths.
QUICK: dict[str, Any] = {
    "scenes": {"train": 3, "test": 2},
    "paths": {"per_scene": 20},
    "hmm": {"bakis_lengths": [3, 10], "n_iter": 5},
    "repetitions": 2,
}


def _merge(base: dict[str, Any], override: dict[str, Any], where: str = "") -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in override.items():
        if key.startswith("_"):
            continue  # "_comment" and the like: documentation inside a config file
        if key not in out:
            raise InvalidArgumentError(
                f"config: unknown key {where + key!r}; known keys: {sorted(out)}"
            )
        if isinstance(out[key], dict) and key != "class_means":
            if not isinstance(value, dict):
                raise InvalidArgumentError(f"config: {where + key!r} must be an object")
            out[key] = _merge(out[key], value, f"{where}{key}.")
        else:
            out[key] = value
    return out


def config_document(config: dict[str, Any] | None = None) -> dict[str, Any]:
    """A configuration as a self-documenting JSON document: the values, with a
    ``"_comment"`` beside every documented section saying why each value is what it is.
    :func:`load_config` reads it back (keys that start with ``_`` are ignored).
    ``sogm reproduce --print-config`` prints the defaults this way.

    Parameters
    ----------
    config : dict, optional
        A configuration as :func:`load_config` returns it; the defaults when omitted.

    Returns
    -------
    dict
        A new document; ``config`` is not changed.
    """
    if config is not None:
        _validate(config)
    doc = copy.deepcopy(DEFAULT_CONFIG if config is None else config)
    doc = {"_comment": "sogm reproduce configuration; see sogm.experiment", **doc}
    for name, why in _COMMENTS.items():
        section, _, key = name.partition(".")
        target = doc.get(section)
        nested = key != "class_means"  # replaced as a whole, never merged: no comment inside
        if nested and key and isinstance(target, dict) and isinstance(target.get(key), dict):
            target[key] = {"_comment": why, **target[key]}
        elif isinstance(target, dict):
            label = f"_comment_{key}" if key else "_comment"
            doc[section] = {label: why, **target}
        else:
            doc[f"_comment_{name}"] = why
    return doc


def load_config(
    path: str | os.PathLike[str] | None = None, quick: bool = False, seed: int | None = None
) -> dict[str, Any]:
    """The experiment's configuration: the defaults, then ``QUICK`` if asked, then the
    file at ``path``, then ``seed``.

    Parameters
    ----------
    path : str or os.PathLike, optional
        A configuration file with any subset of the keys of ``DEFAULT_CONFIG``: TOML
        when its name ends in ``.toml`` (tables for the sections, ``#`` comments),
        JSON otherwise (keys starting with ``_`` are comments). An unknown key or a
        value out of range raises ``InvalidArgumentError`` naming it.
    quick : bool, default False
        Start from the quick protocol (``sogm reproduce --quick``).
    seed : int, optional
        Overrides ``scenes.seed``.

    Returns
    -------
    dict
        The validated configuration.
    """
    _checks.flag(quick, "quick")
    seed = _checks.optional_seed(seed, "seed")
    config = _merge(DEFAULT_CONFIG, QUICK) if quick else copy.deepcopy(DEFAULT_CONFIG)
    if path is not None:
        path = _checks.path(path, "path")
        # A file the operating system refuses raises its OSError (FileNotFoundError, ...).
        text = path.read_text()
        user = _parse_config(text, path)
        config = _merge(config, user)
    if seed is not None:
        config["scenes"]["seed"] = seed
    _validate(config)
    return config


def _toml_parser() -> Any:
    """The standard library's TOML reader (Python >= 3.11), else ``tomli`` if installed."""
    if sys.version_info >= (3, 11):
        import tomllib

        return tomllib
    try:  # Python < 3.11
        import tomli  # type: ignore[import-not-found, unused-ignore]

        return tomli
    except ModuleNotFoundError:
        return None


def _parse_config(text: str, path: Path) -> dict[str, Any]:
    """A configuration file's content: TOML for a ``.toml`` file, JSON otherwise."""
    if path.suffix.lower() == ".toml":
        toml = _toml_parser()
        if toml is None:
            raise InvalidArgumentError(
                f"config: reading {path} needs a TOML reader: Python >= 3.11 has one; "
                "on older versions run `pip install tomli` (or give a JSON file)"
            )
        try:
            user = toml.loads(text)
        except toml.TOMLDecodeError as exc:
            raise InvalidArgumentError(f"config: {path} is not valid TOML: {exc}") from exc
    else:
        try:
            user = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InvalidArgumentError(f"config: {path} is not valid JSON: {exc}") from exc
        if not isinstance(user, dict):
            raise InvalidArgumentError("config: expected a JSON object at the top level")
    return dict(user)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _int_in(lo: int, hi: int) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: _is_int(v) and lo <= v <= hi), f"an integer in [{lo}, {hi}]"


def _number_in(lo: float, hi: float, open_low: bool = False) -> tuple[Callable[[Any], bool], str]:
    left = "(" if open_low else "["
    return (
        lambda v: _is_number(v) and (v > lo if open_low else v >= lo) and v <= hi,
        f"a number in {left}{lo}, {hi}]",
    )


#: What every value of the configuration must be: (test, description) by dotted key.
_RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "scenes.train": _int_in(1, 10_000),
    "scenes.test": _int_in(1, 10_000),
    "scenes.seed": _int_in(0, 10**9),
    "scenes.n_objects": _int_in(0, 30),
    "mapping.resolution": _number_in(0.002, 0.1),
    "mapping.max_duration": _number_in(0.0, 3600.0, open_low=True),
    "mapping.row_spacing": _number_in(0.001, 1.0),
    "mapping.odometry_noise": _number_in(0.0, 1.0),
    "mapping.heading_noise": _number_in(0.0, 1.0),
    "mapping.camera_calibration_error": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(_is_number(e) for e in v),
        "a list of 2 numbers (metres)",
    ),
    "mapping.beams": _int_in(1, 100_000),
    "mapping.laser_noise": _number_in(0.0, 1.0),
    "mapping.hit_rate": _number_in(0.0, 1.0),
    "mapping.false_positive_rate": _number_in(0.0, 1.0),
    "mapping.texture.fraction": _number_in(0.0, 1.0),
    "mapping.texture.patch_size": _number_in(0.0, 1.0, open_low=True),
    "mapping.texture.anomaly_rate": _number_in(0.0, 1.0),
    "mapping.texture.range_bias": _number_in(0.0, 1.0),
    "supercells.cells_per_supercell": _int_in(2, 10**6),
    "supercells.compactness": _number_in(0.0, 1e6, open_low=True),
    "supercells.split_variance": (
        lambda v: v is None or (_is_number(v) and v > 0),
        "null (no split) or a number > 0",
    ),
    "paths.per_scene": _int_in(1, 100_000),
    "hmm.bakis_lengths": (
        lambda v: isinstance(v, list) and len(v) > 0 and all(_int_in(1, 1000)[0](j) for j in v),
        "a non-empty list of integers in [1, 1000]",
    ),
    "hmm.default_length": _int_in(1, 1000),
    "hmm.init_var": _number_in(0.0, 1e6, open_low=True),
    "hmm.n_mix": _int_in(1, 16),
    "hmm.skip": _int_in(0, 10),
    "hmm.tie": ((lambda v: v in ("state", "class")), '"state" or "class"'),
    "hmm.params": (
        lambda v: isinstance(v, str) and set(v) <= set("stmcw"),
        'letters of "stmcw" (start, transitions, means, covariances, weights)',
    ),
    "hmm.n_iter": _int_in(0, 10_000),
    "sources": (
        lambda v: (
            isinstance(v, list)
            and len(v) > 0
            and all(isinstance(x, str) and x in SOURCES for x in v)
            and len(set(v)) == len(v)
        ),
        f"a non-empty list of distinct names from {list(SOURCES)}",
    ),
    "repetitions": _int_in(1, 10_000),
}


def _validate(c: dict[str, Any]) -> None:
    """Every value against :data:`_RULES`; the first bad one is named with what it must
    be and what it is."""
    _checks.instance(c, dict, "config", "a configuration dict (from load_config)")

    def get(key: str) -> Any:
        node: Any = c
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise InvalidArgumentError(f"config: {key} is missing")
            node = node[part]
        return node

    for key, (ok, expected) in _RULES.items():
        value = get(key)
        if not ok(value):
            raise InvalidArgumentError(f"config: {key} must be {expected}, got {value!r}")
    means = c["hmm"]["class_means"]
    if (
        not isinstance(means, dict)
        or set(means) != set(CLASSES)
        or not all(isinstance(means[k], list) and len(means[k]) == 3 for k in CLASSES)
    ):
        raise InvalidArgumentError(
            f"config: hmm.class_means needs a 3-layer mean for each of {CLASSES}, got {means!r}"
        )
    if not all(_is_number(v) and 0 < v < 1 for k in CLASSES for v in means[k]):
        raise InvalidArgumentError(
            f"config: hmm.class_means must be probabilities in (0, 1), got {means!r}"
        )


def _cache_dir() -> Path:
    root = os.environ.get("SOGM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sogm"
    )
    return Path(root)


def _mapped(scene: Scene, mapping: dict[str, Any], seed: int) -> tuple[Any, np.ndarray]:
    key = hashlib.sha256(
        (
            scene.to_json()
            + json.dumps(mapping, sort_keys=True)
            + str(seed)
            + _core.__version__
            + f"/simulator-{_core.SIMULATOR_REVISION}"
        ).encode()
    ).hexdigest()[:20]
    cache = _cache_dir() / "maps"
    grid_path, truth_path = cache / f"{key}.npz", cache / f"{key}.truth.npy"
    if grid_path.exists() and truth_path.exists():
        try:
            return _core.SemanticGrid.load(grid_path), np.load(truth_path, allow_pickle=False)
        except Exception:
            pass  # a broken cache entry is simply made again
    # JSON has no tuples: pairs such as camera_calibration_error arrive as lists.
    kwargs: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in mapping.items()}
    grid, truth, _ = _core.simulate_mapping(scene, seed=seed, **kwargs)
    try:
        cache.mkdir(parents=True, exist_ok=True)
        # Written under a name of this process's own, then renamed: a run beside it (a
        # worker process, a Dask worker on a shared cache) sees a whole entry or none.
        part = f"{key}.{os.getpid()}.part"
        grid.save(cache / f"{part}.npz")
        np.save(cache / f"{part}.npy", truth)
        os.replace(cache / f"{part}.npy", truth_path)
        os.replace(cache / f"{part}.npz", grid_path)
    except OSError:
        pass
    return grid, truth


def _scene_paths(
    config: dict[str, Any], scene_seed: int, path_seed: int, sources: Sequence[str]
) -> tuple[dict[str, list[np.ndarray]], list[np.ndarray]]:
    scene = Scene.random(scene_seed, n_objects=int(config["scenes"]["n_objects"]))
    grid, truth = _mapped(scene, config["mapping"], scene_seed)
    sc = config["supercells"]
    cells = Supercells.segment(grid, sc["cells_per_supercell"], sc["compactness"])
    if sc["split_variance"] is not None:
        cells = cells.refine(split_variance=float(sc["split_variance"]))
    obs: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    classes: list[np.ndarray] = []
    for path in random_paths(scene, int(config["paths"]["per_scene"]), path_seed):
        steps, _ = grid.traverse(path)
        if len(steps) < 2:
            continue
        for s in sources:
            obs[s].append(observations(grid, steps, s, cells))
        classes.append(true_classes(truth, steps))
    return obs, classes


def repetition_paths(
    config: dict[str, Any], repetition: int
) -> tuple[_Observations, _Observations, list[np.ndarray], list[np.ndarray]]:
    """The training and test paths of one repetition: what :func:`run_repetition` trains
    and scores on, for analyses of your own.

    Parameters
    ----------
    config : dict
        From :func:`load_config`.
    repetition : int
        Which repetition (its seeds follow from ``config["scenes"]["seed"]`` and it).

    Returns
    -------
    train_obs, test_obs : dict of str to list of ndarray
        Per source in ``config["sources"]``, one ``(T_i, 3)`` float array of
        probabilities (anomaly, corner, obstacle) per path.
    train_classes, test_classes : list of ndarray
        One ``(T_i,)`` integer array of true classes per path (indices into
        ``("ground", "table", "object")``), aligned with the observations.
    """
    _validate(config)
    return _repetition_paths(config, _checks.integer(repetition, "repetition", 0))


def _repetition_paths(
    config: dict[str, Any], repetition: int
) -> tuple[_Observations, _Observations, list[np.ndarray], list[np.ndarray]]:
    """:func:`repetition_paths` of a validated config."""
    base = _base_seed(config, repetition)
    sources = list(config["sources"])
    n_train, n_test = int(config["scenes"]["train"]), int(config["scenes"]["test"])
    train_obs: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    test_obs: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    train_cls: list[np.ndarray] = []
    test_cls: list[np.ndarray] = []
    for i in range(n_train + n_test):
        obs, cls = _scene_paths(config, base + i, base + 500 + i, sources)
        target_obs, target_cls = (train_obs, train_cls) if i < n_train else (test_obs, test_cls)
        for s in sources:
            target_obs[s].extend(obs[s])
        target_cls.extend(cls)
    return train_obs, test_obs, train_cls, test_cls


def _base_seed(config: dict[str, Any], repetition: int) -> int:
    return int(config["scenes"]["seed"]) * 100_000 + repetition * 1000


def bakis_model(config: dict[str, Any], n_states: int, repetition: int) -> BakisHMM:
    """The unfitted :class:`~sogm.hmm.BakisHMM` that the protocol trains for one Bakis
    length in one repetition (``config["hmm"]``'s settings, seeded by ``repetition``).

    Parameters
    ----------
    config : dict
        From :func:`load_config`.
    n_states : int
        The Bakis length J (states per class chain).
    repetition : int
        The repetition, used as the model's ``random_state``.

    Returns
    -------
    BakisHMM
    """
    _validate(config)
    n_states = _checks.integer(n_states, "n_states", 1)
    return _bakis_model(config, n_states, _checks.integer(repetition, "repetition", 0))


def _bakis_model(config: dict[str, Any], n_states: int, repetition: int) -> BakisHMM:
    """:func:`bakis_model` of a validated config."""
    hmm_cfg = config["hmm"]
    return BakisHMM(
        classes=CLASSES,
        n_states=n_states,
        n_mix=int(hmm_cfg["n_mix"]),
        skip=int(hmm_cfg["skip"]),
        tie=str(hmm_cfg["tie"]),
        params=str(hmm_cfg["params"]),
        class_means=hmm_cfg["class_means"],
        init_var=float(hmm_cfg["init_var"]),
        n_iter=int(hmm_cfg["n_iter"]),
        random_state=repetition,
    )


def pretrain(config: dict[str, Any] | None = None, source: str = "clustered") -> BakisHMM:
    """The model behind :func:`sogm.pretrained`: a :class:`~sogm.hmm.BakisHMM` of the
    default Bakis length trained (unsupervised) on the training paths of repetition 0.

    Parameters
    ----------
    config : dict, optional
        From :func:`load_config`; the full protocol's defaults when omitted.
    source : {"clustered", "cell", "point_cloud"}, default "clustered"
        Which observations to train on.

    Returns
    -------
    BakisHMM
        Fitted, with classes ``("ground", "table", "object")`` over the layers
        ``(anomaly, corner, obstacle)``.
    """
    config = load_config() if config is None else config
    _validate(config)
    if source not in SOURCES:
        raise InvalidArgumentError(f"source: expected one of {SOURCES}, got {source!r}")
    config = copy.deepcopy(config)
    config["sources"] = [source]
    train_obs, _, _, _ = _repetition_paths(config, 0)
    model = _bakis_model(config, int(config["hmm"]["default_length"]), 0)
    model.fit(np.concatenate(train_obs[source]), [len(o) for o in train_obs[source]])
    return model


def run_repetition(config: dict[str, Any], repetition: int) -> list[dict[str, Any]]:
    """One repetition of the protocol; a pure function of ``config`` and ``repetition``
    (so local processes and a cluster give identical rows).

    Parameters
    ----------
    config : dict
        As :func:`load_config` returns it.
    repetition : int
        Which repetition (its scenes, paths and seeds derive from it).

    Returns
    -------
    list of dict
        One row per condition (source and Bakis length, or baseline): the method,
        source, length, macro F1, per-class scores and confusion matrix.
    """
    _validate(config)
    return _run_repetition(config, _checks.integer(repetition, "repetition", 0))


def _run_repetition(config: dict[str, Any], repetition: int) -> list[dict[str, Any]]:
    """:func:`run_repetition` of a validated config."""
    base = _base_seed(config, repetition)
    sources = list(config["sources"])
    train_obs, test_obs, train_cls, test_cls = _repetition_paths(config, repetition)
    y_train = np.concatenate(train_cls)
    y_test = np.concatenate(test_cls)
    hmm_cfg = config["hmm"]
    means = hmm_cfg["class_means"]
    rows: list[dict[str, Any]] = []

    def row(method: str, source: str, length: int | None, pred: np.ndarray) -> None:
        scores = metrics.classification_scores(y_test, pred, len(CLASSES))
        rows.append(
            {
                "repetition": repetition,
                "method": method,
                "source": source,
                "bakis_length": length,
                "macro_f1": float(scores["macro_f1"]),
                **{
                    f"{measure}_{name}": float(scores[measure][k])
                    for measure in ("f1", "precision", "recall")
                    for k, name in enumerate(CLASSES)
                },
                "confusion": np.asarray(scores["confusion"]).tolist(),
            }
        )

    default = int(hmm_cfg["default_length"])
    class_means = np.array([means[k] for k in CLASSES])
    for source in sources:
        x_train = np.concatenate(train_obs[source])
        x_test = np.concatenate(test_obs[source])
        lengths_train = [len(o) for o in train_obs[source]]
        lengths_test = [len(o) for o in test_obs[source]]
        for j in sorted({*map(int, hmm_cfg["bakis_lengths"]), default}):
            model = _bakis_model(config, j, repetition)
            model.fit(x_train, lengths_train)
            row("hmm", source, j, model.predict_classes(x_test, lengths_test))
        row("nearest_mean", source, None, baselines.nearest_mean(x_test, class_means))
    x_test = np.concatenate(test_obs[sources[0]])
    row("majority", sources[0], None, baselines.majority(y_train, 3, len(y_test)))
    row("stratified", sources[0], None, baselines.stratified(y_train, 3, len(y_test), base))
    row("kmeans", sources[0], None, baselines.kmeans(x_test, class_means))
    return rows


def _condition(row: dict[str, Any], default: int) -> str | None:
    """The summary condition a result row belongs to: the source for the HMM at the
    default Bakis length, ``nearest_mean (source)`` for the per-source baseline, the
    method for the other baselines; ``None`` for the HMM at other lengths."""
    if row["method"] == "hmm":
        return str(row["source"]) if row["bakis_length"] == default else None
    if row["method"] == "nearest_mean":
        return f"nearest_mean ({row['source']})"
    return str(row["method"])


def _by_length(rows: list[dict[str, Any]], source: str) -> dict[int, list[float]]:
    """The HMM's scores on ``source`` per Bakis length, in increasing length."""
    out: dict[int, list[float]] = {}
    for r in rows:
        if r["method"] == "hmm" and r["source"] == source:
            out.setdefault(int(r["bakis_length"]), []).append(r["macro_f1"])
    return dict(sorted(out.items()))


def _paper(figure: Any) -> str:
    """A paper figure for a table cell (empty where the paper has none)."""
    return f"{figure:.2f}" if isinstance(figure, float) else ""


def _per_class_lines(
    per_class: dict[str, dict[str, float]],
    confusion: dict[str, list[list[int]]],
    sources: list[str],
    default: int,
) -> list[str]:
    """The summary's per-class F1 table and the HMM's confusion matrix per source."""
    header = " | ".join(CLASSES) + " |"
    rule = "|---|" + "---|" * len(CLASSES)
    lines = ["", "Per-class F1 (median over the repetitions):", "", "| condition | " + header]
    lines.append(rule)
    for name, f1 in per_class.items():
        lines.append(f"| {name} | " + " | ".join(f"{f1[c]:.2f}" for c in CLASSES) + " |")
    lines += [
        "",
        f"Confusion of the HMM (Bakis length {default}), steps summed over the repetitions "
        "(rows: true class, columns: decoded class):",
    ]
    for source in (s for s in sources if s in confusion):
        lines += ["", f"| {source} | " + header, rule]
        for c, counts in zip(CLASSES, confusion[source]):
            lines.append(f"| {c} | " + " | ".join(str(int(n)) for n in counts) + " |")
    return lines


def _summary(rows: list[dict[str, Any]], config: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    def stats(values: list[float]) -> dict[str, float]:
        a = np.asarray(values)
        return {
            "median": float(np.median(a)),
            "q1": float(np.percentile(a, 25)),
            "q3": float(np.percentile(a, 75)),
        }

    def cell(values: list[float]) -> str:
        st = stats(values)
        return f"{st['median']:.2f} [{st['q1']:.2f}, {st['q3']:.2f}]"

    default = int(config["hmm"]["default_length"])
    sources = list(config["sources"])
    order = [*sources, *(f"nearest_mean ({s})" for s in sources)]
    order += ["kmeans", "stratified", "majority"]
    members: dict[str, list[dict[str, Any]]] = {name: [] for name in order}
    for r in rows:
        name = _condition(r, default)
        if name is not None:
            members.setdefault(name, []).append(r)
    members = {name: m for name, m in members.items() if m}
    conditions = {name: [r["macro_f1"] for r in m] for name, m in members.items()}
    per_class = {
        name: {c: float(np.median([r[f"f1_{c}"] for r in m])) for c in CLASSES}
        for name, m in members.items()
    }
    confusion = {
        name: np.sum([r["confusion"] for r in m], axis=0).tolist() for name, m in members.items()
    }
    lengths = {s: _by_length(rows, s) for s in sources}
    lines = [
        "# Path decoding: macro F1 (median [interquartile range])",
        "",
        f"{config['repetitions']} repetitions; {config['scenes']['train']} training and "
        f"{config['scenes']['test']} test scenes each; Bakis length {default} where not "
        "varied. `nearest_mean`: every step alone gets the class of the nearest "
        "hand-chosen mean (the HMM's emissions without its sequence model).",
        "",
        "| condition | sogm | paper |",
        "|---|---|---|",
    ]
    summary: dict[str, Any] = {
        "conditions": {name: stats(v) for name, v in conditions.items()},
        "bakis_lengths": {s: {j: stats(v) for j, v in lengths[s].items()} for s in sources},
        "per_class_f1": per_class,
        "confusion": confusion,
    }
    for name, values in conditions.items():
        lines.append(f"| {name} | {cell(values)} | {_paper(PAPER.get(name))} |")
    lines += _per_class_lines(per_class, confusion, sources, default)
    bakis_paper: dict[int, float] = PAPER["bakis"]  # type: ignore[assignment]
    lines += [
        "",
        "Bakis lengths (the paper's figures are for its best input):",
        "",
        "| J | " + " | ".join(sources) + " | paper |",
        "|---|" + "---|" * (len(sources) + 1),
    ]
    for j in sorted({j for s in sources for j in lengths[s]}):
        scores = [cell(lengths[s][j]) if j in lengths[s] else "" for s in sources]
        lines.append(f"| {j} | " + " | ".join(scores) + f" | {_paper(bakis_paper.get(j))} |")
    lines += ["", "Why the configuration is what it is:", ""]
    lines += [f"- `{k}`: {v}" for k, v in _COMMENTS.items()]
    return "\n".join(lines) + "\n", summary


def _median_of(rows: list[dict[str, Any]], method: str, source: str | None = None) -> float:
    return float(
        np.median(
            [
                r["macro_f1"]
                for r in rows
                if r["method"] == method and (source is None or r["source"] == source)
            ]
        )
    )


#: Said when ``run`` cannot draw its box plots.
PLOTS_SKIPPED = (
    "box plots (sources.png, bakis.png) not drawn: they need matplotlib, pip install 'sogm[plot]'"
)


def _plots(rows: list[dict[str, Any]], config: dict[str, Any], out: Path) -> list[Path]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from .plot import boxplots
    except ImportError:  # the plot extra is optional
        warnings.warn(PLOTS_SKIPPED, stacklevel=3)
        return []
    default = int(config["hmm"]["default_length"])
    sources = list(config["sources"])
    lengths = {s: _by_length(rows, s) for s in sources}
    by_source = {s: lengths[s][default] for s in sources}
    refs = {m: _median_of(rows, m) for m in ("kmeans", "stratified", "majority")}
    written = []

    def paper_marks(ax: Any, figures: list[Any]) -> None:
        """The paper's medians as red diamonds over the boxes (where it has one)."""
        at = [(i + 1, f) for i, f in enumerate(figures) if isinstance(f, float)]
        if at:
            x, y = zip(*at)
            ax.plot(x, y, "D", color="tab:red", markersize=5, label="paper", zorder=3)
            ax.legend(loc="lower right", fontsize="small")

    fig, ax = plt.subplots(figsize=(6, 4))
    boxplots(by_source, reference_lines=refs, ax=ax)
    paper_marks(ax, [PAPER.get(s) for s in sources])
    ax.set_title(f"data sources (Bakis length {default})")
    fig.tight_layout()
    fig.savefig(out / "sources.png", dpi=90)
    written.append(out / "sources.png")
    fig, axes = plt.subplots(
        1, len(sources), figsize=(5 * len(sources), 4), sharey=True, squeeze=False
    )
    for ax, source in zip(axes[0], sources):
        by_length = {str(j): v for j, v in lengths[source].items()}
        lines = {"nearest mean": _median_of(rows, "nearest_mean", source), **refs}
        boxplots(by_length, reference_lines=lines, ax=ax)
        if source == "clustered":  # the paper's figures by J are for its best input
            bakis_paper: dict[int, float] = PAPER["bakis"]  # type: ignore[assignment]
            paper_marks(ax, [bakis_paper.get(int(j)) for j in by_length])
        ax.set_xlabel("Bakis length J")
        ax.set_title(f"Bakis lengths ({source} input)")
    fig.tight_layout()
    fig.savefig(out / "bakis.png", dpi=90)
    written.append(out / "bakis.png")
    plt.close("all")
    return written


def _run_on_dask(
    config: dict[str, Any], scheduler: str | Any, report: Callable[[int, int], Any] | None
) -> list[dict[str, Any]]:
    """The repetitions as tasks of a Dask distributed cluster: ``scheduler`` is its
    address (``tcp://host:8786``) or a ``distributed.Client``. Each task is
    :func:`run_repetition` on the same config, so the rows equal a local run's."""
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise InvalidArgumentError(
            "scheduler: running on a Dask cluster needs the dask extra (pip install 'sogm[dask]')"
        ) from exc
    own = not isinstance(scheduler, Client)
    if own and not isinstance(scheduler, str):
        raise InvalidArgumentError(
            f"scheduler: expected an address such as 'tcp://host:8786' or a "
            f"distributed.Client, got {type(scheduler).__name__}"
        )
    try:
        client: Any = Client(scheduler, timeout=30) if own else scheduler  # type: ignore[no-untyped-call]
    except OSError as exc:
        raise InvalidArgumentError(
            f"scheduler: cannot reach the Dask scheduler at {scheduler!r}: {exc}"
        ) from exc
    try:
        n = int(config["repetitions"])
        futures = client.map(run_repetition, [config] * n, range(n), pure=False)
        rows: list[dict[str, Any]] = []
        try:
            for done, future in enumerate(as_completed(futures), 1):  # type: ignore[no-untyped-call]
                rows.extend(future.result())
                if report:
                    report(done, n)
        except BaseException:
            client.cancel(futures)  # Ctrl-C or a failed repetition: free the cluster
            raise
        return rows
    finally:
        if own:
            client.close()


def run(
    config: dict[str, Any],
    out: str | os.PathLike[str],
    jobs: int = 1,
    progress: bool | Callable[[int, int], Any] = True,
    scheduler: str | Any | None = None,
) -> dict[str, Any]:
    """Runs every repetition and writes the results to ``out``.

    Parameters
    ----------
    config : dict
        From :func:`load_config`.
    out : path
        Results directory (made if missing).
    jobs : int, default 1
        Local worker processes.
    progress : bool or callable, default True
        A progress bar on stderr, or ``progress(done, total)``, called with ``done = 0``
        at the start and after each repetition.
    scheduler : str or distributed.Client, optional
        Run the repetitions on a Dask distributed cluster instead (its address, such as
        ``"tcp://host:8786"``, or a client); needs the ``dask`` extra. ``jobs`` is then
        ignored. The rows are identical to a local run's: each task is a pure function of
        the config and its repetition number.

    Returns
    -------
    dict
        ``rows`` (the raw scores), ``summary`` (medians and quartiles), ``files`` written,
        ``seconds``. Without matplotlib the box plots are left out with a
        ``UserWarning``.
    """
    _validate(config)
    _checks.integer(jobs, "jobs", 1)
    out_dir = _checks.path(out, "out")
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    n = int(config["repetitions"])
    report: Callable[[int, int], Any] | None
    if progress is True:

        def report(done: int, total: int) -> None:
            width = 30
            bar = "#" * int(width * done / total) + "." * (width - int(width * done / total))
            elapsed = time.perf_counter() - start
            left = f"about {elapsed / done * (total - done):.0f} s left" if done else "started"
            print(
                f"\rreproduce [{bar}] {done}/{total} repetitions, {elapsed:.0f} s, {left}",
                end="",
                file=sys.stderr,
            )
            if done == total:
                print(file=sys.stderr)
    else:
        report = progress or None
    rows: list[dict[str, Any]] = []
    if report:
        report(0, n)
    if scheduler is not None:
        rows = _run_on_dask(config, scheduler, report)
    elif jobs == 1:
        for r in range(n):
            rows.extend(run_repetition(config, r))
            if report:
                report(r + 1, n)
    else:
        # Spawned, not forked: a forked child would inherit a half-initialised thread
        # pool of the Rust core and could hang.
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = [pool.submit(run_repetition, config, r) for r in range(n)]
            try:
                for done, f in enumerate(futures, 1):
                    rows.extend(f.result())
                    if report:
                        report(done, n)
            except BaseException:
                # Ctrl-C or a failed repetition: drop the repetitions not yet started
                # instead of waiting for all of them on the way out.
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    rows.sort(key=lambda r: (r["repetition"], r["method"], r["source"], r["bakis_length"] or 0))
    text, summary = _summary(rows, config)
    files = [out_dir / "results.csv", out_dir / "results.json", out_dir / "summary.md"]
    with open(files[0], "w", newline="") as fh:
        # The confusion matrices are in results.json only: a CSV cell holds one number.
        fields = [k for k in rows[0] if k != "confusion"]
        writer = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    files[1].write_text(json.dumps({"config": config, "rows": rows, "summary": summary}, indent=1))
    files[2].write_text(text)
    files += _plots(rows, config, out_dir)
    return {
        "rows": rows,
        "summary": summary,
        "files": files,
        "seconds": time.perf_counter() - start,
    }
