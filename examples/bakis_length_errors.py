"""Where the decoding errors lie, by Bakis length: why J barely matters on our maps.

A Bakis chain of J states with skip-one jumps stays at least ceil((J + 1) / 2) steps in
its class, so J acts as a shortest-stay prior. This script trains the protocol's models
for a few lengths on the training paths of the first repetitions and, on the test paths,
splits the wrong steps by kind:

- ``at boundary``: share of wrong steps in a wrong stretch that touches a true class
  change (a boundary placed a few cells off; no duration prior moves it);
- ``short``: share of wrong steps in wrong stretches of at most 4 steps;
- ``decoded < 5``: share of decoded stretches shorter than 5 steps.

It also prints how many true stretches of each class are shorter than 5 steps: a longer
shortest stay removes those as readily as false ones.

By default it runs on the tuning seed (7), never on the seed the README's figures use.

Run: python examples/bakis_length_errors.py [--repetitions 2] [--lengths 3 10 30]
     [--seed 7] [--config FILE]
"""

from __future__ import annotations

import argparse
import itertools
from collections.abc import Iterator

import numpy as np

from sogm import experiment, metrics


def stretches(a: np.ndarray) -> Iterator[tuple[int, int, int]]:
    """(value, first index, length) of every maximal run of equal values."""
    start = 0
    for value, group in itertools.groupby(a.tolist()):
        n = len(list(group))
        yield int(value), start, n
        start += n


def error_kinds(
    true: list[np.ndarray], decoded: list[np.ndarray]
) -> tuple[int, float, float, float]:
    """Wrong steps, and the shares at a boundary, in short wrong stretches, and of
    decoded stretches under 5 steps."""
    wrong = at_boundary = short = 0
    decoded_lengths: list[int] = []
    for c, p in zip(true, decoded):
        decoded_lengths += [n for _, _, n in stretches(p)]
        change = np.zeros(len(c), bool)
        change[1:] |= c[1:] != c[:-1]
        change[:-1] |= c[1:] != c[:-1]
        for is_wrong, i, n in stretches(p != c):
            if is_wrong:
                wrong += n
                short += n if n <= 4 else 0
                at_boundary += n if change[max(0, i - 1) : i + n + 1].any() else 0
    d = np.asarray(decoded_lengths)
    return wrong, at_boundary / max(wrong, 1), short / max(wrong, 1), float(np.mean(d < 5))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=2)
    parser.add_argument("--lengths", type=int, nargs="+", default=[3, 10, 30])
    parser.add_argument("--seed", type=int, default=7, help="scene seed (7: tuning)")
    parser.add_argument("--config", help="a configuration file (default: the full protocol)")
    parser.add_argument("--sources", nargs="+", default=["clustered", "cell"])
    args = parser.parse_args()

    config = experiment.load_config(args.config)
    config["scenes"]["seed"] = args.seed
    config["sources"] = list(args.sources)
    short_true: dict[str, list[int]] = {c: [0, 0] for c in experiment.CLASSES}
    print("rep  source     J   macro F1  wrong steps  at boundary  short  decoded < 5")
    for rep in range(args.repetitions):
        train, test, _, test_cls = experiment.repetition_paths(config, rep)
        for c in test_cls:
            for value, _, n in stretches(c):
                short_true[experiment.CLASSES[value]][n < 5] += 1
        y = np.concatenate(test_cls)
        for source in args.sources:
            x_train, x_test = np.concatenate(train[source]), np.concatenate(test[source])
            lengths_train = [len(o) for o in train[source]]
            lengths_test = [len(o) for o in test[source]]
            for j in args.lengths:
                model = experiment.bakis_model(config, j, rep)
                model.fit(x_train, lengths_train)
                pred = model.predict_classes(x_test, lengths_test)
                split = np.cumsum(lengths_test)[:-1]
                wrong, boundary, short, under5 = error_kinds(test_cls, np.split(pred, split))
                f1 = metrics.macro_f1(y, pred, len(experiment.CLASSES))
                print(
                    f"{rep:3d}  {source:9s} {j:3d}   {f1:.3f}   {wrong:10d}"
                    f"   {boundary:10.2f}  {short:5.2f}  {under5:11.2f}"
                )
    print("\ntrue stretches shorter than 5 steps, per class (test paths):")
    for name, (long, short_count) in short_true.items():
        total = long + short_count
        print(f"  {name:7s} {short_count:4d} of {total:4d} ({short_count / max(total, 1):.0%})")


if __name__ == "__main__":
    main()
