"""The experiment end to end on a tiny configuration, and its configuration checks."""

from __future__ import annotations

import csv
import json
import os
import signal
import sys
import threading
import time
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
    # Per repetition: 2 lengths and the nearest mean on each of 3 sources, 3 baselines.
    assert len(rows) == 2 * (3 * (2 + 1) + 3)
    assert {r["method"] for r in rows} == {
        "hmm",
        "nearest_mean",
        "majority",
        "stratified",
        "kmeans",
    }
    for source in ("clustered", "cell", "point_cloud"):
        lengths = {
            r["bakis_length"] for r in rows if r["source"] == source and r["method"] == "hmm"
        }
        assert lengths == {"3", "5"}
    f1 = np.array([float(r["macro_f1"]) for r in rows])
    assert ((f1 >= 0) & (f1 <= 1)).all()
    assert "confusion" not in rows[0] and "recall_object" in rows[0]
    doc = json.loads((out / "results.json").read_text())
    for r in doc["rows"]:
        # The per-class figures are those of the row's confusion matrix.
        m = np.asarray(r["confusion"], dtype=float)
        assert m.shape == (3, 3)
        steps = [x for x in doc["rows"] if x["repetition"] == r["repetition"]]
        assert m.sum() == np.sum(steps[0]["confusion"])  # the same test steps
        for k, c in enumerate(("ground", "table", "object")):
            tp, true_k, decoded_k = m[k, k], m[k].sum(), m[:, k].sum()
            assert r[f"recall_{c}"] == pytest.approx(tp / true_k if true_k else 0.0)
            assert r[f"precision_{c}"] == pytest.approx(tp / decoded_k if decoded_k else 0.0)
            denominator = true_k + decoded_k
            assert r[f"f1_{c}"] == pytest.approx(2 * tp / denominator if denominator else 0.0)
        assert r["macro_f1"] == pytest.approx(
            np.mean([r[f"f1_{c}"] for c in ("ground", "table", "object")])
        )
    assert doc["config"]["hmm"]["bakis_lengths"] == [3, 5]
    assert set(doc["summary"]["conditions"]) == {
        "clustered",
        "cell",
        "point_cloud",
        "nearest_mean (clustered)",
        "nearest_mean (cell)",
        "nearest_mean (point_cloud)",
        "majority",
        "stratified",
        "kmeans",
    }
    assert set(doc["summary"]["bakis_lengths"]) == {"clustered", "cell", "point_cloud"}
    assert set(doc["summary"]["bakis_lengths"]["cell"]) == {"3", "5"}
    summary = (out / "summary.md").read_text()
    assert "| J | clustered | cell | point_cloud | paper |" in summary
    assert "| condition | ground | table | object |" in summary
    assert "| clustered | ground | table | object |" in summary  # its confusion matrix
    total = np.sum(doc["summary"]["confusion"]["clustered"])
    assert total == sum(np.sum(r["confusion"]) for r in doc["rows"] if r["method"] == "majority")
    assert set(doc["summary"]["per_class_f1"]["kmeans"]) == {"ground", "table", "object"}
    assert "| clustered |" in summary and "0.65" in summary  # beside the paper's figure
    assert result["rows"] == doc["rows"]


def test_without_matplotlib_the_run_says_it_drew_no_box_plots(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    monkeypatch.setenv("SOGM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib fails
    path = tmp_path / "one.json"
    path.write_text(json.dumps({**TINY, "repetitions": 1}))
    assert main(["reproduce", "--config", str(path), "--out", str(tmp_path / "out")]) == 0
    captured = capsys.readouterr()
    assert f"note: {experiment.PLOTS_SKIPPED}" in captured.err
    assert "pip install 'sogm[plot]'" in captured.err
    assert "png" not in captured.out.splitlines()[-1]  # the "wrote ..." line
    written = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert written == ["results.csv", "results.json", "summary.md"]
    with pytest.warns(UserWarning, match="need matplotlib"):
        result = experiment.run(
            experiment.load_config(path), tmp_path / "again", jobs=1, progress=False
        )
    assert all(f.suffix != ".png" for f in result["files"])


def test_runs_are_deterministic_and_the_same_in_processes(
    tiny_config: dict, tmp_path: Path
) -> None:
    a = experiment.run(tiny_config, tmp_path / "a", jobs=1, progress=False)["rows"]
    b = experiment.run(tiny_config, tmp_path / "b", jobs=2, progress=False)["rows"]
    assert a == b


SMALL_MAP = {"resolution": 0.05, "max_duration": 2.0}


@pytest.fixture
def cached_map(tmp_path: Path, monkeypatch) -> tuple[sogm.sim.Scene, Path, object, np.ndarray]:
    """A small map made through an empty cache: its scene, the cache's folder of maps,
    the grid and its ground truth."""
    monkeypatch.setenv("SOGM_CACHE", str(tmp_path / "cache"))
    scene = sogm.sim.Scene.random(seed=2, n_objects=2)
    grid, truth = experiment._mapped(scene, SMALL_MAP, 5)
    return scene, tmp_path / "cache" / "maps", grid, truth


def test_ctrl_c_stops_a_run_in_worker_processes_without_waiting_for_the_rest(
    tmp_path: Path, monkeypatch
) -> None:
    # 200 repetitions of two maps each take 10 to 30 s on two workers; SIGINT comes after
    # half a second. The run must stop there, not wait for every repetition on its way out.
    monkeypatch.setenv("SOGM_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "many.json"
    path.write_text(json.dumps({**TINY, "repetitions": 200}))
    config = experiment.load_config(path)
    timer = threading.Timer(0.5, os.kill, args=(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            experiment.run(config, tmp_path / "out", jobs=2, progress=False)
    finally:
        timer.cancel()
    made = len(list((tmp_path / "cache" / "maps").glob("*.truth.npy")))
    assert made < 200, f"{made} of 400 maps made: the run went on"
    assert not (tmp_path / "out" / "results.csv").exists()


def test_the_map_cache_serves_a_map_only_to_the_simulator_revision_that_made_it(
    cached_map, monkeypatch
) -> None:
    scene, maps, grid, truth = cached_map
    entries = sorted(maps.iterdir())
    assert len(entries) == 2  # the grid and its ground truth
    again, again_truth = experiment._mapped(scene, SMALL_MAP, 5)
    assert again == grid and (again_truth == truth).all()
    assert sorted(maps.iterdir()) == entries  # served, not made
    monkeypatch.setattr(experiment._core, "SIMULATOR_REVISION", sogm.sim.SIMULATOR_REVISION + 1)
    experiment._mapped(scene, SMALL_MAP, 5)
    assert len(list(maps.iterdir())) == 4  # made again


def test_a_broken_cache_entry_is_made_again_and_no_partial_file_is_left(cached_map) -> None:
    scene, maps, grid, truth = cached_map
    (entry,) = maps.glob("*.truth.npy")
    (stored,) = maps.glob("*.npz")
    stored.write_bytes(stored.read_bytes()[:100])  # a grid cut short, as by a crash
    again, again_truth = experiment._mapped(scene, SMALL_MAP, 5)
    assert again == grid and (again_truth == truth).all()
    assert sogm.SemanticGrid.load(stored) == grid  # made again, whole
    assert sorted(p.name for p in maps.iterdir()) == sorted([entry.name, stored.name])


def test_a_dask_cluster_gives_the_rows_of_a_local_run(tiny_config: dict, tmp_path: Path) -> None:
    import distributed

    local = experiment.run(tiny_config, tmp_path / "local", jobs=1, progress=False)["rows"]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        seen: list[tuple[int, int]] = []
        by_address = experiment.run(
            tiny_config,
            tmp_path / "dask",
            scheduler=cluster.scheduler_address,
            progress=lambda done, total: seen.append((done, total)),
        )
        assert by_address["rows"] == local
        assert seen[-1] == (2, 2)
        with distributed.Client(cluster) as client:
            by_client = experiment.run(
                tiny_config, tmp_path / "client", scheduler=client, progress=False
            )
            assert by_client["rows"] == local
            assert client.status == "running"  # a caller's client is left open
        config_file = tmp_path / "tiny-cli.json"
        config_file.write_text(json.dumps(TINY))
        out = tmp_path / "cli"
        argv = ["reproduce", "--config", str(config_file), "--out", str(out)]
        assert main([*argv, "--scheduler", cluster.scheduler_address]) == 0
        rows = json.loads((out / "results.json").read_text())["rows"]
        assert rows == local


def test_ctrl_c_cancels_the_runs_tasks_on_a_dask_cluster(tmp_path: Path, monkeypatch) -> None:
    import distributed

    monkeypatch.setenv("SOGM_CACHE", str(tmp_path / "cache"))  # before the workers start
    path = tmp_path / "many.json"
    path.write_text(json.dumps({**TINY, "repetitions": 200}))
    config = experiment.load_config(path)

    def ctrl_c_after_the_first(done: int, total: int) -> None:
        if done == 1:
            os.kill(os.getpid(), signal.SIGINT)

    def tasks_left(client: distributed.Client) -> int:
        return client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))

    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        with pytest.raises(KeyboardInterrupt):
            experiment.run(
                config, tmp_path / "out", scheduler=client, progress=ctrl_c_after_the_first
            )
        # The caller's client stays open, and its cluster drops the other repetitions
        # instead of running all 200 of them.
        deadline = time.monotonic() + 30
        while tasks_left(client) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert tasks_left(client) == 0
        made = len(list((tmp_path / "cache" / "maps").glob("*.truth.npy")))
    assert made < 40, f"{made} of 400 maps made: the cluster went on"
    assert not (tmp_path / "out" / "results.csv").exists()


def test_a_split_variance_splits_the_supercells_behind_the_clustered_source(
    tiny_config: dict,
) -> None:
    config = {**tiny_config, "sources": ["clustered", "cell"]}
    plain = experiment.repetition_paths(config, 0)
    config["supercells"] = {**config["supercells"], "split_variance": 0.05}
    split = experiment.repetition_paths(config, 0)
    # The same paths and cells; the clustered observations come from smaller supercells
    # that follow the cells more closely, so they take more distinct values.
    assert [len(o) for o in plain[1]["cell"]] == [len(o) for o in split[1]["cell"]]
    for a, b in zip(plain[1]["cell"], split[1]["cell"]):
        np.testing.assert_array_equal(a, b)
    distinct = [
        len(np.unique(np.concatenate(obs[1]["clustered"]), axis=0)) for obs in (plain, split)
    ]
    assert distinct[1] > distinct[0]


def test_a_bad_scheduler_is_refused(tiny_config: dict, tmp_path: Path) -> None:
    with pytest.raises(sogm.InvalidArgumentError, match="scheduler"):
        experiment.run(tiny_config, tmp_path / "x", scheduler=8786, progress=False)


def test_the_commented_config_reads_back(tmp_path: Path, capsys) -> None:
    config = experiment.load_config(quick=True, seed=3)
    doc = experiment.config_document(config)
    assert "_comment" in doc["mapping"]["texture"] and "_comment_params" in doc["hmm"]
    path = tmp_path / "doc.json"
    path.write_text(json.dumps(doc))
    assert experiment.load_config(path) == config
    assert main(["reproduce", "--quick", "--seed", "3", "--print-config"]) == 0
    assert json.loads(capsys.readouterr().out) == doc


def test_a_toml_config_overrides_the_defaults_like_json(tmp_path: Path) -> None:
    toml = tmp_path / "small.toml"
    toml.write_text(
        """# a hand-written configuration: TOML tables for the sections
repetitions = 3
sources = ["clustered", "cell"]

[scenes]
train = 2   # scenes to train on
test = 1

[hmm]
bakis_lengths = [3, 10]
class_means = { ground = [0.5, 0.5, 0.5], table = [0.4, 0.4, 0.4], object = [0.6, 0.4, 0.8] }

[mapping.texture]
fraction = 0.05
"""
    )
    as_json = tmp_path / "small.json"
    as_json.write_text(
        json.dumps(
            {
                "repetitions": 3,
                "sources": ["clustered", "cell"],
                "scenes": {"train": 2, "test": 1},
                "hmm": {
                    "bakis_lengths": [3, 10],
                    "class_means": {
                        "ground": [0.5, 0.5, 0.5],
                        "table": [0.4, 0.4, 0.4],
                        "object": [0.6, 0.4, 0.8],
                    },
                },
                "mapping": {"texture": {"fraction": 0.05}},
            }
        )
    )
    config = experiment.load_config(toml, seed=4)
    assert config == experiment.load_config(as_json, seed=4)
    assert config["scenes"]["train"] == 2 and config["scenes"]["seed"] == 4
    assert config["mapping"]["texture"]["patch_size"] == 0.04  # the rest keeps its default
    toml.write_text("[scenes]\ntrian = 2\n")
    with pytest.raises(sogm.InvalidArgumentError, match="trian"):
        experiment.load_config(toml)
    toml.write_text("[scenes\ntrain = 2\n")
    with pytest.raises(sogm.InvalidArgumentError, match="TOML"):
        experiment.load_config(toml)


def test_bad_configurations_are_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    for doc, match in (
        ({"scenes": {"trian": 2}}, "trian"),
        ({"repetitions": 0}, "repetitions"),
        ({"hmm": {"bakis_lengths": []}}, "bakis_lengths"),
        ({"sources": ["lidar"]}, "lidar"),
        ({"hmm": {"class_means": {"ground": [0.1, 0.1, 0.1]}}}, "class_means"),
        ({"mapping": {"texture": {"fraction": 1.5}}}, "texture.fraction"),
        ({"mapping": {"texture": {"colour": 1}}}, "colour"),
        ({"mapping": {"resolution": 0}}, "resolution"),
        ({"scenes": {"seed": -1}}, "scenes.seed"),
        ({"scenes": {"n_objects": "six"}}, "n_objects"),
        ({"mapping": {"beams": 0.5}}, "beams"),
        ({"mapping": {"camera_calibration_error": [0.01]}}, "camera_calibration_error"),
        ({"mapping": {"max_duration": float("nan")}}, "max_duration"),
        ({"supercells": {"compactness": 0}}, "compactness"),
        ({"supercells": {"split_variance": 0}}, "split_variance"),
        ({"supercells": {"split_variance": "high"}}, "split_variance"),
        ({"hmm": {"tie": "chain"}}, "tie"),
        ({"hmm": {"params": "stx"}}, "params"),
        ({"hmm": {"n_mix": True}}, "n_mix"),
        ({"sources": ["cell", "cell"]}, "sources"),
    ):
        bad.write_text(json.dumps(doc))
        with pytest.raises(sogm.InvalidArgumentError, match=match):
            experiment.load_config(bad)
    bad.write_text("{not json")
    with pytest.raises(sogm.InvalidArgumentError, match="JSON"):
        experiment.load_config(bad)
    # A file the operating system refuses raises its own OSError, naming the file.
    with pytest.raises(FileNotFoundError) as missing:
        experiment.load_config(tmp_path / "missing.json")
    assert missing.value.filename == str(tmp_path / "missing.json")
    with pytest.raises(sogm.InvalidArgumentError, match="path"):
        experiment.load_config("")


def test_the_cli_has_help_for_every_command(capsys) -> None:
    for command in ("reproduce", "simulate", "segment", "decode", "demo"):
        with pytest.raises(SystemExit) as info:
            main([command, "--help"])
        assert info.value.code == 0
        assert len(capsys.readouterr().out) > 200


def test_simulate_and_segment_commands(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    argv = ["simulate", "--seed", "2", "--resolution", "0.03", "--out", str(out), "--plot"]
    assert main(argv) == 0
    grid = sogm.SemanticGrid.load(out / "grid.npz")
    truth = np.load(out / "truth.npy")
    assert truth.shape == (grid.height, grid.width)
    scene = sogm.sim.Scene.from_file(out / "scene.json")
    assert scene == sogm.sim.Scene.random(2)
    poses = np.load(out / "poses.npy")
    assert poses.shape[1] == 3 and (scene.class_at(poses[:, :2]) == 1).all()
    for picture in ("scene.png", "layers.png"):
        assert (out / picture).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["segment", str(out / "grid.npz"), "--cells-per-supercell", "30"]) == 0
    labels = np.load(out / "labels.npy")
    assert labels.shape == truth.shape and labels.max() > 5
    argv = ["segment", str(out / "grid.npz"), "--cells-per-supercell", "30"]
    assert main([*argv, "--subsample-stride", "3"]) == 0
    subsampled = np.load(out / "labels.npy")
    np.testing.assert_array_equal(
        subsampled, sogm.Supercells.segment(grid, 30, 0.3, subsample_stride=3).labels
    )
    assert subsampled.max() > 5 and not np.array_equal(subsampled, labels)


def test_simulate_with_texture_and_bad_texture(tmp_path: Path, capsys) -> None:
    plain, textured = tmp_path / "plain", tmp_path / "textured"
    argv = ["simulate", "--seed", "2", "--resolution", "0.02"]
    assert main([*argv, "--out", str(plain)]) == 0
    assert main([*argv, "--texture", "0.3", "--out", str(textured)]) == 0
    a = sogm.SemanticGrid.load(plain / "grid.npz").probabilities()
    b = sogm.SemanticGrid.load(textured / "grid.npz").probabilities()
    table = np.load(plain / "truth.npy") == 1
    # Patches raise the obstacle and anomaly layers on the table.
    assert b[table][:, 0].mean() > a[table][:, 0].mean() + 0.02
    assert b[table][:, 2].mean() > a[table][:, 2].mean() + 0.02
    capsys.readouterr()
    assert main([*argv, "--texture", "2", "--out", str(tmp_path / "bad")]) == 2
    # The parameter out of range by name, and what came (not a dump of every setting).
    said = capsys.readouterr().err
    assert "texture.fraction" in said and "got 2" in said and "patch_size" not in said
    for key, bad in (("patch_size", 0.0), ("anomaly_rate", 1.5), ("range_bias", -0.1)):
        with pytest.raises(sogm.InvalidArgumentError, match=f"texture.{key}: .* got {bad:g}"):
            sogm.sim.simulate_mapping(sogm.sim.Scene.random(1), texture={key: bad})


def test_simulate_stops_at_its_duration(tmp_path: Path, capsys) -> None:
    argv = ["simulate", "--seed", "2", "--resolution", "0.04"]
    assert main([*argv, "--duration", "4", "--out", str(tmp_path / "short")]) == 0
    assert main([*argv, "--duration", "inf", "--out", str(tmp_path / "whole")]) == 0
    short = np.load(tmp_path / "short" / "poses.npy")
    whole = np.load(tmp_path / "whole" / "poses.npy")
    assert len(short) <= 4 * 10 + 1 < len(whole)  # 10 Hz
    np.testing.assert_array_equal(short, whole[: len(short)])
    capsys.readouterr()
    assert main([*argv, "--duration", "-1", "--out", str(tmp_path / "bad")]) == 2
    assert "max_duration" in capsys.readouterr().err


def test_missing_files_are_one_line_errors(tmp_path: Path, capsys) -> None:
    missing = str(tmp_path / "missing.npz")
    for argv in (["segment", missing], ["decode", missing, "--path=0,0;0.1,0.1"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"sogm {argv[0]}: ") and "missing.npz" in err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_repetition_paths_align_observations_with_classes(tiny_config: dict) -> None:
    train, test, train_cls, test_cls = experiment.repetition_paths(tiny_config, 1)
    assert set(train) == set(test) == set(tiny_config["sources"])
    for obs, cls in ((train, train_cls), (test, test_cls)):
        assert len(cls) > 0
        for source in tiny_config["sources"]:
            assert [o.shape for o in obs[source]] == [(len(c), 3) for c in cls]
            x = np.concatenate(obs[source])
            assert ((x >= 0) & (x <= 1)).all()
        assert set(np.unique(np.concatenate(cls))) <= {0, 1, 2}
    # The same seeds give the same paths; another repetition gives other ones.
    again = experiment.repetition_paths(tiny_config, 1)
    assert all(np.array_equal(a, b) for a, b in zip(test_cls, again[3]))
    other = experiment.repetition_paths(tiny_config, 0)[3]
    assert [len(c) for c in other] != [len(c) for c in test_cls]
    with pytest.raises(
        sogm.InvalidArgumentError, match="repetition: expected an integer >= 0, got -1"
    ):
        experiment.repetition_paths(tiny_config, -1)


def test_bakis_model_carries_the_configured_settings(tiny_config: dict) -> None:
    model = experiment.bakis_model(tiny_config, 7, 3)
    hmm = tiny_config["hmm"]
    assert model.n_states == 7 and model.random_state == 3
    assert model.params == hmm["params"] and model.init_var == hmm["init_var"]
    assert model.n_iter == hmm["n_iter"] == 3
    assert not hasattr(model, "transmat_")  # unfitted
