"""The AMiRo table-top simulator: scenes, mapping runs, ground truth, evaluation paths.

The paper recorded its data in Gazebo; this ray-cast simulator (rapier/parry in the Rust
crate ``sogm-sim``) produces semantic occupancy grid maps and their ground truth in
seconds, deterministically from a seed.

- The AMiRo: diameter 0.099 m, wheel separation 0.069 m, height 0.084 m, driving a
  boustrophedon coverage path over the table at 10 Hz (0.15 m/s, 2 rad/s), kept 4 cm
  from the edge and from every object.
- A Hokuyo URG-04LX-like laser (683 beams over ±120°, 0.08-5 m, 1 cm noise) on the lid
  0.15 m above the table, pitched 45° down; a front camera (80° x 40°, tilted 25° down,
  24 x 8 rays) with an anomaly detector (objects detected with ``hit_rate``, false
  positives with ``false_positive_rate``, 1 cm blur).
- Layers: obstacle (laser returns above the table plane), corner (laser range
  discontinuities: the table edge, object contours), anomaly (camera detections), mapped
  with a drifting odometry estimate and a 1 cm camera calibration error, so the layers are
  noisy, sparse and mis-registered against each other, as in real mapping.
- Classes: 0 ground, 1 table, 2 object (top-down: object over table over ground).
- Rays: ``Scene.cast_rays`` answers rays through the scene's solids as the sensors see
  them, for sensors of one's own.
- Scenes never change once made; they compare equal by content, and save (``to_file``,
  ``to_json``), pickle and copy to the bit.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, Literal, overload

import numpy as np
import numpy.typing as npt

from . import _checks, _core
from .errors import InvalidArgumentError

__all__ = ["CLASSES", "SIMULATOR_REVISION", "Scene", "random_paths", "simulate_mapping"]

CLASSES = ("ground", "table", "object")
#: Raised whenever the same scene, parameters and seed give another map, ground truth or
#: path (``sogm_sim::OUTPUT_REVISION``): key caches of simulated maps on it.
SIMULATOR_REVISION: int = _core.SIMULATOR_REVISION
Scene = _core.Scene


def _bar(step: int, steps: int) -> None:
    width = 30
    done = int(width * step / max(steps, 1))
    print(f"\rmapping [{'#' * done}{'.' * (width - done)}] {step}/{steps}", end="", file=sys.stderr)
    if step == steps:
        print(file=sys.stderr)


@overload
def simulate_mapping(
    scene: _core.Scene,
    resolution: float = ...,
    seed: int = ...,
    progress: bool | Callable[[int, int], Any] = ...,
    *,
    return_info: Literal[False] = ...,
    **kwargs: Any,
) -> tuple[_core.SemanticGrid, npt.NDArray[np.uint8]]: ...


@overload
def simulate_mapping(
    scene: _core.Scene,
    resolution: float = ...,
    seed: int = ...,
    progress: bool | Callable[[int, int], Any] = ...,
    *,
    return_info: Literal[True],
    **kwargs: Any,
) -> tuple[_core.SemanticGrid, npt.NDArray[np.uint8], dict[str, Any]]: ...


def simulate_mapping(
    scene: _core.Scene,
    resolution: float = 0.01,
    seed: int = 0,
    progress: bool | Callable[[int, int], Any] = False,
    *,
    return_info: bool = False,
    **kwargs: Any,
) -> (
    tuple[_core.SemanticGrid, npt.NDArray[np.uint8]]
    | tuple[_core.SemanticGrid, npt.NDArray[np.uint8], dict[str, Any]]
):
    """Maps a scene with the AMiRo.

    Parameters
    ----------
    scene : Scene
    resolution : float, default 0.01
        Metres per cell of the grid, which covers the scene's floor.
    seed : int, default 0
        Seed of the sensor noise, the detector and the odometry drift.
    progress : bool or callable, default False
        True draws a progress bar on stderr; a callable gets ``(step, steps)`` every 50
        steps and at the end. An exception it raises stops the run and is raised. So
        does Ctrl-C (``KeyboardInterrupt``), with or without a progress callback.
    return_info : bool, default False
        Also return what the run did (see ``info`` below).
    **kwargs
        ``max_duration`` (s), ``row_spacing`` (m), ``odometry_noise`` (m per m),
        ``heading_noise`` (rad per rad), ``camera_calibration_error`` (m, m), ``beams``,
        ``laser_noise`` (m), ``hit_rate``, ``false_positive_rate``, and ``texture``: a
        dict of table-top patches the detectors misread every time (``fraction`` of
        the table covered, 0 by default; ``patch_size`` m, 0.04; ``anomaly_rate``, 0.8;
        ``range_bias`` m, 0.03; ``seed``, the run's ``seed`` by default), see
        ``sogm_sim::texture``.

    Returns
    -------
    grid : SemanticGrid
        Layers anomaly, corner, obstacle.
    truth : ndarray of uint8, shape (H, W)
        Ground-truth classes of the cells.
    info : dict, only with ``return_info=True``
        ``poses`` ``(T, 3)`` the robot's true poses ``(x, y, yaw)`` at 10 Hz (for
        ``sogm.plot.scene``), ``duration`` the simulated seconds, ``rays`` the rays cast.
    """
    if not (isinstance(progress, bool) or callable(progress)):
        raise InvalidArgumentError(
            f"progress: expected True, False or a callable (step, steps), got {progress!r}"
        )
    _checks.flag(return_info, "return_info")
    callback = _bar if progress is True else (progress or None)
    grid, truth, info = _core.simulate_mapping(
        scene, resolution=resolution, seed=seed, progress=callback, **kwargs
    )
    if return_info:
        return grid, truth, info
    return grid, truth


def random_paths(scene: _core.Scene, n: int, seed: int) -> npt.NDArray[np.float64]:
    """Random straight evaluation paths that cross class boundaries: from a random point
    on the table in a random direction, 0.3 to 0.9 m long (less where the floor ends).

    Parameters
    ----------
    scene : Scene
        The scene the paths run through.
    n : int
        Number of paths.
    seed : int
        The same seed gives the same paths.

    Returns
    -------
    ndarray, shape (n, 2, 2)
        ``[start, end]`` of every path, world coordinates ``(x, y)`` in metres.
    """
    return _core.random_paths(scene, _checks.integer(n, "n"), _checks.seed(seed))
