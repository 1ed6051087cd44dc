"""The ``sogm`` command line.

- ``sogm reproduce``: the paper's experiment end to end (``--quick`` in under a minute).
- ``sogm simulate``: map a random (or given) table-top scene with the simulated AMiRo.
- ``sogm segment``: supercells of a saved grid.
- ``sogm demo``: a small grid from simulated scans of a round obstacle, in every format.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import InverseSensorModel, SemanticGrid, __version__


def _demo_scans(
    n_poses: int, rng: np.random.Generator
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Scans (origin, endpoints, hits) of a disc of radius 0.1 m at (1.4, 1.0)."""
    centre, radius, max_range = np.array([1.4, 1.0]), 0.1, 0.9
    scans = []
    for k in range(n_poses):
        angle = np.pi * (0.5 + k / max(n_poses - 1, 1))
        origin = centre + 0.6 * np.array([np.cos(angle), np.sin(angle)])
        heading = np.arctan2(*(centre - origin)[::-1])
        beams = heading + np.linspace(-np.radians(120), np.radians(120), 683)
        d = np.stack([np.cos(beams), np.sin(beams)], axis=1)
        o = origin - centre
        b = d @ o
        disc = b**2 - (o @ o - radius**2)
        t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        hit = (t > 0) & (t < max_range)
        r = np.where(hit, t, max_range) + rng.normal(0.0, 0.005, size=t.shape)
        scans.append((origin, origin + r[:, None] * d, hit))
    return scans


def demo(out: Path, seed: int) -> int:
    """Runs the grid demo, writing into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    grid = SemanticGrid(200, 200, 0.01, origin=(0.0, 0.0))
    model = InverseSensorModel.from_probabilities(0.4, 0.7)
    start = time.perf_counter()
    scans = _demo_scans(12, rng)
    for i, (origin, ends, hits) in enumerate(scans, 1):
        grid.integrate_scan(origin, ends, hits, {"obstacle": model})
        print(f"\rintegrating scans: {i}/{len(scans)}", end="", file=sys.stderr)
    print(file=sys.stderr)
    elapsed = time.perf_counter() - start
    p = grid.probabilities()[..., grid.layer_index("obstacle")]
    observed = grid.counts[..., grid.layer_index("obstacle")] > 0
    grid.save(out / "grid.npz")
    grid.save_map_server("obstacle", out / "obstacle.yaml")
    print(f"sogm {__version__}: {grid!r}")
    print(f"  {len(scans)} scans of 683 beams integrated in {elapsed * 1e3:.1f} ms")
    print(f"  obstacle layer: {observed.sum()} of {observed.size} cells observed,")
    print(f"  {(p > 0.65).sum()} occupied (p > 0.65), {(observed & (p < 0.35)).sum()} free")
    print(f"  wrote {out / 'grid.npz'}, {out / 'obstacle.yaml'} and {out / 'obstacle.pgm'}")
    return 0


def reproduce(args: argparse.Namespace) -> int:
    """``sogm reproduce``."""
    from . import experiment

    config = experiment.load_config(args.config, quick=args.quick, seed=args.seed)
    result = experiment.run(config, args.out, jobs=args.jobs)
    print((args.out / "summary.md").read_text())
    print(f"wrote {', '.join(str(f) for f in result['files'])} in {result['seconds']:.1f} s")
    return 0


def simulate(args: argparse.Namespace) -> int:
    """``sogm simulate``."""
    from . import sim

    scene = sim.Scene.from_file(args.scene) if args.scene else sim.Scene.random(args.seed)
    grid, truth = sim.simulate_mapping(
        scene, resolution=args.resolution, seed=args.seed, progress=True
    )
    args.out.mkdir(parents=True, exist_ok=True)
    grid.save(args.out / "grid.npz")
    np.save(args.out / "truth.npy", truth)
    scene.to_file(args.out / "scene.json")
    print(f"{scene!r} -> {grid!r}")
    print(f"wrote {args.out / 'grid.npz'}, {args.out / 'truth.npy'}, {args.out / 'scene.json'}")
    return 0


def segment(args: argparse.Namespace) -> int:
    """``sogm segment``."""
    from . import _core, slic

    grid = SemanticGrid.load(args.grid)
    logits = _core.transform(grid.probabilities(), "logit", _core.DEFAULT_EPS)
    n = max(1, int(grid.observed.sum() / args.cells_per_supercell))
    labels = slic(logits, n_segments=n, compactness=args.compactness, mask=grid.observed)
    out = args.grid.with_name("labels.npy")
    np.save(out, labels)
    print(f"{labels.max() + 1} supercells; wrote {out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sogm`` command."""
    parser = argparse.ArgumentParser(
        prog="sogm", description="Semantic occupancy grid maps and path decoding."
    )
    parser.add_argument("--version", action="version", version=f"sogm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p_demo = sub.add_parser(
        "demo",
        help="build a small grid from simulated scans and save it",
        description="Integrates simulated laser scans of a round obstacle into a 2 m x 2 m "
        "grid at 1 cm, prints a summary and writes grid.npz and a ROS map_server pair.",
    )
    p_demo.add_argument("--out", type=Path, default=Path("sogm-demo"), help="output directory")
    p_demo.add_argument("--seed", type=int, default=0, help="seed of the range noise")
    p_rep = sub.add_parser(
        "reproduce",
        help="run the paper's path-decoding experiment end to end",
        description="Simulates table-top scenes, maps them, segments the maps into "
        "supercells, trains Bakis HMMs unsupervised on paths across the training scenes, "
        "decodes the test paths from the three observation sources and scores them with "
        "the macro F1, beside the majority, stratified random and k-means baselines. "
        "Writes results.csv, results.json, summary.md and box plots into --out.",
    )
    p_rep.add_argument("--quick", action="store_true", help="the quick protocol (< 1 min)")
    p_rep.add_argument("--config", type=Path, help="JSON file overriding the defaults")
    p_rep.add_argument("--out", type=Path, default=Path("results"), help="output directory")
    p_rep.add_argument("--jobs", type=int, default=1, help="worker processes")
    p_rep.add_argument("--seed", type=int, help="base seed of the scenes")
    p_sim = sub.add_parser(
        "simulate",
        help="map a table-top scene with the simulated AMiRo",
        description="Maps a random scene (or --scene FILE) and writes grid.npz (the SOGM), "
        "truth.npy (ground-truth classes) and scene.json into --out.",
    )
    p_sim.add_argument("--seed", type=int, default=0, help="scene and sensor seed")
    p_sim.add_argument("--scene", type=Path, help="a scene JSON file instead of a random one")
    p_sim.add_argument("--resolution", type=float, default=0.01, help="metres per cell")
    p_sim.add_argument("--out", type=Path, default=Path("sogm-sim"), help="output directory")
    p_seg = sub.add_parser(
        "segment",
        help="supercells of a saved grid",
        description="Segments GRID (an .npz written by sogm) into supercells with SLIC on "
        "the logits of its layers and writes labels.npy beside it.",
    )
    p_seg.add_argument("grid", type=Path, help="grid .npz file")
    p_seg.add_argument("--cells-per-supercell", type=int, default=150)
    p_seg.add_argument("--compactness", type=float, default=0.3)
    args = parser.parse_args(argv)
    if args.command == "demo":
        return demo(args.out, args.seed)
    if args.command == "reproduce":
        return reproduce(args)
    if args.command == "simulate":
        return simulate(args)
    if args.command == "segment":
        return segment(args)
    parser.error(f"unknown command {args.command}")  # pragma: no cover
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
