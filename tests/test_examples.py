"""The example scripts run (they are part of the documentation)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import matplotlib  # noqa: F401  (a test dependency: the examples draw figures)
import numpy as np

import sogm

ROOT = Path(__file__).resolve().parents[1]


def test_make_figures_draws_every_picture(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "make_figures.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    for name in ("grid_layers", "supercells", "path_profile", "trajectory", "scene"):
        png = tmp_path / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size > 5000


def _load_example(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bakis_length_errors_splits_wrong_steps_by_kind() -> None:
    errors = _load_example("bakis_length_errors")
    true = [np.array([0, 0, 0, 1, 1, 1, 1, 1]), np.full(10, 2)]
    decoded = [np.array([0, 0, 1, 1, 1, 1, 0, 1]), np.full(10, 2)]
    # Two wrong steps: index 2 next to the true change 2 -> 3, index 6 inside a stretch;
    # decoded stretches 2, 4, 1, 1 and 10 steps long.
    assert errors.error_kinds(true, decoded) == (2, 0.5, 1.0, 0.8)


def _run_on_a_tiny_configuration(name: str, tmp_path: Path) -> str:
    """Standard output of ``examples/<name>.py`` on one repetition of a tiny protocol
    with Bakis lengths 3 and 5 (its maps cached under ``tmp_path``)."""
    config = tmp_path / "tiny.json"
    config.write_text(
        json.dumps(
            {
                "scenes": {"train": 1, "test": 1, "n_objects": 3},
                "mapping": {"resolution": 0.02, "max_duration": 20.0},
                "supercells": {"cells_per_supercell": 30},
                "paths": {"per_scene": 10},
                "hmm": {"n_iter": 2},
            }
        )
    )
    script = ROOT / "examples" / f"{name}.py"
    args = ["--config", str(config), "--repetitions", "1", "--lengths", "3", "5"]
    env = {**os.environ, "SOGM_CACHE": str(tmp_path / "cache")}
    r = subprocess.run(
        [sys.executable, str(script), *args], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_bakis_length_errors_runs_on_a_small_configuration(tmp_path: Path) -> None:
    stdout = _run_on_a_tiny_configuration("bakis_length_errors", tmp_path)
    rows = [line.split() for line in stdout.splitlines() if line.startswith("  0  ")]
    assert [(row[1], row[2]) for row in rows] == [
        ("clustered", "3"),
        ("clustered", "5"),
        ("cell", "3"),
        ("cell", "5"),
    ]
    for row in rows:
        f1, boundary, short, under5 = (float(row[i]) for i in (3, 5, 6, 7))
        assert 0 < f1 <= 1 and 0 <= boundary <= 1 and 0 <= short <= 1 and 0 <= under5 <= 1
    assert "object" in stdout.split("per class")[1]


def test_exact_stretches_make_every_class_run_a_multiple_of_the_chain_length() -> None:
    ablations = _load_example("bakis_length_ablations")
    j = 4
    model = sogm.BakisHMM(n_states=j, class_means=[[0.5] * 3, [0.4] * 3, [0.7] * 3], n_iter=0)
    rng = np.random.default_rng(1)
    x = np.concatenate([np.full((n, 3), m) for n, m in ((23, 0.4), (9, 0.7), (30, 0.5))])
    x = np.clip(x + rng.normal(0, 0.05, x.shape), 0.01, 0.99)
    model.fit(x, [len(x)])
    ablations.exact_stretches(model)
    t = model.transmat_
    np.testing.assert_allclose(t.sum(axis=1), 1.0)
    assert (np.count_nonzero(t[[s for s in range(3 * j) if s % j != j - 1]], axis=1) == 1).all()
    model.n_iter, model.init_params = 3, ""
    model.fit(x, [len(x)])
    pred = model.predict_classes(x)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[-1, pred, -1]) != 0))
    assert len(runs) >= 2  # the three true stretches are not decoded as one class
    assert (runs[:-1] % j == 0).all()  # only the path's end may cut a stretch short
    assert (model.transmat_[t == 0] == 0).all()


def test_forced_exit_removes_the_self_transition_of_every_last_state() -> None:
    ablations = _load_example("bakis_length_ablations")
    model = sogm.BakisHMM(n_states=4, class_means=[[0.5] * 3, [0.4] * 3, [0.7] * 3], n_iter=0)
    x = np.random.default_rng(0).uniform(0.2, 0.8, size=(60, 3))
    model.fit(x, [60])
    before = model.transmat_.copy()
    ablations.force_exit(model)
    t = model.transmat_
    last = [3, 7, 11]
    assert (before[last, last] > 0).all() and (t[last, last] == 0).all()
    np.testing.assert_allclose(t.sum(axis=1), 1.0)
    others = [i for i in range(12) if i not in last]
    np.testing.assert_array_equal(t[others], before[others])
    model.n_iter, model.init_params = 3, ""
    model.fit(x, [60])
    assert (model.transmat_[last, last] == 0).all()  # EM keeps the zero


def test_bakis_length_ablations_run_on_a_small_configuration(tmp_path: Path) -> None:
    stdout = _run_on_a_tiny_configuration("bakis_length_ablations", tmp_path)
    table = {}
    for line in stdout.splitlines()[2:]:
        name, values = line[:20].strip(), line[20:].split()
        table[name] = [float(v) for v in values if v[0].isdigit()]
    variants = _load_example("bakis_length_ablations").VARIANTS
    assert list(table) == [*variants, "nearest mean"]
    for name, values in table.items():
        assert len(values) == (1 if name == "nearest mean" else 2)
        assert all(0 < v <= 1 for v in values)
