"""sogm.plot renders what it says, on small grids, to PNG."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.patches import Circle

import sogm
from sogm import plot


@pytest.fixture
def mapped() -> sogm.SemanticGrid:
    g = sogm.SemanticGrid(40, 30, 0.05, origin=(-1.0, 0.5))
    rng = np.random.default_rng(0)
    g.integrate_scan(
        (0.0, 1.2),
        rng.uniform([-1, 0.5], [1, 2], (80, 2)),
        rng.random(80) < 0.6,
        {"obstacle": (-0.4, 0.85), "corner": (-0.2, 0.5)},
    )
    return g


def test_grid_layer_in_world_coordinates_with_colour_bar(mapped, tmp_path: Path) -> None:
    out = plot.grid_layer(mapped, "obstacle")
    ax = out["ax"]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    assert ax.get_title() == "obstacle"
    assert out["image"].get_extent() == pytest.approx([-1.0, 1.0, 0.5, 2.0])
    assert out["colorbar"] is not None and out["colorbar"].ax.get_ylabel() == "probability"
    ax.figure.savefig(tmp_path / "layer.png")
    assert (tmp_path / "layer.png").stat().st_size > 1000
    plt.close("all")


def test_grid_layers_draws_every_layer(mapped) -> None:
    out = plot.grid_layers(mapped, values="log_odds")
    assert [a.get_title() for a in out["axes"]] == list(mapped.layers)
    assert len(out["images"]) == 3
    plt.close("all")


def test_supercell_boundaries_overlay(mapped) -> None:
    labels = sogm.slic(mapped.log_odds, n_segments=12, compactness=1.0)
    _, ax = plt.subplots()
    out = plot.supercell_boundaries(mapped, labels, "obstacle", ax=ax, color="red")
    assert out["ax"] is ax
    overlay = out["boundaries"].get_array()
    assert overlay.shape == (30, 40, 4) and overlay[..., 3].sum() > 0
    with pytest.raises(sogm.InvalidArgumentError, match="labels"):
        plot.supercell_boundaries(mapped, labels[:5])
    plt.close("all")


def test_trajectory_with_true_and_decoded_classes(mapped) -> None:
    path = np.column_stack([np.linspace(-0.9, 0.9, 20), np.full(20, 1.2)])
    truth = np.repeat([0, 1, 2, 1], 5)
    decoded = np.repeat([0, 1, 1, 1], 5)
    out = plot.trajectory(mapped, path, truth, decoded)
    assert len(out["true"].get_offsets()) == 20 and len(out["decoded"].get_offsets()) == 20
    labels = [t.get_text() for t in out["ax"].get_legend().get_texts()]
    assert labels == ["path", "true class", "decoded class"]
    plt.close("all")
    # A class outside the names, or one class per step too few, is refused before drawing
    # (before, -1 took the palette's last colour and 3 its fourth, with no word said).
    for bad in (truth - 1, truth + 1, truth[:-1]):
        with pytest.raises(sogm.InvalidArgumentError, match="true_classes"):
            plot.trajectory(mapped, path, bad, decoded)
    with pytest.raises(sogm.InvalidArgumentError, match="decoded_classes"):
        plot.trajectory(mapped, path, truth, decoded.astype(float))
    # A bool is no class index, not even inside a list of ints; nor is a ragged list.
    for bad in ([True, *truth[1:].tolist()], [[0], *truth[1:].tolist()], truth.astype(bool)):
        with pytest.raises(sogm.InvalidArgumentError, match="decoded_classes"):
            plot.trajectory(mapped, path, truth, bad)
    assert not plt.get_fignums()


def test_path_profile_and_boxplots() -> None:
    obs = np.linspace(0.1, 0.9, 30)[:, None] * np.ones((1, 3))
    post = np.full((30, 3), 1 / 3)
    out = plot.path_profile(obs, post, distance=np.linspace(0, 0.3, 30))
    assert len(out["layer_lines"]) == 3 and len(out["posterior"]) == 3
    assert out["axes"][1].get_ylabel() == "class posterior"
    box = plot.boxplots(
        {"clustered": [0.6, 0.7, 0.65], "cell-wise": [0.4, 0.5, 0.45]},
        reference_lines={"k-means": 0.58},
    )
    assert [t.get_text() for t in box["ax"].get_xticklabels()] == ["clustered", "cell-wise"]
    assert len(box["lines"]) == 1
    with pytest.raises(sogm.InvalidArgumentError):
        plot.path_profile(obs[:, :2])
    plt.close("all")


def test_a_scene_from_above_draws_every_solid_where_the_truth_has_it(tmp_path: Path) -> None:
    scene = sogm.sim.Scene.random(seed=3, n_objects=8, walls=True)
    _, _, info = sogm.sim.simulate_mapping(
        scene, resolution=0.05, max_duration=5.0, return_info=True
    )
    out = plot.scene(scene, info["poses"])
    assert len(out["objects"]) == scene.n_objects and len(out["legs"]) == 4
    assert out["poses"] is not None and len(out["poses"].get_xdata()) == len(info["poses"])
    # Each object's outline against the ground truth: just inside it is object, just
    # outside it is not.
    for patch in out["objects"]:
        if isinstance(patch, Circle):
            c, r = np.array(patch.center), patch.radius
            a = np.linspace(0, 2 * np.pi, 36, endpoint=False)
            rim = np.column_stack([np.cos(a), np.sin(a)])
            inside, outside = c + 0.97 * r * rim, c + 1.03 * r * rim
        else:
            corners = patch.get_xy()[:4]
            c = corners.mean(axis=0)
            edges = [
                corners[k] + f * (corners[(k + 1) % 4] - corners[k])
                for k in range(4)
                for f in np.linspace(0.1, 0.9, 9)
            ]
            rim = np.array(edges) - c
            inside, outside = c + 0.97 * rim, c + 1.03 * rim
        assert (scene.class_at(inside) == 2).all()
        assert (scene.class_at(outside) != 2).all()
    x, y = out["table"].get_xy()
    t = scene.table
    np.testing.assert_allclose([x, y], np.array(t["center"]) - np.array(t["size"]) / 2)
    out["ax"].figure.savefig(tmp_path / "scene.png")
    assert (tmp_path / "scene.png").stat().st_size > 5000
    plt.close("all")
    with pytest.raises(sogm.ArgumentTypeError, match="scene"):
        plot.scene("a table")  # type: ignore[arg-type]
    with pytest.raises(sogm.InvalidArgumentError, match="poses"):
        plot.scene(scene, np.zeros((4, 5)))


def test_without_matplotlib_every_function_says_how_to_install_it(
    mapped, monkeypatch: pytest.MonkeyPatch
) -> None:
    for module in ("matplotlib", "matplotlib.pyplot", "matplotlib.axes", "matplotlib.colors"):
        monkeypatch.setitem(sys.modules, module, None)  # importing it fails
    scene = sogm.sim.Scene.random(seed=1, n_objects=2)
    path = np.array([[-0.5, 1.0], [0.5, 1.5]])
    calls = [
        lambda: plot.grid_layer(mapped, 0),
        lambda: plot.grid_layers(mapped),
        lambda: plot.supercell_boundaries(mapped, np.zeros((30, 40), int)),
        lambda: plot.trajectory(mapped, path, [0, 1], [0, 2]),
        lambda: plot.scene(scene, path),
        lambda: plot.path_profile(np.full((2, 3), 0.5), axes=[object()]),
        lambda: plot.boxplots({"a": [0.5]}),
    ]
    for call in calls:
        with pytest.raises(ImportError, match=r"pip install 'sogm\[plot\]'"):
            call()
