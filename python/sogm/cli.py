"""The ``sogm`` command line.

- ``sogm reproduce``: the paper's experiment end to end (``--quick`` in under a minute).
- ``sogm simulate``: map a random (or given) table-top scene with the simulated AMiRo.
- ``sogm segment``: supercells of a saved grid.
- ``sogm decode``: the class of every step of a planned path through a saved grid.
- ``sogm demo``: a small grid from simulated scans of a round obstacle, in every format.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import InvalidArgumentError, InverseSensorModel, SemanticGrid, SogmError, __version__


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
    if args.print_config:
        print(json.dumps(experiment.config_document(config), indent=2))
        return 0
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        result = experiment.run(config, args.out, jobs=args.jobs, scheduler=args.scheduler)
    print((args.out / "summary.md").read_text())
    print(f"wrote {', '.join(str(f) for f in result['files'])} in {result['seconds']:.1f} s")
    for w in said:
        print(f"note: {w.message}", file=sys.stderr)
    return 0


def simulate(args: argparse.Namespace) -> int:
    """``sogm simulate``."""
    from . import sim

    scene = sim.Scene.from_file(args.scene) if args.scene else sim.Scene.random(args.seed)
    if args.plot:
        from . import plot

        plt = plot._plt()  # before the run: without matplotlib, fail at once
        plt.switch_backend("Agg")
    # Before the run too: an output directory that cannot be made fails at once, not
    # after minutes of mapping.
    args.out.mkdir(parents=True, exist_ok=True)
    grid, truth, info = sim.simulate_mapping(
        scene,
        resolution=args.resolution,
        seed=args.seed,
        progress=True,
        texture={"fraction": args.texture},
        max_duration=args.duration,
        return_info=True,
    )
    written = [args.out / n for n in ("grid.npz", "truth.npy", "scene.json", "poses.npy")]
    grid.save(written[0])
    np.save(written[1], truth)
    scene.to_file(written[2])
    np.save(written[3], info["poses"])
    if args.plot:
        drawn = plot.scene(scene, info["poses"])
        drawn["ax"].set_title(f"{scene!r}, {info['duration']:.0f} s of coverage", fontsize=9)
        drawn["ax"].figure.savefig(args.out / "scene.png", dpi=100)
        plot.grid_layers(grid)["figure"].savefig(args.out / "layers.png", dpi=100)
        plt.close("all")
        written += [args.out / "scene.png", args.out / "layers.png"]
    print(f"{scene!r} -> {grid!r}")
    print("wrote " + ", ".join(str(w) for w in written))
    return 0


def segment(args: argparse.Namespace) -> int:
    """``sogm segment``."""
    from . import Supercells

    grid = SemanticGrid.load(args.grid)
    out = args.out if args.out is not None else args.grid.with_name("labels.npy")
    if args.plot:
        from . import plot

        plt = plot._plt()  # before segmenting: without matplotlib, fail at once
        plt.switch_backend("Agg")
    cells = Supercells.segment(
        grid,
        args.cells_per_supercell,
        args.compactness,
        subsample_stride=args.subsample_stride,
    )
    n_slic = cells.n
    if args.split_variance is not None or args.merge_difference is not None:
        cells = cells.refine(
            split_variance=args.split_variance, merge_difference=args.merge_difference
        )
    labels = cells.labels
    np.save(out, labels)
    written = [out]
    if args.plot:
        layer = "obstacle" if "obstacle" in grid.layers else 0
        drawn = plot.supercell_boundaries(grid, labels, layer)
        drawn["ax"].set_title(f"{cells.n} supercells over layer {layer!r}", fontsize=9)
        drawn["ax"].figure.savefig(args.plot, dpi=100)
        plt.close("all")
        written.append(args.plot)
    refined = f" (refined from {n_slic})" if cells.n != n_slic else ""
    # Observed cells cut off from the rest (specks on a floor seen only in passing) keep
    # supercells of their own: counted apart, so that the mean size is the real one.
    whole = cells.size >= 10
    size = float(cells.size[whole].mean()) if whole.any() else 0.0
    unobserved = int((labels < 0).sum())
    print(
        f"{cells.n} supercells{refined}: {int(whole.sum())} of 10 cells or more "
        f"({size:.0f} cells each on average) and {int((~whole).sum())} specks of isolated "
        f"observed cells; {unobserved} unobserved cells in none (label -1)"
    )
    print("wrote " + ", ".join(str(w) for w in written))
    return 0


def _read_path(text: str | None, file: Path | None) -> np.ndarray:
    if (text is None) == (file is None):
        raise InvalidArgumentError("path: give exactly one of --path and --path-file")
    try:
        if file is not None:
            if file.suffix == ".json":
                points = np.asarray(json.loads(file.read_text()), dtype=float)
            else:
                points = np.loadtxt(file, delimiter=",", ndmin=2, dtype=float)
        else:
            assert text is not None
            points = np.array(
                [[float(v) for v in p.split(",")] for p in text.split(";") if p.strip()]
            )
    except (OSError, ValueError, json.JSONDecodeError) as exc:
        raise InvalidArgumentError(f"path: cannot read the points: {exc}") from exc
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise InvalidArgumentError(
            f"path: expected at least two x,y points, got an array of shape {points.shape}"
        )
    return points


def decode(args: argparse.Namespace) -> int:
    """``sogm decode``."""
    from . import BakisHMM, Supercells, path, pretrained

    grid = SemanticGrid.load(args.grid)
    points = _read_path(args.path, args.path_file)
    if args.plot:
        from . import plot

        plt = plot._plt()  # before decoding: without matplotlib, fail at once
        plt.switch_backend("Agg")
    model = BakisHMM.load(args.model) if args.model else pretrained("table-top")
    cells = None  # path.decode segments the grid itself when no labels are given
    if args.source != "cell" and args.labels:
        cells = Supercells.from_grid(grid, np.load(args.labels, allow_pickle=False))
    result = path.decode(grid, points, model, args.source, cells)
    names = result["class_names"]
    classes = result["classes"]
    # Runs of one class along the path: what a planner reads.
    starts = np.flatnonzero(np.r_[True, classes[1:] != classes[:-1]])
    ends = np.r_[starts[1:], len(classes)]
    dist = result["distance"]
    print(f"{len(classes)} steps over {dist[-1]:.2f} m ({args.source} input):")
    for a, b in zip(starts, ends):
        print(f"  {dist[a]:6.2f} m - {dist[b - 1]:6.2f} m  {names[classes[a]]}")
    if args.out:
        header = ["ix", "iy", "x", "y", "distance", "class"] + [f"p_{n}" for n in names]
        with open(args.out, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            for t in range(len(classes)):
                writer.writerow(
                    [*result["cells"][t], *np.round(result["points"][t], 6), round(dist[t], 6)]
                    + [names[classes[t]]]
                    + [round(float(v), 6) for v in result["proba"][t]]
                )
        print(f"wrote {args.out}")
    if args.plot:
        layer = "obstacle" if "obstacle" in grid.layers else 0
        drawn = plot.trajectory(grid, result["points"], None, classes, classes=names, layer=layer)
        drawn["ax"].set_title(f"decoded classes ({args.source} input)", fontsize=9)
        drawn["ax"].figure.savefig(args.plot, dpi=100)
        plt.close("all")
        print(f"wrote {args.plot}")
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
        "the macro F1 for every Bakis length, beside the majority, stratified random, "
        "k-means and nearest-class-mean baselines. "
        "Writes results.csv, results.json, summary.md and box plots into --out.",
    )
    p_rep.add_argument("--quick", action="store_true", help="the quick protocol (< 1 min)")
    p_rep.add_argument(
        "--config", type=Path, help="JSON or TOML (.toml) file overriding the defaults"
    )
    p_rep.add_argument("--out", type=Path, default=Path("results"), help="output directory")
    p_rep.add_argument("--jobs", type=int, default=1, help="worker processes")
    p_rep.add_argument("--seed", type=int, help="base seed of the scenes")
    p_rep.add_argument(
        "--print-config",
        action="store_true",
        help="print the configuration (defaults, --quick, --config and --seed applied) as "
        "commented JSON that --config reads back, and exit",
    )
    p_rep.add_argument(
        "--scheduler",
        help="address of a Dask distributed scheduler (tcp://host:8786) to run the "
        "repetitions on instead of local processes; needs pip install 'sogm[dask]'",
    )
    p_sim = sub.add_parser(
        "simulate",
        help="map a table-top scene with the simulated AMiRo",
        description="Maps a random scene (or --scene FILE) and writes grid.npz (the SOGM), "
        "truth.npy (ground-truth classes), scene.json and poses.npy (the robot's true "
        "poses x, y, yaw at 10 Hz) into --out; with --plot also scene.png and layers.png.",
    )
    p_sim.add_argument("--seed", type=int, default=0, help="scene and sensor seed")
    p_sim.add_argument("--scene", type=Path, help="a scene JSON file instead of a random one")
    p_sim.add_argument("--resolution", type=float, default=0.01, help="metres per cell")
    p_sim.add_argument(
        "--texture",
        type=float,
        default=0.0,
        help="fraction of the table top covered by 4 cm patches the detectors misread "
        "every time (the experiment uses 0.12; default 0)",
    )
    p_sim.add_argument(
        "--duration",
        type=float,
        default=600.0,
        help="longest run in simulated seconds; the coverage path is cut there (the "
        "experiment uses 120; default 600, inf for the whole path)",
    )
    p_sim.add_argument("--out", type=Path, default=Path("sogm-sim"), help="output directory")
    p_sim.add_argument(
        "--plot",
        action="store_true",
        help="also draw scene.png (the scene from above with the robot's path) and "
        "layers.png (every layer of the map); needs matplotlib: pip install 'sogm[plot]'",
    )
    p_seg = sub.add_parser(
        "segment",
        help="supercells of a saved grid",
        description="Segments GRID (an .npz written by sogm) into supercells with SLIC on "
        "the logits of its layers, as the experiment does, and writes their labels, an "
        "(H, W) array of supercell numbers, as labels.npy beside GRID (or --out). "
        "--split-variance and --merge-difference refine them afterwards.",
    )
    p_seg.add_argument("grid", type=Path, help="grid .npz file")
    p_seg.add_argument(
        "--cells-per-supercell",
        type=int,
        default=150,
        help="mean supercell size in cells (default and the experiment's: 150, about "
        "1.5 dm^2 at 1 cm)",
    )
    p_seg.add_argument(
        "--compactness",
        type=float,
        default=0.3,
        help="weight of the distance across the grid against the distance between the "
        "cells' rescaled logits: larger gives rounder supercells, smaller ones that follow "
        "the map's contours (default and the experiment's: 0.3)",
    )
    p_seg.add_argument(
        "--split-variance",
        type=float,
        help="afterwards, split every supercell whose logit variance exceeds this in some "
        "layer in two, repeatedly (the paper's variance-driven clustering; default: no "
        "split)",
    )
    p_seg.add_argument(
        "--merge-difference",
        type=float,
        help="afterwards, merge adjacent supercells whose mean logits differ by less than "
        "this in every layer, closest pairs first (default: no merge)",
    )
    p_seg.add_argument(
        "--out", type=Path, help="labels .npy file (default: labels.npy beside GRID)"
    )
    p_seg.add_argument(
        "--plot",
        type=Path,
        help="a PNG of the supercells' boundaries over the map's obstacle layer; needs "
        "matplotlib: pip install 'sogm[plot]'",
    )
    p_seg.add_argument(
        "--subsample-stride",
        type=int,
        default=1,
        help="subsampled iterations: each but the last assigns and moves the centres by "
        "every N-th row, a rotating set, the last assigns every row (fast-slic's idea; 3 "
        "takes about 55 %% of the time); 1: plain SLIC",
    )
    p_dec = sub.add_parser(
        "decode",
        help="decode the class of every step of a path through a saved grid",
        description="Reads the observation of every cell a planned path (a polyline in "
        "world coordinates) passes through GRID, decodes the classes (ground, table, "
        "object) with a Bakis HMM (the shipped table-top model unless --model) and prints "
        "the runs of one class along the path; --out writes every step as CSV.",
    )
    p_dec.add_argument("grid", type=Path, help="grid .npz file")
    p_dec.add_argument(
        "--path",
        help='world points "x0,y0;x1,y1;..." in metres (write --path=-1,0;1,0 when the '
        "first coordinate is negative)",
    )
    p_dec.add_argument(
        "--path-file", type=Path, help="points as a JSON list of [x, y] or CSV lines x,y"
    )
    p_dec.add_argument("--model", type=Path, help="a BakisHMM .json (default: pretrained)")
    p_dec.add_argument(
        "--source",
        choices=["clustered", "cell", "point_cloud"],
        default="clustered",
        help="observation of a step: its supercell (default), its cell, or the nearest "
        "supercell point",
    )
    p_dec.add_argument(
        "--labels", type=Path, help="supercell labels .npy (default: segment the grid)"
    )
    p_dec.add_argument("--out", type=Path, help="CSV file of the steps")
    p_dec.add_argument(
        "--plot",
        type=Path,
        help="a PNG of the path over the map's obstacle layer, every step ringed in its "
        "decoded class; needs matplotlib: pip install 'sogm[plot]'",
    )
    args = parser.parse_args(argv)
    commands = {
        "demo": lambda: demo(args.out, args.seed),
        "reproduce": lambda: reproduce(args),
        "simulate": lambda: simulate(args),
        "segment": lambda: segment(args),
        "decode": lambda: decode(args),
    }
    if args.command in commands:
        try:
            return commands[args.command]()
        except (SogmError, OSError) as exc:
            # Bad input or a file that cannot be read or written is the user's to fix:
            # the message, not a traceback.
            print(f"sogm {args.command}: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            # Ctrl-C: a word and the shell's code for it (128 + SIGINT), not a traceback.
            print(f"sogm {args.command}: interrupted", file=sys.stderr)
            return 130
    parser.error(f"unknown command {args.command}")  # pragma: no cover
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
