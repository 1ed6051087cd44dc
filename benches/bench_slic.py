"""W-SLIC: sogm.slic against skimage.segmentation.slic on a smooth-but-noisy grid.

sogm runs in subprocesses with RAYON_NUM_THREADS=1 and 2 (scikit-image is single-threaded),
as plain SLIC and with subsampled iterations (`subsample_stride=3`, fast-slic's default).

A 1024 x 1024 x 3 probability grid (smooth fields over a piecewise-constant class
raster, plus noise), 2 000 segments, 10 iterations, connectivity enforced; scikit-image
with convert2lab=False in the same run. Prints times, the ratio, and the quality of each
against the class raster: achievable segmentation accuracy (ASA), undersegmentation error
(Neubert-Protzel) and boundary recall (tolerance 2 cells). The last line is JSON.

fast-slic (uint8 input only, AVX2) joins the run where it is installed; it needs
`pip install wheel cython && pip install --no-build-isolation fast-slic`.

Run: python benches/bench_slic.py [--size 1024] [--segments 2000]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np


def make_grid(size: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:size, :size] / size
    truth = np.zeros((size, size), dtype=np.int64)
    truth[(xx > 0.15) & (xx < 0.85) & (yy > 0.2) & (yy < 0.8)] = 1
    for _ in range(25):
        cy, cx, r = rng.uniform(0.25, 0.75), rng.uniform(0.2, 0.8), rng.uniform(0.01, 0.05)
        truth[(yy - cy) ** 2 + (xx - cx) ** 2 <= r * r] = 2
    levels = np.array([[0.3, 0.8, 0.7], [0.2, 0.2, 0.15], [0.85, 0.6, 0.9]])
    smooth = 0.05 * np.stack([np.sin(6 * xx), np.cos(5 * yy), np.sin(4 * (xx + yy))], -1)
    p = levels[truth] + smooth + rng.normal(0, 0.05, (size, size, 3))
    return np.clip(p, 0.01, 0.99), truth


def best_of(f, repeats: int):
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def fast_slic_run(probs: np.ndarray, segments: int, repeats: int):
    """fast-slic on the probabilities quantised to uint8 (the only input it takes), with
    its default compactness (10 on the 0..255 scale); None when it is not installed."""
    try:
        from fast_slic.avx2 import SlicAvx2 as FastSlic

        name = "fast-slic-avx2"
    except ImportError:
        try:
            from fast_slic import Slic as FastSlic

            name = "fast-slic"
        except ImportError:
            return None
    image = np.ascontiguousarray(np.round(probs * 255).astype(np.uint8))

    def run():
        return FastSlic(num_components=segments, compactness=10).iterate(image, max_iter=10)

    t, labels = best_of(run, repeats)
    return name, np.asarray(labels, dtype=np.int64), t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=1024)
    parser.add_argument("--segments", type=int, default=2000)
    parser.add_argument("--compactness", type=float, default=0.1)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sogm-only", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--stride", type=int, default=1, help=argparse.SUPPRESS)
    args = parser.parse_args()

    from skimage.segmentation import slic as sk_slic

    import sogm

    probs, truth = make_grid(args.size)
    features = np.log(probs / (1 - probs))
    kw = {"n_segments": args.segments, "compactness": args.compactness, "max_num_iter": 10}
    if args.sogm_only:
        t, _ = best_of(
            lambda: sogm.slic(features, subsample_stride=args.stride, **kw), args.repeats
        )
        print(t)
        return
    threads = {}
    for stride in (1, 3):
        for n in (1, 2):
            env = dict(os.environ, RAYON_NUM_THREADS=str(n))
            argv = [sys.executable, __file__, "--sogm-only", "--size", str(args.size)]
            argv += ["--segments", str(args.segments), "--compactness", str(args.compactness)]
            argv += ["--repeats", str(args.repeats), "--stride", str(stride)]
            r = subprocess.run(argv, capture_output=True, text=True, env=env, check=True)
            threads[stride, n] = float(r.stdout.strip().splitlines()[-1])
    t_ours, t_sub = threads[1, 1], threads[3, 1]
    ours = sogm.slic(features, **kw)
    subsampled = sogm.slic(features, subsample_stride=3, **kw)
    t_sk, theirs = best_of(
        lambda: sk_slic(features, convert2lab=False, channel_axis=-1, start_label=0, **kw), 1
    )
    from sogm import metrics

    runs = [("sogm", ours, t_ours), ("sogm stride 3", subsampled, t_sub), ("skimage", theirs, t_sk)]
    fast = fast_slic_run(probs, args.segments, args.repeats)
    if fast is None:
        print(
            "fast-slic is not installed (pip install wheel cython && "
            "pip install --no-build-isolation fast-slic); left out"
        )
    else:
        runs.append(fast)
    rows = {}
    for name, lab, t in runs:
        rows[name] = {
            "seconds": t,
            "segments": int(lab.max() + 1),
            "asa": metrics.achievable_segmentation_accuracy(lab, truth),
            "undersegmentation_error": metrics.undersegmentation_error(lab, truth),
            "boundary_recall": metrics.boundary_recall(lab, truth, tol=2),
        }
    print(f"W-SLIC: {args.size} x {args.size} x 3, {args.segments} segments, 10 iterations")
    print(f"{'':16s}{'time':>10s}{'segments':>10s}{'ASA':>8s}{'UE':>8s}{'BR':>8s}")
    for name, r in rows.items():
        print(
            f"{name:16s}{r['seconds']:>9.3f}s{r['segments']:>10d}{r['asa']:>8.4f}"
            f"{r['undersegmentation_error']:>8.4f}{r['boundary_recall']:>8.4f}"
        )
    ratio, ratio_sub = t_sk / t_ours, t_sk / t_sub
    print(f"sogm is {ratio:.1f}x faster than scikit-image on one thread each")
    print(f"sogm with subsample_stride=3: {ratio_sub:.1f}x on one thread")
    print(
        f"sogm with 2 threads: {threads[1, 2]:.3f}s ({t_sk / threads[1, 2]:.1f}x); "
        f"stride 3 {threads[3, 2]:.3f}s ({t_sk / threads[3, 2]:.1f}x)"
    )
    if fast is not None:
        print(
            f"{fast[0]} (uint8 input, its own compactness scale) takes {fast[2]:.3f}s: "
            f"sogm needs {t_ours / fast[2]:.1f}x its time on one thread"
        )
    print(
        json.dumps(
            {
                "workload": "W-SLIC",
                "ratio_1_thread": ratio,
                "ratio_1_thread_stride_3": ratio_sub,
                "sogm_2_threads_seconds": threads[1, 2],
                "sogm_stride_3_2_threads_seconds": threads[3, 2],
                **rows,
            }
        )
    )


if __name__ == "__main__":
    main()
