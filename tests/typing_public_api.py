"""Uses the public API with annotations; checked by `mypy --strict` in the test command
(it is not a test module)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

import sogm


def build() -> sogm.SemanticGrid:
    grid = sogm.SemanticGrid(50, 40, 0.02, origin=(0.0, 0.0))
    model = sogm.InverseSensorModel.from_probabilities(0.4, 0.7)
    update = grid.integrate_scan((0.5, 0.4), [[0.9, 0.4]], [True], {"obstacle": model})
    passed: int = update["passed_cells"]
    assert passed >= 0
    return grid


def decode(x: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    model = sogm.BakisHMM(n_states=3, random_state=0).fit(x)
    return model.predict_classes(x)


def segment(grid: sogm.SemanticGrid) -> float:
    labels = sogm.slic(grid.log_odds, n_segments=10, compactness=1.0)
    cells = sogm.Supercells.from_grid(grid, labels)
    nearest: npt.NDArray[np.int64] = cells.nearest([[0.1, 0.1]])
    assert nearest.shape == (1,)
    return sogm.metrics.compactness(labels)


def cast(scene: sogm.sim.Scene) -> npt.NDArray[np.int64]:
    rays = scene.cast_rays([0.0, 0.0, 1.0], [[0.0, 0.0, -1.0]], max_range=2.0)
    distance: npt.NDArray[np.float64] = rays["distance"]
    assert distance.shape == (1,) and rays["hit"].shape == (1,)
    return rays["class"]


def poses(scene: sogm.sim.Scene) -> tuple[sogm.SemanticGrid, npt.NDArray[np.float64]]:
    grid, _truth = sogm.sim.simulate_mapping(scene, max_duration=1.0)
    _grid, _truth, info = sogm.sim.simulate_mapping(scene, max_duration=1.0, return_info=True)
    return grid, np.asarray(info["poses"], dtype=float)
