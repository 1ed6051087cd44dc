"""Draws the pictures of the README into docs/ from a small simulated demo.

Run: python examples/make_figures.py [--out docs]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

import sogm
from sogm import plot
from sogm.cli import _demo_scans


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)

    # A grid from the demo's scans of a round obstacle, all three layers written.
    grid = sogm.SemanticGrid(200, 200, 0.01)
    for origin, ends, hits in _demo_scans(12, rng):
        grid.integrate_scan(origin, ends, hits, {"obstacle": (-0.4, 0.85)})
        grid.integrate_scan(origin, ends[::7], hits[::7], {"corner": (-0.1, 0.6)})
        grid.integrate_scan(origin, ends[::3], hits[::3], {"anomaly": (-0.2, 0.4)})
    fig = plot.grid_layers(grid)["figure"]
    fig.savefig(args.out / "grid_layers.png", dpi=80)

    logits = sogm._core.transform(grid.probabilities(), "logit", 1e-6)
    labels = sogm.slic(logits, n_segments=150, compactness=0.5, mask=grid.observed)
    out = plot.supercell_boundaries(grid, labels, "obstacle")
    out["ax"].set_title("supercells over the obstacle layer")
    out["ax"].figure.savefig(args.out / "supercells.png", dpi=80)

    # A path decoded by a Bakis HMM: observations while approaching an object.
    truth = np.repeat([1, 2, 1], [40, 25, 35])
    levels = np.array([[0.3, 0.8, 0.7], [0.2, 0.2, 0.15], [0.85, 0.6, 0.9]])
    obs = np.clip(levels[truth] + rng.normal(0, 0.07, (100, 3)), 0.01, 0.99)
    model = sogm.BakisHMM(
        n_states=5,
        class_means={"ground": levels[0], "table": levels[1], "object": levels[2]},
        random_state=0,
    ).fit(np.tile(obs, (5, 1)), [100] * 5)
    post = model.predict_class_proba(obs)
    prof = plot.path_profile(obs, post, distance=np.linspace(0, 1.0, 100))
    prof["figure"].savefig(args.out / "path_profile.png", dpi=80)

    path = np.column_stack([np.linspace(0.6, 1.8, 100), np.full(100, 1.0)])
    decoded = model.predict_classes(obs)
    tr = plot.trajectory(grid, path, truth, decoded, layer="obstacle")
    tr["ax"].figure.savefig(args.out / "trajectory.png", dpi=80)

    # A simulated scene from above, with the robot's coverage path over it.
    scene = sogm.sim.Scene.random(seed=1)
    _, _, info = sogm.sim.simulate_mapping(
        scene, resolution=0.02, max_duration=60.0, return_info=True
    )
    sc = plot.scene(scene, info["poses"])
    sc["ax"].set_title("Scene.random(seed=1), 60 s of coverage")
    sc["ax"].figure.savefig(args.out / "scene.png", dpi=80)
    plt.close("all")
    for name in ("grid_layers", "supercells", "path_profile", "trajectory", "scene"):
        print(args.out / f"{name}.png")


if __name__ == "__main__":
    main()
