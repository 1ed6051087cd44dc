"""The experiment end to end on a tiny configuration, and its configuration checks."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import sogm
from sogm import experiment
from sogm.cli import main

TINY = {
    "scenes": {"train": 1, "test": 1, "n_objects": 3},
    "mapping": {"resolution": 0.02, "max_duration": 20.0},
    "supercells": {"cells_per_supercell": 30},
    "paths": {"per_scene": 10},
    "hmm": {"bakis_lengths": [3, 5], "default_length": 5, "n_iter": 3},
    "repetitions": 2,
}


@pytest.fixture
def tiny_config(tmp_path: Path, monkeypatch) -> dict:
    monkeypatch.setenv("SOGM_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(TINY))
    return experiment.load_config(path)


def test_a_small_run_writes_every_output(tiny_config: dict, tmp_path: Path) -> None:
    result = experiment.run(tiny_config, tmp_path / "out", jobs=1, progress=False)
    out = tmp_path / "out"
    for name in ("results.csv", "results.json", "summary.md", "sources.png", "bakis.png"):
        assert (out / name).exists()
    rows = list(csv.DictReader(open(out / "results.csv")))
    # Per repetition: 2 lengths on clustered, 1 each on cell and point cloud, 3 baselines.
    assert len(rows) == 2 * (2 + 1 + 1 + 3)
    assert {r["method"] for r in rows} == {"hmm", "majority", "stratified", "kmeans"}
    f1 = np.array([float(r["macro_f1"]) for r in rows])
    assert ((f1 >= 0) & (f1 <= 1)).all()
    doc = json.loads((out / "results.json").read_text())
    assert doc["config"]["hmm"]["bakis_lengths"] == [3, 5]
    assert set(doc["summary"]["conditions"]) == {
        "clustered",
        "cell",
        "point_cloud",
        "majority",
        "stratified",
        "kmeans",
    }
    summary = (out / "summary.md").read_text()
    assert "| clustered |" in summary and "0.65" in summary  # beside the paper's figure
    assert result["rows"] == doc["rows"]


def test_runs_are_deterministic_and_the_same_in_processes(
    tiny_config: dict, tmp_path: Path
) -> None:
    a = experiment.run(tiny_config, tmp_path / "a", jobs=1, progress=False)["rows"]
    b = experiment.run(tiny_config, tmp_path / "b", jobs=2, progress=False)["rows"]
    assert a == b


def test_bad_configurations_are_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    for doc, match in (
        ({"scenes": {"trian": 2}}, "trian"),
        ({"repetitions": 0}, "repetitions"),
        ({"hmm": {"bakis_lengths": []}}, "bakis_lengths"),
        ({"sources": ["lidar"]}, "lidar"),
        ({"hmm": {"class_means": {"ground": [0.1, 0.1, 0.1]}}}, "class_means"),
    ):
        bad.write_text(json.dumps(doc))
        with pytest.raises(sogm.InvalidArgumentError, match=match):
            experiment.load_config(bad)
    bad.write_text("{not json")
    with pytest.raises(sogm.InvalidArgumentError, match="JSON"):
        experiment.load_config(bad)
    with pytest.raises(sogm.InvalidArgumentError, match="cannot read"):
        experiment.load_config(tmp_path / "missing.json")


def test_the_cli_has_help_for_every_command(capsys) -> None:
    for command in ("reproduce", "simulate", "segment", "demo"):
        with pytest.raises(SystemExit) as info:
            main([command, "--help"])
        assert info.value.code == 0
        assert len(capsys.readouterr().out) > 200


def test_simulate_and_segment_commands(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    assert main(["simulate", "--seed", "2", "--resolution", "0.03", "--out", str(out)]) == 0
    grid = sogm.SemanticGrid.load(out / "grid.npz")
    truth = np.load(out / "truth.npy")
    assert truth.shape == (grid.height, grid.width)
    assert sogm.sim.Scene.from_file(out / "scene.json") == sogm.sim.Scene.random(2)
    assert main(["segment", str(out / "grid.npz"), "--cells-per-supercell", "30"]) == 0
    labels = np.load(out / "labels.npy")
    assert labels.shape == truth.shape and labels.max() > 5
