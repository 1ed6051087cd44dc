"""W-SIM: rays cast per second, and simulated seconds per wall second of a mapping run.

Ray casting is timed by the Rust example ``ray_throughput`` (laser scans on a scene with
20 objects, one thread); the mapping run (60 simulated seconds at 10 Hz: 600 laser scans
of 683 beams and 600 camera frames, integrated into a 1 cm grid) through ``sogm.sim``.
The last line is JSON.

Run: python benches/bench_sim.py
"""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import sogm

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    r = subprocess.run(
        ["cargo", "run", "-q", "--release", "-p", "sogm-sim", "--example", "ray_throughput"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    rays = json.loads(r.stdout.strip().splitlines()[-1])
    print(r.stdout.strip().splitlines()[0])
    scene = sogm.sim.Scene.random(0, n_objects=20, table_size=(1.8, 2.2), clearance=0.1)
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        grid, _truth, info = sogm._core.simulate_mapping(scene, resolution=0.01, max_duration=60.0)
        best = min(best, time.perf_counter() - t)
    sim_s = info["duration"]
    print(
        f"mapping run: {sim_s:.1f} simulated s in {best:.3f} s wall = "
        f"{sim_s / best:.0f} simulated s per wall s ({info['rays'] / best / 1e6:.2f} M rays/s "
        f"including map integration), grid {grid.width} x {grid.height} at 1 cm"
    )
    print(
        json.dumps(
            {
                "workload": "W-SIM",
                "rays_per_second": rays["rays_per_second"],
                "mapping_simulated_seconds": sim_s,
                "mapping_wall_seconds": best,
                "simulated_per_wall": sim_s / best,
            }
        )
    )


if __name__ == "__main__":
    main()
