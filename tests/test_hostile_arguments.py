"""Hostile arguments: every argument of the public API's main calls, one at a time.

Each case starts from a call that succeeds, then replaces one argument at a time with
every value of a bank of wrong types, shapes, dtypes, strides and numbers (NaN,
infinities, subnormals, huge integers). Whatever it does, a call may return or raise an
``Exception`` (``SogmError``, ``TypeError``, ``ValueError``, ...), never anything else:
a Rust panic reaches Python as ``pyo3_runtime.PanicException``, which derives from
``BaseException`` only, and an abort would end the test run. A call that raises leaves
its object as it was (compared by its bytes, checkpoint or pickle).
"""

from __future__ import annotations

import functools
import inspect
import pickle
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt

import sogm
from sogm import baselines, experiment, hmm, metrics, plot, sim, supercell
from sogm import path as sogm_path

BANK: list[Any] = [
    None,
    True,
    -1,
    0,
    2**40,
    -(2**63),
    2**64,
    float("nan"),
    float("inf"),
    -float("inf"),
    5e-324,
    1e308,
    "",
    "x",
    b"\x00",
    [],
    [[]],
    object(),
    {"a": 1},
    np.array([]),
    np.array(3.0),
    np.zeros((0, 3)),
    np.zeros((0, 2)),
    np.full((4, 3), np.nan),
    np.full((4, 2), np.inf),
    np.full((4, 3), 5e-324),
    np.full((4, 3), 1e308),
    np.ones((3, 3), dtype=np.int8),
    np.ones((9, 3))[::2],
    np.ones((3, 9)).T[::2],
    np.ones((2, 2, 2)),
    np.ones((2, 3, 4, 5)),
    np.array(["a", "b"]),
    np.ones(3, dtype=complex),
    np.ones((4, 3), dtype=np.float32),
    np.array([-1, 2**40]),
    np.array([[0.0, 0.0], [1e9, -1e9]]),
    np.array([[-5, 3], [2**40, 1]], dtype=np.int64),
    (1.0, float("inf")),
    (float("nan"), 0.5),
    (1e-300, 1e300),
]


def _grid() -> sogm.SemanticGrid:
    g = sogm.SemanticGrid(8, 6, 0.1, layers=["anomaly", "corner", "obstacle"])
    g.add_log_odds(2, 3, 2, 0.85)
    return g


def _observations() -> np.ndarray:
    return np.random.default_rng(0).random((40, 3))


def _fitted(cls: type, **kwargs: Any) -> Any:
    model = cls(**kwargs)
    model.fit(_observations(), [20, 20])
    return model


def _fitting(cls: type) -> Callable[..., Any]:
    """An estimator of ``cls`` made from the arguments, fitted to two sequences."""

    def fit(n_components: Any, **more: Any) -> Any:
        return cls(n_components, **more).fit(_observations(), [20, 20])

    return fit


def _fitted_bakis() -> hmm.BakisHMM:
    return _fitted(hmm.BakisHMM, n_states=2, random_state=0)


def _saved(what: str) -> Any:
    """A grid, a scene or a Bakis HMM, after writing it to the working directory (the
    test's temporary directory), so that a case can read it back by name."""
    if what == "grid":
        g = _grid()
        g.save("grid.npz")
        g.save_map_server("obstacle", "map.yaml")
        return g
    if what == "scene":
        scene = sim.Scene.random(seed=1, n_objects=2)
        scene.to_file("scene.json")
        return scene
    model = _fitted_bakis()
    model.save("model.json")
    return model


def _grid_models() -> dict[str, Any]:
    ism = sogm.InverseSensorModel.from_probabilities(0.4, 0.7)
    return {"obstacle": ism, "corner": (-0.4, 0.85)}  # a model, and a pair of log-odds


@dataclass
class Case:
    """A call that succeeds: ``method`` of ``make()`` (or a function) with ``args``."""

    name: str
    make: Callable[[], Any] | None
    method: str | Callable[..., Any]
    args: tuple[Any, ...]
    kwargs: dict[str, Any] = field(default_factory=dict)
    # Positions of iteration counts: a huge one is a legitimate request to work that long.
    counts: tuple[int | str, ...] = ()
    # The arguments' names, where the signature does not give them (a lambda's *params).
    names: tuple[str, ...] = ()
    # What a refusal may name instead of an argument: the setting it is part of, or the
    # other argument of a pair whose lengths or sizes disagree.
    aliases: dict[str, str] = field(default_factory=dict)


# Refusals about what the data says, not about an argument's form: they name the cell,
# point, layer or file at fault instead.
ABOUT_THE_DATA = (sogm.OutOfMapError, sogm.UnknownLayerError, sogm.FileFormatError)


def _names(case: Case, obj: Any) -> list[str]:
    if case.names:
        return list(case.names)
    target = getattr(obj, case.method) if isinstance(case.method, str) else case.method
    return list(inspect.signature(target).parameters)


def _says(error: BaseException) -> str:
    """The message of an exception and its notes (pyo3 names a failed argument there)."""
    return " ".join([str(error), *getattr(error, "__notes__", [])])


def _state(obj: Any) -> Any:
    if isinstance(obj, sogm.SemanticGrid):
        return obj.to_bytes()
    if isinstance(obj, hmm.OnlineDecoder):
        return obj.to_json()
    try:
        return pickle.dumps(obj)
    except Exception:
        return None


def _supercells() -> supercell.Supercells:
    g = _grid()
    return supercell.Supercells.segment(g, cells_per_supercell=8, mask_unobserved=False)


PATH = np.array([[0.05, 0.05], [0.7, 0.5]])


def _short_mapping_run(
    scene: Any,
    resolution: Any,
    seed: Any,
    max_duration: Any,
    row_spacing: Any,
    odometry_noise: Any,
    heading_noise: Any,
    camera_calibration_error: Any,
    beams: Any,
    laser_noise: Any,
    hit_rate: Any,
    false_positive_rate: Any,
    **more: Any,
) -> Any:
    # Every parameter of a mapping run positionally; an infinite duration is a legitimate
    # request for the whole coverage path, so durations stop at 2 simulated seconds here.
    if isinstance(max_duration, float) and max_duration > 2.0:
        max_duration = 2.0
    return sim.simulate_mapping(
        scene,
        resolution,
        seed,
        max_duration=max_duration,
        row_spacing=row_spacing,
        odometry_noise=odometry_noise,
        heading_noise=heading_noise,
        camera_calibration_error=camera_calibration_error,
        beams=beams,
        laser_noise=laser_noise,
        hit_rate=hit_rate,
        false_positive_rate=false_positive_rate,
        **more,
    )


def _closing(draw: Callable[..., Any]) -> Callable[..., Any]:
    """A plotting function that closes its figures once drawn (thousands are drawn here)."""

    @functools.wraps(draw)
    def call(*args: Any, **kwargs: Any) -> Any:
        try:
            return draw(*args, **kwargs)
        finally:
            plt.close("all")

    return call


# The estimators' EM settings, as keyword arguments of a fit that succeeds.
EM_SETTINGS: dict[str, Any] = {
    "startprob_prior": 1.0,
    "transmat_prior": 1.0,
    "weights_prior": 1.0,
    "algorithm": "viterbi",
    "random_state": 0,
    "n_iter": 3,
    "tol": 1e-2,
    "params": "stmcw",
    "init_params": "stmcw",
}


QUICK = experiment.load_config(quick=True)

CASES = [
    Case(
        "grid.add_log_odds",
        _grid,
        "add_log_odds",
        (1, 2, 0, 0.85),
        aliases={"ix": "iy"},  # ix and iy of different lengths
    ),
    Case(
        "grid.integrate_ray", _grid, "integrate_ray", ((0.1, 0.1), (0.5, 0.4), True, _grid_models())
    ),
    Case(
        "grid.integrate_scan",
        _grid,
        "integrate_scan",
        ((0.1, 0.1), np.array([[0.5, 0.4], [0.2, 0.5]]), np.array([True, False]), _grid_models()),
        aliases={"endpoints": "hits"},  # as many endpoints as hits
    ),
    Case(
        "grid.cast_rays",
        _grid,
        "cast_rays",
        (np.array([[0.05, 0.05]]), np.array([[1.0, 1.0]]), 1.0),
    ),
    Case("grid.crop", _grid, "crop", (1, 1, 4, 3)),
    Case(
        "grid.reframe",
        _grid,
        "reframe",
        (-2, 1, 12, 3),
        # a window too large: width x height x layers values
        aliases={"width": "(cells x layers)", "height": "(cells x layers)"},
    ),
    Case("grid.grown_to_cover", _grid, "grown_to_cover", (PATH, 0.2)),
    Case("grid.fuse", _grid, "fuse", (_grid(),)),
    Case("grid.traverse", _grid, "traverse", (PATH,)),
    Case("grid.world_to_cell", _grid, "world_to_cell", (PATH,)),
    Case("grid.cell_to_world", _grid, "cell_to_world", (np.array([[1, 2]]),)),
    Case("grid.probabilities_at", _grid, "probabilities_at", (PATH,)),
    Case("grid.probabilities_of_cells", _grid, "probabilities_of_cells", (np.array([[1, 2]]),)),
    Case("grid.to_occupancy_grid", _grid, "to_occupancy_grid", ("obstacle",)),
    Case(
        "grid.set_prior_from_occupancy_grid",
        _grid,
        "set_prior_from_occupancy_grid",
        ("corner", np.full(48, 50, dtype=np.int8)),
    ),
    Case("grid.layer_index", _grid, "layer_index", ("corner",)),
    Case("grid.contains", _grid, "contains", (PATH,)),
    Case("grid.save", _grid, "save", ("saved.npz",)),
    Case(
        "grid.save_map_server",
        _grid,
        "save_map_server",
        ("obstacle", "saved.yaml", "trinary", 0.65, 0.196),
    ),
    Case("SemanticGrid.load", lambda: _saved("grid"), "load", ("grid.npz",)),
    Case(
        "SemanticGrid.from_map_server",
        lambda: _saved("grid"),
        "from_map_server",
        ("map.yaml", "obstacle", ["anomaly", "obstacle"], (-4.0, 4.0), 1e-6),
    ),
    Case(
        "grid.set_prior_from_map_server",
        lambda: _saved("grid"),
        "set_prior_from_map_server",
        ("corner", "map.yaml", 1e-6),
    ),
    Case(
        "SemanticGrid.from_occupancy_grid",
        None,
        sogm.SemanticGrid.from_occupancy_grid,
        (
            np.full(48, 50, dtype=np.int8),
            {"width": 8, "height": 6, "resolution": 0.1, "origin": (0.0, 0.0, 0.0)},
            "obstacle",
            ["anomaly", "obstacle"],
            (-4.0, 4.0),
            1e-6,
        ),
    ),
    Case("InverseSensorModel", None, sogm.InverseSensorModel, (-0.4, 0.85)),
    Case(
        "SemanticGrid",
        None,
        sogm.SemanticGrid,
        (8, 6, 0.1),
        {"layers": ["a", "b"]},
        # a grid too large: width x height x layers values
        aliases={"width": "(cells x layers)", "height": "(cells x layers)"},
    ),
    Case("SemanticGrid.from_bytes", None, sogm.SemanticGrid.from_bytes, (_grid().to_bytes(),)),
    Case(
        "InverseSensorModel.from_probabilities",
        None,
        sogm.InverseSensorModel.from_probabilities,
        (0.4, 0.7),
    ),
    Case(
        "BakisHMM.fit",
        lambda: hmm.BakisHMM(n_states=2, random_state=0),
        "fit",
        (_observations(), [20, 20]),
    ),
    Case("BakisHMM.predict", _fitted_bakis, "predict", (_observations(), [20, 20])),
    Case("BakisHMM.predict_proba", _fitted_bakis, "predict_proba", (_observations(), [20, 20])),
    Case("BakisHMM.decode", _fitted_bakis, "decode", (_observations(), [20, 20], "map")),
    Case("BakisHMM.sample", _fitted_bakis, "sample", (5, 1, 0)),
    Case(
        "BakisHMM.predict_classes",
        _fitted_bakis,
        "predict_classes",
        (_observations(), [20, 20], "viterbi"),
    ),
    Case(
        "BakisHMM.predict_class_proba",
        _fitted_bakis,
        "predict_class_proba",
        (_observations(), [20, 20]),
    ),
    Case("BakisHMM.bic", _fitted_bakis, "bic", (_observations(), [20, 20])),
    Case("BakisHMM.save", _fitted_bakis, "save", ("m.json",)),
    Case("BakisHMM.load", lambda: _saved("model"), "load", ("model.json",)),
    Case("BakisHMM.online", _fitted_bakis, "online", (1,)),
    Case(
        "BakisHMM(...).fit",  # estimators check their parameters when they fit, as scikit-learn's
        None,
        lambda *params, **more: hmm.BakisHMM(*params, **more).fit(_observations(), [20, 20]),
        (("ground", "table", "object"), 3, 2, 1, None, 0.1, "logit", "state", 0.1, 0.1, 1e-6, 1e-3),
        {**EM_SETTINGS, "params": "st"},
        counts=("n_iter",),
        names=(
            "classes",
            "n_states",
            "n_mix",
            "skip",
            "class_means",
            "init_var",
            "transform",
            "tie",
            "exit_prob",
            "jitter",
            "eps",
            "min_covar",
        ),
        # variances the Gaussian cannot evaluate, made from these (an absurd jitter makes
        # the data impossible under the initial model, whose refusal names jitter)
        aliases={"init_var": "covars", "min_covar": "covars"},
    ),
    Case(
        "GMMHMM(...).fit",  # every hyper-parameter, checked when the estimator fits
        None,
        _fitting(hmm.GMMHMM),
        (2,),
        {
            **EM_SETTINGS,
            "n_mix": 2,
            "covariance_type": "diag",
            "min_covar": 1e-3,
            "implementation": "log",
        },
        counts=("n_iter",),
    ),
    Case(
        "GaussianHMM(...).fit",  # every hyper-parameter, checked when the estimator fits
        None,
        _fitting(hmm.GaussianHMM),
        (2,),
        {
            **{k: v for k, v in EM_SETTINGS.items() if k != "weights_prior"},
            "params": "stmc",
            "init_params": "stmc",
            "covariance_type": "full",
            "min_covar": 1e-3,
            "means_prior": 0.0,
            "means_weight": 0.0,
            "covars_prior": 0.01,
            "covars_weight": 1.0,
        },
        counts=("n_iter",),
        aliases={"covars_prior": "covars"},  # covariances the Gaussian cannot evaluate
    ),
    Case(
        "GMMHMM.aic",
        lambda: _fitted(hmm.GMMHMM, n_components=2, n_mix=2, random_state=0),
        "aic",
        (_observations(), [20, 20]),
    ),
    Case(
        "GaussianHMM.fit",
        lambda: hmm.GaussianHMM(n_components=3, random_state=0),
        "fit",
        (_observations(), [20, 20]),
    ),
    Case(
        "GaussianHMM.score_samples",
        lambda: _fitted(hmm.GaussianHMM, n_components=3, random_state=0),
        "score_samples",
        (_observations(), [20, 20]),
    ),
    Case(
        "GMMHMM.fit",
        lambda: hmm.GMMHMM(n_components=2, n_mix=2, random_state=0),
        "fit",
        (_observations(), [30, 10]),
    ),
    Case(
        "GMMHMM.score",
        lambda: _fitted(hmm.GMMHMM, n_components=2, n_mix=2, random_state=0),
        "score",
        (_observations(),),
        aliases={"X": "observation sequence"},  # impossible under the model
    ),
    Case(
        "OnlineDecoder.push",
        lambda: _fitted_bakis().online(lag=1),
        "push",
        (np.array([0.2, 0.3, 0.1]),),
    ),
    Case("bakis_transmat", None, hmm.bakis_transmat, (3, 4, 1, 0.1)),
    Case(
        "slic",
        None,
        supercell.slic,
        (np.random.default_rng(1).random((12, 14, 3)), 6, 10.0, 5),
        {
            "spacing": (1.0, 1.0),
            "enforce_connectivity": True,
            "min_size_factor": 0.5,
            "max_size_factor": 3.0,
            "slic_zero": False,
            "start_label": 0,
            "mask": np.ones((12, 14), dtype=bool),
            "channel_axis": -1,
            "feature_weights": [1.0, 1.0, 1.0],
            "tol": 0.0,
            "sigma": 0.5,
            "convert2lab": False,
            "subsample_stride": 1,
        },
        counts=(3,),
        # a sigma is divided by the spacing; another channel axis makes the mask's shape wrong
        aliases={"image": "n_segments", "spacing": "sigma", "channel_axis": "like the image"},
    ),
    Case(
        "gaussian_filter",
        None,
        supercell.gaussian_filter,
        (np.random.default_rng(1).random((12, 14)), 1.0),
    ),
    Case("rgb_to_lab", None, supercell.rgb_to_lab, (np.random.default_rng(1).random((4, 5, 3)),)),
    Case(
        "Supercells.segment",
        None,
        supercell.Supercells.segment,
        (_grid(), 8, 0.3, False),
        {"eps": 1e-6, "subsample_stride": 1},
    ),
    Case(
        "Supercells.from_grid",
        None,
        supercell.Supercells.from_grid,
        (_grid(), np.arange(48).reshape(6, 8) // 12),
    ),
    Case(
        "Supercells",
        None,
        supercell.Supercells,
        (np.arange(48).reshape(6, 8) // 12, np.random.default_rng(2).random((6, 8, 3))),
        {"resolution": 0.1, "origin": (0.5, -0.5), "feature_space": "logit"},
    ),
    Case("Supercells.nearest", _supercells, "nearest", (PATH,)),
    Case("Supercells.refine", _supercells, "refine", (0.01, 0.5, 2), counts=(2,)),
    Case("Supercells.clustered", _supercells, "clustered", (0.0,)),
    Case("path.traverse", None, sogm_path.traverse, (_grid(), PATH)),
    Case(
        "path.observations",
        None,
        sogm_path.observations,
        (_grid(), np.array([[1, 1], [2, 2]]), "cell"),
    ),
    Case(
        "path.observations(clustered)",
        None,
        sogm_path.observations,
        (_grid(), np.array([[1, 1], [2, 2]]), "clustered", _supercells()),
    ),
    Case(
        "path.true_classes",
        None,
        sogm_path.true_classes,
        (np.zeros((6, 8), dtype=np.uint8), np.array([[1, 1]])),
    ),
    Case(
        "metrics.macro_f1",
        None,
        metrics.macro_f1,
        (np.array([0, 1, 2, 1]), np.array([0, 1, 1, 1]), 3),
    ),
    Case(
        "metrics.classification_scores",
        None,
        metrics.classification_scores,
        (np.array([0, 1, 2, 1]), np.array([0, 1, 1, 1]), 3),
    ),
    Case(
        "metrics.boundary_recall",
        None,
        metrics.boundary_recall,
        (np.arange(48).reshape(6, 8) // 12, np.arange(48).reshape(6, 8) // 16, 1),
    ),
    Case(
        "metrics.achievable_segmentation_accuracy",
        None,
        metrics.achievable_segmentation_accuracy,
        (np.arange(48).reshape(6, 8) // 12, np.arange(48).reshape(6, 8) // 16),
    ),
    Case(
        "metrics.undersegmentation_error",
        None,
        metrics.undersegmentation_error,
        (np.arange(48).reshape(6, 8) // 12, np.arange(48).reshape(6, 8) // 16),
    ),
    Case("metrics.compactness", None, metrics.compactness, (np.arange(48).reshape(6, 8) // 12,)),
    Case(
        "metrics.explained_variation",
        None,
        metrics.explained_variation,
        (np.arange(48).reshape(6, 8) // 12, np.random.default_rng(3).random((6, 8, 3))),
    ),
    Case("pretrained", None, sogm.pretrained, ("table-top",)),
    Case(
        "baselines.kmeans",
        None,
        baselines.kmeans,
        (np.random.default_rng(2).random((30, 3)), np.eye(3) * 0.8 + 0.1),
    ),
    Case(
        "baselines.nearest_mean",
        None,
        baselines.nearest_mean,
        (np.random.default_rng(2).random((30, 3)), np.eye(3) * 0.8 + 0.1),
    ),
    Case("baselines.stratified", None, baselines.stratified, (np.array([0, 1, 1, 2]), 3, 10, 7)),
    Case("baselines.majority", None, baselines.majority, (np.array([0, 1, 1, 2]), 3, 10)),
    Case(
        "Scene.random",
        None,
        sim.Scene.random,
        (1, 3, (1.2, 1.8), 0.72, 0.4, 0.15, False),
        # the scene's check names the table or the floor they make
        aliases={"table_size": "table", "table_height": "table", "floor_margin": "floor"},
    ),
    Case(
        "sim.simulate_mapping",
        None,
        _short_mapping_run,
        (
            sim.Scene.random(1, 2),
            0.05,  # resolution
            0,  # seed
            0.5,  # max_duration
            0.12,  # row_spacing
            0.005,  # odometry_noise
            0.002,  # heading_noise
            (0.01, -0.01),  # camera_calibration_error
            60,  # beams
            0.01,  # laser_noise
            0.85,  # hit_rate
            0.03,  # false_positive_rate
        ),
        {"texture": {"fraction": 0.1}, "progress": False, "return_info": False},
    ),
    Case(
        "path.decode",
        None,
        sogm_path.decode,
        (_grid(), PATH),
        {"model": None, "source": "clustered", "supercells": None},
    ),
    Case("Scene.class_at", lambda: sim.Scene.random(1), "class_at", (PATH,)),
    Case("Scene.from_json", None, sim.Scene.from_json, (sim.Scene.random(1, 2).to_json(),)),
    Case("Scene.from_file", lambda: _saved("scene"), "from_file", ("scene.json",)),
    Case("Scene.to_file", lambda: sim.Scene.random(1, 2), "to_file", ("saved.json",)),
    Case(
        "Scene.cast_rays",
        lambda: sim.Scene.random(1),
        "cast_rays",
        (np.array([0.0, 0.0, 1.0]), np.array([[0.0, 0.0, -1.0], [1.0, 0.0, -1.0]]), 3.0),
    ),
    Case("sim.random_paths", None, sim.random_paths, (sim.Scene.random(1), 3, 0)),
    Case("experiment.load_config", None, experiment.load_config, (None, True, 3)),
    Case("experiment.config_document", None, experiment.config_document, (QUICK,)),
    Case("experiment.bakis_model", None, experiment.bakis_model, (QUICK, 5, 0)),
    Case(
        "plot.grid_layer",
        None,
        _closing(plot.grid_layer),
        (_grid(), "obstacle"),
        {
            "ax": None,
            "values": "log_odds",
            "cmap": "magma",
            "colorbar": False,
            "unobserved": "white",
        },
    ),
    Case("plot.grid_layers", None, _closing(plot.grid_layers), (_grid(),), {"cmap": "magma"}),
    Case(
        "plot.supercell_boundaries",
        None,
        _closing(plot.supercell_boundaries),
        (_grid(), np.arange(48).reshape(6, 8) // 12, 1),
        {"ax": None, "color": "red", "colorbar": False},
    ),
    Case(
        "plot.trajectory",
        None,
        _closing(plot.trajectory),
        (_grid(), PATH, [0, 2], [1, 2]),
        {"classes": ("ground", "table", "object"), "layer": 2, "ax": None},
    ),
    Case(
        "plot.scene",
        None,
        _closing(plot.scene),
        (sim.Scene.random(1, 2), PATH),
        {"classes": ("floor", "table", "object"), "ax": None},
    ),
    Case(
        "plot.path_profile",
        None,
        _closing(plot.path_profile),
        (_observations()[:4], np.full((4, 3), 1 / 3)),
        {
            "layers": ("anomaly", "corner", "obstacle"),
            "classes": ("ground", "table", "object"),
            "distance": np.linspace(0.0, 0.3, 4),
            "axes": None,
        },
    ),
    Case(
        "plot.boxplots",
        None,
        _closing(plot.boxplots),
        ({"J = 3": [0.5, 0.6], "J = 8": np.array([0.7, 0.65])},),
        {"reference_lines": {"k-means": 0.58}, "ax": None, "ylabel": "macro F1"},
    ),
]


def _call(case: Case, obj: Any, args: tuple[Any, ...], kwargs: dict[str, Any] | None = None) -> Any:
    target = getattr(obj, case.method) if isinstance(case.method, str) else case.method
    return target(*args, **(case.kwargs if kwargs is None else kwargs))


def _slots(case: Case, obj: Any) -> list[tuple[int | str, str, Any]]:
    """Every positional argument, then every keyword argument of the starting call:
    where it goes, its name and its starting value."""
    names = _names(case, obj)
    slots: list[tuple[int | str, str, Any]] = [(i, names[i], v) for i, v in enumerate(case.args)]
    return slots + [(key, key, v) for key, v in case.kwargs.items()]


def _with(case: Case, position: int | str, value: Any) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """The starting call's arguments with ``value`` in ``position``."""
    if isinstance(position, int):
        return (*case.args[:position], value, *case.args[position + 1 :]), case.kwargs
    return case.args, {**case.kwargs, position: value}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_every_argument_survives_every_hostile_value(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # a call that takes a path writes here
    warnings.simplefilter("ignore")  # some hostile inputs are refused with a warning
    obj = case.make() if case.make is not None else None
    _call(case, obj, case.args)  # the starting call must succeed
    refused = 0
    unnamed: list[str] = []
    foreign: list[str] = []
    for position, name, _ in _slots(case, obj):
        for value in BANK:
            if position in case.counts and isinstance(value, int) and value > 1000:
                continue
            args, kwargs = _with(case, position, value)
            obj = case.make() if case.make is not None else None
            before = _state(obj)
            try:
                _call(case, obj, args, kwargs)
            except Exception as e:
                if isinstance(position, int):
                    refused += 1
                assert _state(obj) == before, (
                    f"{case.name}: a refused call with argument {name} = {value!r:.60} "
                    "changed the object"
                )
                said = _says(e)
                # The operating system's refusal of a file (it does not exist, a directory
                # is in the way) is Python's own OSError, naming the file as `open` does.
                about_a_file = isinstance(e, OSError) and isinstance(value, str)
                if about_a_file:
                    assert e.filename == value, f"{case.name}: {name} = {value!r}: {said}"
                    continue
                # A legitimate count too large for memory may run out of it; everything
                # else is refused with sogm's exceptions, so one except catches them all.
                if not isinstance(e, (sogm.SogmError, MemoryError)):
                    foreign.append(f"{name} = {value!r:.40}: {type(e).__name__}: {said:.120}")
                if not (
                    name in said
                    or case.aliases.get(name, "\0") in said
                    or isinstance(e, ABOUT_THE_DATA)
                ):
                    unnamed.append(f"{name} = {value!r:.40}: {type(e).__name__}: {said:.120}")
            except BaseException as e:  # a Rust panic (PanicException) or worse
                pytest.fail(
                    f"{case.name}: argument {name} = {value!r:.60} raised "
                    f"{type(e).__module__}.{type(e).__name__}: {e}"
                )
    # The bank is hostile: most of it must be refused, or the case tests nothing.
    assert refused >= len(case.args) * len(BANK) // 3, f"{case.name}: only {refused} refused"
    # Every refusal says which argument was at fault.
    assert not unnamed, f"{case.name}: refusals that do not name the argument:\n" + "\n".join(
        unnamed[:10]
    )
    assert not foreign, f"{case.name}: refusals that are no SogmError:\n" + "\n".join(foreign[:10])


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _bools_for(value: Any) -> list[Any]:
    """Bools in the place of a scalar number, or of one number of a tuple of numbers."""
    if _is_number(value):
        return [True, np.True_, False]
    if isinstance(value, tuple) and value and all(_is_number(v) for v in value):
        return [(True, *value[1:]), (*value[:-1], np.True_)]
    return []


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_no_number_argument_takes_a_bool(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Python counts True as 1, but a flag passed for a count, a length or a probability
    # is a caller's mistake: every scalar number of every call refuses Python's and
    # numpy's bools, also inside a pair such as an origin (x, y).
    monkeypatch.chdir(tmp_path)
    warnings.simplefilter("ignore")
    obj = case.make() if case.make is not None else None
    accepted: list[str] = []
    for position, name, start in _slots(case, obj):
        if isinstance(start, dict):
            # A dict of numbers or pairs (a texture, a grid's sensor models): each value
            # in turn takes the bools.
            variants = [
                {**start, key: bad} for key, value in start.items() for bad in _bools_for(value)
            ]
        else:
            variants = _bools_for(start)
        for value in variants:
            args, kwargs = _with(case, position, value)
            obj = case.make() if case.make is not None else None
            try:
                _call(case, obj, args, kwargs)
            except Exception as e:
                assert name in _says(e) or case.aliases.get(name, "\0") in _says(e), (
                    f"{case.name}: {name} = {value!r} refused without its name: {_says(e)}"
                )
            else:
                accepted.append(f"{name} = {value!r}")
    assert not accepted, f"{case.name}: bools taken for numbers: {accepted}"
