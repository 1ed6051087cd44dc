"""W-HMM: sogm's GMM-HMM against hmmlearn's GMMHMM on the paper's topology.

3 classes x J = 30 Bakis states (self, next, skip-one; the last state of a chain moves to
the first state of another chain) = 90 states, 2 mixture components, diagonal
covariances, 3 features. Decode (Viterbi), score and posteriors (predict_proba) of one
sequence of T = 100 000; fit 10 EM iterations on 20 sequences of 2 000; and sogm's decode
when each chain's states share one mixture (tied emissions, which hmmlearn lacks). hmmlearn runs
with implementation="log" in the same run (one EM iteration of it by default: it takes
several seconds). sogm is timed in subprocesses with RAYON_NUM_THREADS=1 and 2. Prints
the ratios; the last line is JSON.

Run: python benches/bench_hmm.py [--hmmlearn-em-iters 1] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

N_CLASSES, J, N_MIX, N_FEATURES = 3, 30, 2, 3


def bakis_params(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = N_CLASSES * J
    trans = np.zeros((n, n))
    for c in range(N_CLASSES):
        base = c * J
        for s in range(J - 1):
            last = min(s + 2, J - 1)
            trans[base + s, base + s : base + last + 1] = 1.0 / (last - s + 1)
        trans[base + J - 1, base + J - 1] = 0.9
        for o in range(N_CLASSES):
            if o != c:
                trans[base + J - 1, o * J] = 0.1 / (N_CLASSES - 1)
    start = np.zeros(n)
    start[[c * J for c in range(N_CLASSES)]] = 1.0 / N_CLASSES
    class_means = np.array([[-2.0, -1.0, -2.0], [0.0, 1.5, 0.5], [2.0, 0.0, 2.5]])
    means = np.repeat(class_means, J, axis=0)[:, None, :] + rng.normal(
        0, 0.2, (n, N_MIX, N_FEATURES)
    )
    return {
        "startprob_": start,
        "transmat_": trans,
        "weights_": np.full((n, N_MIX), 1.0 / N_MIX),
        "means_": means,
        "covars_": np.full((n, N_MIX, N_FEATURES), 0.5),
    }


def data(seed: int = 1) -> tuple[np.ndarray, np.ndarray, list[int]]:
    rng = np.random.default_rng(seed)
    levels = np.array([[-2.0, -1.0, -2.0], [0.0, 1.5, 0.5], [2.0, 0.0, 2.5]])

    def seq(t: int) -> np.ndarray:
        cls = np.repeat(rng.integers(0, 3, size=t // 50 + 1), 50)[:t]
        return levels[cls] + rng.normal(0, 0.8, size=(t, 3))

    long = seq(100_000)
    train = np.concatenate([seq(2000) for _ in range(20)])
    return long, train, [2000] * 20


def set_params(model, params) -> None:
    for k, v in params.items():
        setattr(model, k, v.copy())


def best_of(f, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def time_sogm(repeats: int) -> dict[str, float]:
    import sogm

    params = bakis_params()
    long, train, lengths = data()
    n = N_CLASSES * J
    model = sogm.GMMHMM(n, n_mix=N_MIX, init_params="", n_iter=10, tol=-np.inf)
    set_params(model, params)
    out = {
        "decode": best_of(lambda: model.decode(long), repeats),
        "score": best_of(lambda: model.score(long), repeats),
        "posteriors": best_of(lambda: model.predict_proba(long), repeats),
    }

    def fit() -> None:
        set_params(model, params)
        model.fit(train, lengths)

    out["fit_10_iter"] = best_of(fit, repeats)
    out["em_iter"] = out["fit_10_iter"] / 10
    # The same topology with every chain's states sharing its first state's mixture (as
    # BakisHMM(tie="class") trains them): each distinct mixture is evaluated once.
    tied = {k: v.copy() for k, v in params.items()}
    for key in ("weights_", "means_", "covars_"):
        for c in range(N_CLASSES):
            tied[key][c * J : (c + 1) * J] = tied[key][c * J]
    set_params(model, tied)
    out["decode_tied"] = best_of(lambda: model.decode(long), repeats)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--hmmlearn-em-iters", type=int, default=1)
    parser.add_argument("--sogm-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.sogm_only:
        print(json.dumps(time_sogm(args.repeats)))
        return

    ours = {}
    for threads in (1, 2):
        env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
        r = subprocess.run(
            [sys.executable, __file__, "--sogm-only", "--repeats", str(args.repeats)],
            capture_output=True,
            text=True,
            env=env,
            check=True,
        )
        ours[threads] = json.loads(r.stdout.strip().splitlines()[-1])

    from hmmlearn import hmm

    params = bakis_params()
    long, train, lengths = data()
    n = N_CLASSES * J
    theirs = hmm.GMMHMM(
        n,
        n_mix=N_MIX,
        covariance_type="diag",
        init_params="",
        implementation="log",
        n_iter=args.hmmlearn_em_iters,
        tol=-np.inf,
    )
    set_params(theirs, params)
    peer = {
        "decode": best_of(lambda: theirs.decode(long), 1),
        "score": best_of(lambda: theirs.score(long), 1),
        "posteriors": best_of(lambda: theirs.predict_proba(long), 1),
    }
    set_params(theirs, params)
    t = time.perf_counter()
    theirs.fit(train, lengths)
    peer["em_iter"] = (time.perf_counter() - t) / args.hmmlearn_em_iters

    one, two = ours[1], ours[2]
    print("W-HMM: 90 states (3 Bakis chains of 30), 2 components, diagonal, 3 features")
    print(
        f"{'':22s}{'hmmlearn (log)':>16s}{'sogm 1 thread':>16s}{'ratio':>9s}{'sogm 2 threads':>16s}"
    )
    rows = [
        ("decode T=100k", "decode"),
        ("score T=100k", "score"),
        ("predict_proba T=100k", "posteriors"),
        ("EM iter 20x2000", "em_iter"),
    ]
    for label, key in rows:
        print(
            f"{label:22s}{peer[key]:>14.3f} s{one[key]:>14.4f} s{peer[key] / one[key]:>8.1f}x"
            f"{two[key]:>14.4f} s"
        )
    print(f"fit speed-up with 2 threads: {one['fit_10_iter'] / two['fit_10_iter']:.2f}x")
    print(
        f"decode with each chain's states sharing one mixture (no hmmlearn equivalent): "
        f"{one['decode_tied']:.4f} s on one thread, {two['decode_tied']:.4f} s on two"
    )
    print(
        json.dumps(
            {
                "workload": "W-HMM",
                "hmmlearn": peer,
                "sogm_1_thread": one,
                "sogm_2_threads": two,
                "ratios_1_thread": {k: peer[k] / one[k] for _, k in rows},
                "fit_speedup_2_threads": one["fit_10_iter"] / two["fit_10_iter"],
            }
        )
    )


if __name__ == "__main__":
    main()
