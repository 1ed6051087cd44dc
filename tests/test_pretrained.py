"""The shipped pretrained model, path decoding with it, and the ``sogm decode`` command."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import sogm
from sogm import experiment
from sogm.cli import main


def test_the_table_top_model_loads_and_decodes_class_like_observations() -> None:
    model = sogm.pretrained("table-top")
    assert model.classes_ == ["ground", "table", "object"]
    assert model.n_states == 10 and model.means_.shape[-1] == 3
    # Runs that look like the classes' training data (never-observed floor, free table,
    # an object high in anomaly and obstacle) decode to those classes, in order.
    x = np.concatenate(
        [
            np.full((30, 3), 0.5),
            np.tile([0.3, 0.25, 0.2], (40, 1)),
            np.tile([0.75, 0.3, 0.9], (20, 1)),
            np.tile([0.3, 0.25, 0.2], (40, 1)),
        ]
    )
    truth = np.repeat([0, 1, 2, 1], [30, 40, 20, 40])
    classes = model.predict_classes(x)
    assert (classes == truth).mean() > 0.9
    proba = model.predict_class_proba(x)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-9)


def test_the_shipped_model_is_what_the_documented_recipe_makes(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("SOGM_CACHE", str(tmp_path / "cache"))
    shipped = sogm.pretrained("table-top")
    made = experiment.pretrain(experiment.load_config())
    for name in ("startprob_", "transmat_", "means_", "covars_", "weights_"):
        np.testing.assert_allclose(getattr(made, name), getattr(shipped, name), rtol=1e-6)


def test_unknown_models_are_refused() -> None:
    with pytest.raises(sogm.InvalidArgumentError, match="table-top"):
        sogm.pretrained("kitchen")
    from sogm.pretrained import available

    assert available() == ["table-top"]


@pytest.fixture(scope="module")
def mapped(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("decode")
    assert main(["simulate", "--seed", "4", "--out", str(out)]) == 0
    return out


def test_decoding_a_path_across_a_simulated_table(mapped: Path) -> None:
    grid = sogm.SemanticGrid.load(mapped / "grid.npz")
    truth = np.load(mapped / "truth.npy")
    x0, y0 = grid.origin
    w, h = grid.width * grid.resolution, grid.height * grid.resolution
    path = [[x0 + 0.02, y0 + h / 2], [x0 + w - 0.02, y0 + h / 2 + 0.1]]
    result = sogm.path.decode(grid, path)
    t = len(result["classes"])
    assert result["cells"].shape == (t, 2) and result["observations"].shape == (t, 3)
    assert result["proba"].shape == (t, 3) and result["distance"].shape == (t,)
    assert result["class_names"] == ["ground", "table", "object"]
    y = sogm.path.true_classes(truth, result["cells"])
    # The path starts and ends on the floor and crosses the table.
    assert y[0] == 0 and y[-1] == 0 and (y == 1).any()
    assert (result["classes"] == y).mean() > 0.7
    cell = sogm.path.decode(grid, path, source="cell")
    np.testing.assert_array_equal(cell["cells"], result["cells"])
    with pytest.raises(sogm.InvalidArgumentError, match="source"):
        sogm.path.decode(grid, path, source="lidar")


def test_the_decode_command_writes_every_step(mapped: Path, capsys) -> None:
    grid = sogm.SemanticGrid.load(mapped / "grid.npz")
    x0, y0 = grid.origin
    w, h = grid.width * grid.resolution, grid.height * grid.resolution
    points = [[x0 + 0.05, y0 + 0.3 * h], [x0 + w - 0.05, y0 + 0.6 * h]]
    path_file = mapped / "path.json"
    path_file.write_text(json.dumps(points))
    out = mapped / "steps.csv"
    assert (
        main(["decode", str(mapped / "grid.npz"), "--path-file", str(path_file), "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "steps over" in printed and "ground" in printed
    rows = list(csv.DictReader(open(out)))
    expected = sogm.path.decode(grid, points)
    assert len(rows) == len(expected["classes"])
    assert [r["class"] for r in rows] == [expected["class_names"][c] for c in expected["classes"]]
    assert [int(rows[0]["ix"]), int(rows[0]["iy"])] == list(expected["cells"][0])
    text = ";".join(f"{x},{y}" for x, y in points)
    picture = mapped / "decoded.png"
    argv = ["decode", str(mapped / "grid.npz"), f"--path={text}", "--source", "cell"]
    assert main([*argv, "--plot", str(picture)]) == 0
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and picture.stat().st_size > 5000


def test_the_decode_command_reports_bad_paths(mapped: Path, capsys) -> None:
    grid = str(mapped / "grid.npz")
    assert main(["decode", grid, "--path", "50,50;60,60"]) == 2
    assert "outside the map" in capsys.readouterr().err
    assert main(["decode", grid, "--path", "1,"]) == 2
    assert "path" in capsys.readouterr().err
    assert main(["decode", grid]) == 2
    assert "--path" in capsys.readouterr().err
