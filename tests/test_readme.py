"""The README's Python examples run as written."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def run_blocks(tmp_path: Path) -> list[dict[str, object]]:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2, "the README has its Python examples"
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        spaces = []
        for block in blocks:
            namespace: dict[str, object] = {}
            exec(compile(block, str(README), "exec"), namespace)
            spaces.append(namespace)
        return spaces
    finally:
        os.chdir(cwd)


def test_readme_python_examples_run(tmp_path: Path) -> None:
    grid_ns, hmm_ns, cells_ns, sim_ns, rays_ns, decode_ns = run_blocks(tmp_path)[:6]
    assert (tmp_path / "map.npz").exists() and (tmp_path / "map.pgm").exists()
    assert grid_ns["window"].shape == (100, 100, 3)  # type: ignore[attr-defined]
    truth = np.asarray(hmm_ns["truth"])
    assert (np.asarray(hmm_ns["classes"]) == truth).mean() > 0.95
    assert (tmp_path / "bakis.json").exists()
    assert hmm_ns["decision"] is None
    assert cells_ns["clustered"].shape == (100, 120, 3)  # type: ignore[attr-defined]
    labels = np.asarray(cells_ns["labels"])
    assert (labels[~cells_ns["grid"].observed] == -1).all()  # type: ignore[attr-defined]
    assert cells_ns["finer"].n >= cells_ns["cells"].n  # type: ignore[attr-defined]
    observed = np.asarray(sim_ns["observed"])
    assert observed.shape == (len(sim_ns["steps"]), 3)  # type: ignore[arg-type]
    assert ((observed >= 0) & (observed <= 1)).all()
    rays = rays_ns["rays"]
    assert rays["point"].shape == (90, 3) and rays["hit"].any()  # type: ignore[index]
    assert set(rays["class"][rays["hit"]].tolist()) <= {0, 1, 2}  # type: ignore[index]
    names = decode_ns["names"]
    assert names[0] == "ground" and "table" in names  # type: ignore[index,operator]
    assert np.asarray(decode_ns["proba"]).shape == (len(names), 3)  # type: ignore[arg-type]


def test_readme_toml_config_is_a_valid_configuration(tmp_path: Path) -> None:
    from sogm import experiment

    blocks = re.findall(r"```toml\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README shows a TOML configuration"
    for i, block in enumerate(blocks):
        path = tmp_path / f"readme{i}.toml"
        path.write_text(block)
        config = experiment.load_config(path)
        assert config != experiment.load_config()  # it changes something
        assert config["hmm"]["class_means"] == experiment.DEFAULT_CONFIG["hmm"]["class_means"]
