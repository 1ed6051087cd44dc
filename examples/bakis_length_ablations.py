"""Does any change of the HMM make short Bakis chains worse on our maps? Ablations by J.

The paper finds J = 3 clearly worst (0.50 against 0.63-0.67); the protocol here scores
every J alike on clustered input. This script retrains the protocol's models for a few
Bakis lengths with one thing changed at a time and prints the mean macro F1 on the test
paths of the first repetitions:

- ``protocol``: the configuration as it is (EM trains start and transition probabilities);
- ``fixed transitions``: EM trains the start probabilities only, so every chain keeps
  its initial Bakis transitions (self, next and skip-one equally likely) and J alone
  sets how long a class lasts;
- ``forced exit``: the last state of every chain has no self-transition, so a chain
  cannot idle in its last state and its stay is set by the J states before it;
- ``exact stretches``: the paper's joint probability read literally, every stretch of one
  class lasting exactly J steps: each state passes to the next one only, and the last
  state of a chain to the first state of any chain (its own included), so J is the
  duration itself instead of a minimum;
- ``anchored emissions``: EM trains the emissions too (``params="stmcw"``, J states of
  their own per class, the capacity the paper's J adds) under a Gaussian prior on the
  means at the hand-chosen class means (weight ``--anchor``, in pseudo-steps), which
  keeps each chain on its class;
- ``nearest mean``: no sequence model at all, every step alone gets the class of the
  nearest hand-chosen mean (:func:`sogm.baselines.nearest_mean`; one figure for all J).

With ``--supercells N`` the maps are segmented into supercells of about N cells instead of
the protocol's 150, and with ``--split-variance V`` every supercell whose logit variance
exceeds V in some layer is split (``supercells.split_variance``). Both leave more
step-to-step noise on clustered input.

By default it runs on the tuning seed (7), never on the seed the README's figures use.

Run: python examples/bakis_length_ablations.py [--repetitions 2] [--lengths 3 8 10 30]
     [--source clustered] [--supercells 150] [--split-variance V] [--anchor 10000]
     [--seed 7] [--config FILE]
"""

from __future__ import annotations

import argparse

import numpy as np

from sogm import BakisHMM, baselines, experiment, metrics

VARIANTS = (
    "protocol",
    "fixed transitions",
    "forced exit",
    "exact stretches",
    "anchored emissions",
)


def force_exit(model: BakisHMM) -> None:
    """Remove the self-transition of every chain's last state (in place), keeping each
    row a distribution; EM keeps the zero."""
    t = model.transmat_.copy()
    j = int(model.n_states)
    for c in range(len(model.classes)):
        last = c * j + j - 1
        t[last, last] = 0.0
        t[last] /= t[last].sum()
    model.transmat_ = t


def exact_stretches(model: BakisHMM) -> None:
    """Make every stretch last exactly ``n_states`` steps (in place): each state passes to
    the next one with probability 1, the last state of a chain to the first state of every
    chain alike, and a path starts in a chain's first state; EM keeps the zeros."""
    j = int(model.n_states)
    n_classes = len(model.classes)
    t = np.zeros((n_classes * j, n_classes * j))
    for c in range(n_classes):
        for s in range(j - 1):
            t[c * j + s, c * j + s + 1] = 1.0
        t[c * j + j - 1, ::j] = 1.0 / n_classes
    start = np.zeros(n_classes * j)
    start[::j] = 1.0 / n_classes
    model.transmat_ = t
    model.startprob_ = start


def variant_model(
    config: dict,
    variant: str,
    j: int,
    repetition: int,
    x: np.ndarray,
    lengths: list[int],
    anchor: float,
) -> BakisHMM:
    """The protocol's model for Bakis length ``j`` with ``variant`` applied, fitted."""
    model = experiment.bakis_model(config, j, repetition)
    if variant == "fixed transitions":
        model.params = "s"
    elif variant == "anchored emissions":
        means = np.array([config["hmm"]["class_means"][k] for k in experiment.CLASSES])
        logits = np.log(means / (1 - means))
        n_mix = int(model.n_mix)
        model.params = "stmcw"
        model.means_prior = np.repeat(logits, j, axis=0)[:, None, :].repeat(n_mix, axis=1)
        model.means_weight = np.full((len(means) * j, n_mix), anchor)
    elif variant in ("forced exit", "exact stretches"):
        n_iter = model.n_iter
        model.n_iter = 0
        model.fit(x, lengths)  # the protocol's initial parameters, no EM step
        if variant == "forced exit":
            force_exit(model)
        else:
            exact_stretches(model)
        model.n_iter = n_iter
        model.init_params = ""  # continue from them
    model.fit(x, lengths)
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=2)
    parser.add_argument("--lengths", type=int, nargs="+", default=[3, 8, 10, 30])
    parser.add_argument("--source", default="clustered", choices=experiment.SOURCES)
    parser.add_argument("--supercells", type=int, help="cells per supercell (default: config)")
    parser.add_argument("--split-variance", type=float, help="split supercells above it")
    parser.add_argument("--anchor", type=float, default=1e4, help="means prior weight")
    parser.add_argument("--seed", type=int, default=7, help="scene seed (7: tuning)")
    parser.add_argument("--config", help="a configuration file (default: the full protocol)")
    args = parser.parse_args()

    config = experiment.load_config(args.config, seed=args.seed)
    config["sources"] = [args.source]
    if args.supercells is not None:
        config["supercells"]["cells_per_supercell"] = args.supercells
    if args.split_variance is not None:
        config["supercells"]["split_variance"] = args.split_variance
    class_means = np.array([config["hmm"]["class_means"][k] for k in experiment.CLASSES])
    scores: dict[str, dict[int, list[float]]] = {v: {j: [] for j in args.lengths} for v in VARIANTS}
    nearest: list[float] = []
    for rep in range(args.repetitions):
        train, test, _, test_cls = experiment.repetition_paths(config, rep)
        y = np.concatenate(test_cls)
        x_train, x_test = np.concatenate(train[args.source]), np.concatenate(test[args.source])
        lengths_train = [len(o) for o in train[args.source]]
        lengths_test = [len(o) for o in test[args.source]]
        nearest.append(metrics.macro_f1(y, baselines.nearest_mean(x_test, class_means), 3))
        for variant in VARIANTS:
            for j in args.lengths:
                model = variant_model(config, variant, j, rep, x_train, lengths_train, args.anchor)
                pred = model.predict_classes(x_test, lengths_test)
                scores[variant][j].append(metrics.macro_f1(y, pred, 3))
    sc = config["supercells"]
    print(
        f"{args.source} input, seed {args.seed}, {args.repetitions} repetitions, "
        f"{sc['cells_per_supercell']} cells per supercell, split variance "
        f"{sc['split_variance']}: mean macro F1"
    )
    print(f"{'':20s}" + "".join(f"  J={j:<5d}" for j in args.lengths))
    for variant in VARIANTS:
        print(
            f"{variant:20s}"
            + "".join(f"  {np.mean(scores[variant][j]):.3f}  " for j in args.lengths)
        )
    print(f"{'nearest mean':20s}  {np.mean(nearest):.3f}  (no sequence model)")


if __name__ == "__main__":
    main()
