"""Regenerates the shipped pretrained model ``python/sogm/models/table-top.json``.

Usage: ``python scripts/make_pretrained.py [--out FILE]`` (after ``pip install .``). It
trains :func:`sogm.experiment.pretrain` on the full protocol's default configuration;
simulated maps come from the cache (``$SOGM_CACHE`` or ``~/.cache/sogm``) when present.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sogm import experiment


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = Path(__file__).resolve().parent.parent
    parser.add_argument("--out", type=Path, default=root / "python/sogm/models/table-top.json")
    args = parser.parse_args()
    model = experiment.pretrain(experiment.load_config())
    model.save(args.out)
    print(f"wrote {args.out}: {model.n_states} states per class, classes {model.classes_}")


if __name__ == "__main__":
    main()
