"""The ``sogm`` command line.

``sogm demo`` builds a small semantic grid from simulated laser scans of a round obstacle
on a table top and writes it in every format sogm speaks (``.npz``, ROS ``map_server``
PGM + YAML); it prints a summary of the map. Later subcommands (``simulate``, ``segment``,
``decode``, ``reproduce``) arrive with the simulator and experiment.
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
    args = parser.parse_args(argv)
    if args.command == "demo":
        return demo(args.out, args.seed)
    parser.error(f"unknown command {args.command}")  # pragma: no cover
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
