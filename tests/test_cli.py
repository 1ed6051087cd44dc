"""The ``sogm`` command line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import sogm
from sogm.cli import main


def test_demo_writes_a_grid_that_loads_and_shows_the_obstacle(tmp_path: Path, capsys) -> None:
    assert main(["demo", "--out", str(tmp_path), "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "scans of 683 beams" in out
    grid = sogm.SemanticGrid.load(tmp_path / "grid.npz")
    k = grid.layer_index("obstacle")
    # The disc of radius 0.1 m at (1.4, 1.0): its rim is occupied, its surroundings free.
    rim = grid.probabilities_at([[1.4 - 0.095, 1.0], [1.4, 1.0 + 0.095]])[:, k]
    assert (rim > 0.65).all()
    assert grid.probabilities_at([[0.9, 1.0]])[0, k] < 0.35
    assert (tmp_path / "obstacle.pgm").exists() and (tmp_path / "obstacle.yaml").exists()
    back = sogm.SemanticGrid.from_map_server(tmp_path / "obstacle.yaml")
    data, _ = grid.to_occupancy_grid("obstacle")
    assert np.array_equal(
        back.counts[..., k].ravel() > 0, (data >= 65) | ((data >= 0) & (data <= 19))
    )


def test_demo_is_deterministic_for_a_seed(tmp_path: Path) -> None:
    main(["demo", "--out", str(tmp_path / "a"), "--seed", "1"])
    main(["demo", "--out", str(tmp_path / "b"), "--seed", "1"])
    main(["demo", "--out", str(tmp_path / "c"), "--seed", "2"])
    a, b, c = (sogm.SemanticGrid.load(tmp_path / d / "grid.npz") for d in "abc")
    assert a == b
    assert a != c


def test_the_console_script_has_help() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "sogm.cli", "demo", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0
    assert "map_server" in result.stdout


def test_unknown_command_fails() -> None:
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2


def test_ctrl_c_ends_a_command_with_a_word_and_code_130(tmp_path: Path, capsys) -> None:
    # A 4 m table mapped along its whole coverage path takes seconds; SIGINT comes first.
    scene = sogm.sim.Scene.random(5, n_objects=3, table_size=(4.0, 4.0))
    scene.to_file(tmp_path / "scene.json")
    timer = threading.Timer(0.3, os.kill, args=(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        code = main(
            [
                "simulate",
                "--scene",
                str(tmp_path / "scene.json"),
                "--duration",
                "inf",
                "--out",
                str(tmp_path / "out"),
            ]
        )
    finally:
        timer.cancel()
    assert code == 130
    assert capsys.readouterr().err.strip().endswith("sogm simulate: interrupted")
    assert not (tmp_path / "out" / "grid.npz").exists()  # nothing half made is written


def test_simulate_fails_before_mapping_when_its_output_directory_cannot_be_made(
    tmp_path: Path, capsys
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    code = main(["simulate", "--seed", "1", "--duration", "600", "--out", str(blocker / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert "a-file" in err and "mapping" not in err  # refused before the progress bar


def test_segment_writes_where_asked_refines_and_draws(tmp_path: Path, capsys) -> None:
    grid, _ = sogm.sim.simulate_mapping(sogm.sim.Scene.random(2, n_objects=3), resolution=0.03)
    grid.save(tmp_path / "grid.npz")
    argv = ["segment", str(tmp_path / "grid.npz"), "--cells-per-supercell", "30"]
    out = tmp_path / "refined.npy"
    picture = tmp_path / "supercells.png"
    assert main([*argv, "--split-variance", "0.5", "--out", str(out), "--plot", str(picture)]) == 0
    said = capsys.readouterr().out
    # The labels are the library's, segmented and refined with the same settings.
    plain = sogm.Supercells.segment(grid, 30, 0.3)
    refined = plain.refine(split_variance=0.5)
    np.testing.assert_array_equal(np.load(out), refined.labels)
    assert refined.n > plain.n
    assert f"{refined.n} supercells (refined from {plain.n}):" in said
    whole = refined.size >= 10
    assert f"{whole.sum()} of 10 cells or more ({refined.size[whole].mean():.0f} cells" in said
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "labels.npy").exists()  # --out, not the default beside the grid
    # Merging only: fewer supercells than SLIC made.
    assert main([*argv, "--merge-difference", "0.5", "--out", str(out)]) == 0
    merged = np.load(out)
    np.testing.assert_array_equal(merged, plain.refine(merge_difference=0.5).labels)
    assert merged.max() + 1 < plain.n
    # A refinement setting out of range is refused by name, with the usage code 2.
    capsys.readouterr()
    assert main([*argv, "--split-variance", "-1"]) == 2
    assert "split_variance" in capsys.readouterr().err
