"""W-GRID: laser scans integrated into a 2000 x 2000 x 3 grid of 1 cm cells.

Each scan has 683 beams over +-120 degrees (a Hokuyo URG-04LX), ranges up to 5 m (80 %
hits, the rest max-range), from a random pose; all three layers are written. Prints the
distinct cell updates per second (each cell once per scan, OctoMap's rule), the log-odds
value updates per second (cells x layers), the traversal steps per second, and, measured
in the same run for scale, the machine's memory copy bandwidth and the ceiling it sets
(the cache lines a scan touches, read and written back at that bandwidth). The last line
is JSON.

Run: python benches/bench_grid.py [--scans 200]
"""

from __future__ import annotations

import os

# The workload runs on one thread: numpy's BLAS thread pool (which it does not use) would
# otherwise keep a thread polling on the other core, competing for the memory it reads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import platform
import time

import numpy as np

import sogm


def memory_copy_bandwidth(nbytes: int = 1 << 29, repeats: int = 5) -> float:
    """Bytes moved per second (read + write) by numpy copying a large buffer."""
    src = np.ones(nbytes // 8)
    dst = np.empty_like(src)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t)
    return 2 * nbytes / best


def cache_lines_per_scan(
    scans: list[tuple[np.ndarray, np.ndarray, np.ndarray]], models: dict[str, object]
) -> tuple[float, float]:
    """Mean cells and mean 64-byte cache lines a scan touches in one of the grid's two
    arrays (log-odds ``float32`` and update counts ``uint32``, 3 values a cell in each),
    each scan into an empty grid."""
    cells = lines = 0
    for origin, ends, hits in scans:
        grid = sogm.SemanticGrid(2000, 2000, 0.01)
        grid.integrate_scan(origin, ends, hits, models)
        touched = np.flatnonzero(grid.observed.ravel())
        cells += len(touched)
        lines += len(np.unique(touched * 3 // 16))  # 16 four-byte values a line
    return cells / len(scans), lines / len(scans)


def make_scans(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    scans = []
    angles = np.linspace(-np.radians(120), np.radians(120), 683)
    for _ in range(n):
        origin = rng.uniform(2.0, 18.0, size=2)
        heading = rng.uniform(-np.pi, np.pi)
        ranges = rng.uniform(0.5, 5.0, size=683)
        hits = rng.random(683) < 0.8
        ranges[~hits] = 5.0
        a = heading + angles
        ends = origin + ranges[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1)
        scans.append((origin, ends, hits))
    return scans


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scans", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    grid = sogm.SemanticGrid(2000, 2000, 0.01)
    model = sogm.InverseSensorModel.from_probabilities(0.4, 0.7)
    models = {name: model for name in grid.layers}
    scans = make_scans(args.scans, args.seed)
    grid.integrate_scan(*scans[0], models)  # warm-up (allocates the scan marks)

    cells = 0
    start = time.perf_counter()
    for origin, ends, hits in scans:
        u = grid.integrate_scan(origin, ends, hits, models)
        cells += u["passed_cells"] + u["hit_cells"]
    elapsed = time.perf_counter() - start
    # Traversal steps: every cell every beam walks, duplicates included (a 4-connected
    # walk takes |dix| + |diy| + 1 cells).
    steps = 0
    for origin, ends, _ in scans:
        moves = np.abs(np.floor(ends / 0.01) - np.floor(origin / 0.01)).sum(axis=1)
        steps += int(np.sum(moves + 1))
    bandwidth = memory_copy_bandwidth()
    n_layers = len(grid.layers)
    # The bandwidth ceiling: every touched line of both arrays read once and written
    # back once, streamed at the copy bandwidth (which counts read + write bytes).
    scan_cells, scan_lines = cache_lines_per_scan(scans[:20], models)
    scan_bytes = scan_lines * 64 * 2 * 2
    ceiling = bandwidth / scan_bytes * scan_cells
    result = {
        "workload": "W-GRID",
        "scans": args.scans,
        "seconds": elapsed,
        "scans_per_second": args.scans / elapsed,
        "cell_updates_per_second": cells / elapsed,
        "value_updates_per_second": cells * n_layers / elapsed,
        "traversal_steps_per_second": steps / elapsed,
        "memory_copy_bytes_per_second": bandwidth,
        "cache_lines_per_scan": scan_lines,
        "cells_per_cache_line": scan_cells / scan_lines,
        "bandwidth_ceiling_cell_updates_per_second": ceiling,
        "threads": 1,
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
    }
    print(f"W-GRID: {args.scans} scans of 683 beams (<= 5 m) into 2000 x 2000 x 3 at 1 cm")
    print(f"  {result['scans_per_second']:.0f} scans/s on one thread")
    print(f"  {cells / elapsed / 1e6:.1f} M distinct cell updates/s (all 3 layers each)")
    print(f"  {cells * n_layers / elapsed / 1e6:.1f} M log-odds value updates/s (cells x layers)")
    print(f"  {steps / elapsed / 1e6:.1f} M traversal steps/s (duplicates included)")
    print(f"  memory copy bandwidth (numpy, same run): {bandwidth / 1e9:.1f} GB/s")
    print(
        f"  a scan touches {scan_lines:.0f} cache lines of each array"
        f" ({scan_cells / scan_lines:.1f} cells a line): {scan_bytes / 1e6:.1f} MB moved,"
        f" a ceiling of {ceiling / 1e6:.0f} M cell updates/s at that bandwidth"
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
