"""sogm.sim: scenes, files, mapping runs, evaluation paths, bad input."""

from __future__ import annotations

import copy
import json
import os
import pickle
import re
import signal
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import sogm
from sogm.sim import Scene, random_paths, simulate_mapping


def test_random_scenes_are_seeded_and_round_trip_through_files(tmp_path: Path) -> None:
    a, b, c = Scene.random(3), Scene.random(3), Scene.random(4)
    assert a == b and a != c
    assert a.n_objects == 6
    path = tmp_path / "scene.json"
    a.to_file(path)
    assert Scene.from_file(path) == a
    doc = json.loads(path.read_text())
    assert set(doc) == {"floor", "walls", "table", "objects"}
    walled = Scene.random(3, walls=True)
    assert walled != a and json.loads(walled.to_json())["walls"] is True
    assert {o["kind"] for o in doc["objects"]} <= {"mug", "box", "book"}


def test_mapping_produces_a_grid_and_its_truth() -> None:
    scene = Scene.random(5, n_objects=3)
    steps = []
    grid, truth = simulate_mapping(
        scene,
        resolution=0.02,
        seed=1,
        max_duration=30.0,
        progress=lambda s, n: steps.append((s, n)),
    )
    assert grid.layers == ("anomaly", "corner", "obstacle")
    assert truth.shape == (grid.height, grid.width) and truth.dtype == np.uint8
    assert set(np.unique(truth)) == {0, 1, 2}
    assert steps and steps[-1][0] == steps[-1][1]
    centres = grid.cell_to_world(np.argwhere(truth == 2)[:, ::-1])
    np.testing.assert_array_equal(scene.class_at(centres), 2)
    again, _ = simulate_mapping(scene, resolution=0.02, seed=1, max_duration=30.0)
    assert again == grid
    other, _ = simulate_mapping(scene, resolution=0.02, seed=2, max_duration=30.0)
    assert other != grid
    # With what the run did: the same map, and the robot's poses, all on the table.
    same, same_truth, info = simulate_mapping(
        scene, resolution=0.02, seed=1, max_duration=30.0, return_info=True
    )
    assert same == grid and (same_truth == truth).all()
    poses = info["poses"]
    assert poses.shape == (len(poses), 3) and len(poses) > 100
    assert 0 < info["duration"] <= 30.0 + 1e-9 and info["rays"] > 0
    assert (scene.class_at(poses[:, :2]) == 1).all()


def test_random_paths_cross_class_boundaries() -> None:
    scene = Scene.random(1)
    paths = random_paths(scene, 50, seed=0)
    assert paths.shape == (50, 2, 2)
    np.testing.assert_array_equal(paths, random_paths(scene, 50, seed=0))
    grid, truth = simulate_mapping(scene, resolution=0.02, max_duration=1.0)
    crossing = 0
    for p in paths:
        cells, _ = grid.traverse(p)
        crossing += len(set(truth[cells[:, 1], cells[:, 0]])) > 1
    assert crossing >= 10


TABLE = {"center": [0, 0], "size": [1, 1], "height": 0.7, "thickness": 0.03}
MUG_OFF = {"kind": "mug", "center": [0.6, 0], "radius": 0.04, "height": 0.1}
BAD_SCENES = [
    ({"floor": [3, 3], "walls": False, "table": TABLE}, "objects"),
    ({"floor": [3, 3], "table": TABLE, "objects": []}, "walls"),
    ({"floor": [3, 3], "walls": False, "table": TABLE, "objects": [], "lamp": 1}, "lamp"),
    (
        {"floor": [3, 3], "walls": False, "table": {**TABLE, "size": [-1, 1]}, "objects": []},
        "table",
    ),
    ({"floor": [3, 3], "walls": False, "table": TABLE, "objects": [MUG_OFF]}, "not entirely"),
    ({"floor": [3, 3], "walls": False, "table": TABLE, "objects": [{"kind": "vase"}]}, "vase"),
]


@pytest.mark.parametrize(("doc", "match"), BAD_SCENES)
def test_bad_scene_files_are_refused(doc: dict, match: str) -> None:
    with pytest.raises(sogm.InvalidArgumentError, match=match):
        Scene.from_json(json.dumps(doc))


def test_a_scene_file_that_is_not_json_is_refused(tmp_path) -> None:
    with pytest.raises(sogm.InvalidArgumentError, match="text: invalid scene: scene file"):
        Scene.from_json("not json")
    # Read from a file: a FileFormatError naming the file; a missing file, the OSError
    # that open() raises, with its filename.
    bad = tmp_path / "bad.json"
    bad.write_text("not json")
    with pytest.raises(sogm.FileFormatError, match=r"bad\.json"):
        Scene.from_file(bad)
    with pytest.raises(FileNotFoundError) as missing:
        Scene.from_file(tmp_path / "missing.json")
    assert missing.value.filename == str(tmp_path / "missing.json")
    with pytest.raises(IsADirectoryError):
        Scene.random(1).to_file(tmp_path)


def test_bad_simulation_parameters_are_refused() -> None:
    with pytest.raises(sogm.InvalidArgumentError, match="n_objects"):
        Scene.random(0, n_objects=-1)
    with pytest.raises(sogm.InvalidArgumentError, match="could not place"):
        Scene.random(0, n_objects=60, table_size=(1.0, 1.0))
    with pytest.raises(sogm.InvalidArgumentError, match="table"):
        Scene.random(0, table_size=(-1.0, 1.0))
    scene = Scene.random(0, n_objects=1)
    with pytest.raises(sogm.InvalidArgumentError, match="beams"):
        simulate_mapping(scene, beams=10**9)
    with pytest.raises(sogm.InvalidArgumentError, match="resolution"):
        simulate_mapping(scene, resolution=0.0)
    # Each setting is named with what it must be and what came, not a dump of them all.
    for keyword, bad, shown in (("hit_rate", 1.5, "1.5"), ("false_positive_rate", np.nan, "NaN")):
        with pytest.raises(
            sogm.InvalidArgumentError,
            match=rf"^invalid camera\.{keyword}: expected a probability in \[0, 1\], got {shown}$",
        ):
            simulate_mapping(scene, **{keyword: bad})
    # Infinite noise would empty the map without a word; an infinite calibration error
    # would move every detection off it.
    with pytest.raises(
        sogm.InvalidArgumentError,
        match=r"laser_noise: expected a finite range noise >= 0 m, got inf",
    ):
        simulate_mapping(scene, laser_noise=float("inf"))
    for error in ((float("inf"), 0.0), (0.0, float("nan")), (1e6, 0.0)):
        with pytest.raises(sogm.InvalidArgumentError, match="camera_calibration_error"):
            simulate_mapping(scene, camera_calibration_error=error)


@pytest.mark.parametrize(
    ("keyword", "bad", "expected"),
    [
        ("table_size", (1.5, 1.2), r"side lengths \(min, max\) with 0 < min <= max <= 100 m"),
        ("table_size", (1.0, float("inf")), r"side lengths .* 100 m"),
        ("table_height", float("nan"), r"a height in \(0\.05, 100\] m"),
        ("table_height", 1e300, r"a height in \(0\.05, 100\] m"),
        ("floor_margin", -0.5, r"a margin >= 0 m that keeps the floor .* within 100 m"),
        ("floor_margin", 60.0, r"a margin >= 0 m that keeps the floor .* within 100 m"),
        ("clearance", float("inf"), r"a finite gap >= 0 m"),
        ("n_objects", 65, r"at most 64 objects"),
    ],
)
def test_random_scene_parameters_out_of_range_are_named(
    keyword: str, bad: object, expected: str
) -> None:
    # One parameter, what it must be, and what came: not a dump of every setting.
    with pytest.raises(sogm.InvalidArgumentError, match=rf"^invalid scene: {keyword}: ") as info:
        Scene.random(0, **{keyword: bad})
    said = str(info.value)
    assert re.search(rf"expected {expected}, got ", said), said
    assert "SceneParams" not in said and "Table {" not in said, said


def test_absurd_run_sizes_are_refused_before_anything_is_allocated() -> None:
    scene = Scene.random(5, n_objects=2)
    with pytest.raises(sogm.InvalidArgumentError, match="n"):
        random_paths(scene, 10**15, 0)
    with pytest.raises(sogm.InvalidArgumentError, match="spacing"):
        simulate_mapping(scene, resolution=0.02, row_spacing=1e-9)
    # An unbounded duration drives the coverage path once and stops.
    grid, _ = simulate_mapping(scene, resolution=0.05, max_duration=float("inf"), beams=60)
    assert grid.counts.sum() > 0


def test_negative_counts_and_seeds_name_the_argument() -> None:
    scene = Scene.random(5, n_objects=2)
    for call, name in (
        (lambda: random_paths(scene, -1, 0), "n"),
        (lambda: random_paths(scene, 3, -1), "seed"),
        (lambda: Scene.random(-1), "seed"),
        (lambda: simulate_mapping(scene, seed=-1, resolution=0.05, max_duration=0.5), "seed"),
    ):
        with pytest.raises(sogm.InvalidArgumentError, match=f"^{name}: expected .*got -1"):
            call()


def test_rays_straight_down_land_on_the_class_the_truth_gives() -> None:
    # The ray-cast world against the ground truth: from 2 m up, straight down onto points
    # all over the floor, the table and its objects (away from footprint borders, where a
    # ray may graze either side), each hits the class `class_at` gives, at the height of
    # its top.
    scene = Scene.random(seed=9, n_objects=10, clearance=0.03)
    t = scene.table
    rng = np.random.default_rng(4)
    half = np.array(t["size"]) / 2 + 0.3
    xy = np.array(t["center"]) + rng.uniform(-1, 1, (4000, 2)) * half
    truth = scene.class_at(xy)
    steps = [np.array(s) for s in ([0.002, 0], [-0.002, 0], [0, 0.002], [0, -0.002])]
    inner = np.all([scene.class_at(xy + s) == truth for s in steps], axis=0)
    origins = np.column_stack([xy, np.full(len(xy), 2.0)])
    down = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    rays = scene.cast_rays(origins, down, max_range=3.0)
    assert rays["hit"].all()
    assert (rays["class"][inner] == truth[inner]).all()
    top = 2.0 - rays["distance"]
    np.testing.assert_allclose(rays["point"][:, 2], top, atol=1e-9)
    np.testing.assert_allclose(rays["point"][:, :2], xy, atol=1e-9)
    on = inner & (truth == 0)
    np.testing.assert_allclose(top[on], 0.0, atol=1e-4)
    on = inner & (truth == 1)
    np.testing.assert_allclose(top[on], t["height"], atol=1e-4)
    on = inner & (truth == 2)
    objects = json.loads(scene.to_json())["objects"]
    tallest = max(o.get("height", o.get("size", [0, 0, 0])[2]) for o in objects)
    assert (top[on] > t["height"] + 0.02).all() and (top[on] <= t["height"] + tallest + 1e-4).all()
    assert inner.mean() > 0.9 and {0, 1, 2} <= set(truth[inner].tolist())


def test_a_scene_keeps_its_colliders_and_answers_as_a_fresh_copy_does() -> None:
    # The first ray cast builds the colliders and the scene keeps them: later calls, calls
    # from many threads at once, and a fresh copy of the scene all give the same bits, and
    # a scene that was cast through still equals one that was not.
    scene = Scene.random(seed=4, n_objects=12, clearance=0.05)
    rng = np.random.default_rng(8)
    origins = np.column_stack([rng.uniform(-1, 1, (500, 2)), np.full(500, 1.5)])
    dirs = np.column_stack([rng.uniform(-0.5, 0.5, (500, 2)), -np.ones(500)])
    fresh = Scene.from_json(scene.to_json())
    first = scene.cast_rays(origins, dirs)
    assert scene == fresh
    with ThreadPoolExecutor(4) as pool:
        answers = list(pool.map(lambda _: scene.cast_rays(origins, dirs), range(8)))
    answers.append(fresh.cast_rays(origins, dirs))
    for again in answers:
        for key in ("hit", "distance", "point", "class"):
            np.testing.assert_array_equal(again[key], first[key])
    # Another scene has colliders of its own.
    other = Scene.random(seed=5, n_objects=12, clearance=0.05).cast_rays(origins, dirs)
    assert not np.array_equal(other["distance"], first["distance"])


def test_a_scene_tells_its_floor_walls_and_objects_as_its_file_does() -> None:
    for scene in (Scene.random(seed=3, n_objects=9, walls=True), Scene.random(seed=4)):
        doc = json.loads(scene.to_json())
        assert scene.floor == tuple(doc["floor"]) and scene.walls is doc["walls"]
        assert len(scene.objects) == scene.n_objects == len(doc["objects"])
        for got, want in zip(scene.objects, doc["objects"]):
            assert got.keys() == want.keys()
            assert {k: list(v) if isinstance(v, tuple) else v for k, v in got.items()} == want
    kinds = {o["kind"] for o in Scene.random(seed=3, n_objects=30, clearance=0.03).objects}
    assert kinds == {"mug", "box", "book"}


def test_scenes_pickle_and_copy_to_the_bit() -> None:
    # Scenes travel to worker processes: pickled, copied or deep-copied, a scene equals
    # its original, casts the same rays and maps to the same grid.
    scene = Scene.random(seed=6, n_objects=8, walls=True)
    scene.cast_rays([0.0, 0.0, 1.0], [[0.1, 0.0, -1.0]])  # colliders built before copying
    rays = (np.array([0.0, 0.0, 1.2]), np.random.default_rng(3).normal(size=(300, 3)))
    grid, truth = simulate_mapping(scene, resolution=0.04, max_duration=3.0, beams=90)
    for twin in (pickle.loads(pickle.dumps(scene)), copy.copy(scene), copy.deepcopy(scene)):
        assert twin == scene and twin.to_json() == scene.to_json()
        a, b = twin.cast_rays(*rays), scene.cast_rays(*rays)
        for key in ("hit", "distance", "point", "class"):
            np.testing.assert_array_equal(a[key], b[key])
        g, t = simulate_mapping(twin, resolution=0.04, max_duration=3.0, beams=90)
        assert g == grid
        np.testing.assert_array_equal(t, truth)


def test_rays_that_miss_report_their_full_range_and_bad_rays_are_refused() -> None:
    scene = Scene.random(seed=9, n_objects=3)
    up = scene.cast_rays([0.0, 0.0, 1.0], [[0.0, 0.0, 2.0], [3.0, 0.0, 4.0]], max_range=2.5)
    assert not up["hit"].any() and (up["class"] == -1).all()
    np.testing.assert_array_equal(up["distance"], [2.5, 2.5])
    np.testing.assert_allclose(up["point"], [[0.0, 0.0, 3.5], [1.5, 0.0, 3.0]])
    # One origin for every ray, or one each: the same answers.
    dirs = np.array([[0.3, 0.1, -1.0], [-0.2, 0.4, -1.0]])
    one = scene.cast_rays([0.0, 0.0, 1.5], dirs)
    each = scene.cast_rays([[0.0, 0.0, 1.5]] * 2, dirs)
    for key in ("hit", "distance", "point", "class"):
        np.testing.assert_array_equal(one[key], each[key])
    bad = [
        (([0.0, 0.0], dirs), "origins"),
        (([[0.0, 0.0, 1.0]] * 3, dirs), "origins"),
        (([0.0, np.nan, 1.0], dirs), "origins"),
        (([0.0, 0.0, 5e3], dirs), "origins"),
        (([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]), "directions"),
        (([0.0, 0.0, 1.0], [[0.0, 0.0, 0.0]]), "directions"),
        (([0.0, 0.0, 1.0], [[np.inf, 0.0, -1.0]]), "directions"),
    ]
    for (origins, directions), name in bad:
        with pytest.raises(sogm.InvalidArgumentError, match=name):
            scene.cast_rays(origins, directions)
    for max_range in (0.0, -1.0, np.nan, np.inf, 2e3):
        with pytest.raises(sogm.InvalidArgumentError, match="max_range"):
            scene.cast_rays([0.0, 0.0, 1.0], dirs, max_range=max_range)


def test_an_exception_of_the_progress_callback_stops_the_run_and_is_raised() -> None:
    scene = Scene.random(5, n_objects=3)
    calls = []

    def fails(step: int, steps: int) -> None:
        calls.append((step, steps))
        raise RuntimeError("the progress bar broke")

    with pytest.raises(RuntimeError, match="the progress bar broke"):
        simulate_mapping(scene, resolution=0.02, seed=1, max_duration=30.0, progress=fails)
    assert len(calls) == 1 and calls[0][0] == 50 < calls[0][1]  # called once, then stopped
    for bad in ("no", 3, [print]):
        with pytest.raises(sogm.InvalidArgumentError, match=r"^progress: expected True, False"):
            simulate_mapping(scene, resolution=0.02, max_duration=1.0, progress=bad)
    with pytest.raises(sogm.InvalidArgumentError, match=r"^return_info: expected True or False"):
        simulate_mapping(scene, resolution=0.02, max_duration=1.0, return_info="no")
    # The compiled function checks its callback too, before the run starts.
    with pytest.raises(sogm.ArgumentTypeError, match=r"^progress: expected a callable or None"):
        sogm._core.simulate_mapping(scene, resolution=0.02, max_duration=1.0, progress=3)


def test_ctrl_c_stops_a_long_mapping_run() -> None:
    # The whole coverage path of a 4 m table at 1 cm takes 1 to 4 s (924 simulated s);
    # SIGINT arrives after 0.2 s. The progress callback is a built-in
    # (dict.__setitem__), which runs no Python code: only the run's own look at pending
    # signals can stop it before its end.
    scene = Scene.random(5, n_objects=3, table_size=(4.0, 4.0))
    seen: dict[int, int] = {}
    timer = threading.Timer(0.2, os.kill, args=(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            simulate_mapping(
                scene, resolution=0.01, max_duration=float("inf"), progress=seen.__setitem__
            )
    finally:
        timer.cancel()
    assert seen, "the run reported its progress before the interrupt"
    step = max(seen)
    assert step < seen[step]  # stopped part way, before the last of its steps
