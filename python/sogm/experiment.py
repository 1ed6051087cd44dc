"""The paper's experiment: path decoding on simulated table-top SOGMs, end to end.

Protocol (one repetition; repetitions differ in every seed):

1. Simulate the training and test scenes and map each with the AMiRo (``sogm.sim``);
   simulated maps are cached by a hash of their configuration.
2. Segment every map into supercells (SLIC on the logits of the layer probabilities,
   never-observed cells masked) and compute their statistics.
3. Draw random straight evaluation paths across each scene and read, for each source
   (``clustered``, ``cell``, ``point_cloud``), the observation of every step, and its true
   class from the ground-truth raster.
4. For every source and Bakis length, train a :class:`~sogm.hmm.BakisHMM` unsupervised
   (Baum-Welch, initialised at the hand-chosen class means with the paper's initial
   variance 0.1) on the training paths and decode the test paths; score with the macro
   F1 over the classes ground, table, object.
5. Baselines on the same test paths: majority class and stratified random (from the
   training classes), k-means started at the class means.

:func:`run` writes ``results.csv`` and ``results.json`` (one row per repetition,
condition and method), ``summary.md`` (median and interquartile range of the macro F1 per
condition beside the paper's figures) and box plots (``sources.png``, ``bakis.png``).
"""

from __future__ import annotations

import copy
import csv
import hashlib
import json
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from . import _core, baselines, metrics
from .errors import InvalidArgumentError
from .hmm import BakisHMM
from .path import observations, true_classes
from .sim import Scene, random_paths
from .supercell import Supercells, slic

__all__ = ["DEFAULT_CONFIG", "PAPER", "QUICK", "load_config", "run", "run_repetition"]

CLASSES = ("ground", "table", "object")

#: The paper's median macro F1 figures, for the summary.
PAPER = {
    "clustered": 0.65,
    "cell": 0.46,
    "point_cloud": 0.61,
    "majority": 0.29,
    "stratified": 0.33,
    "kmeans": 0.58,
    "bakis": {3: 0.50, 5: 0.63, 7: 0.65, 8: 0.65, 9: 0.66, 10: 0.66, 15: 0.63, 20: 0.66, 30: 0.67},
}

#: The full protocol. Every value is documented in ``_COMMENTS``.
DEFAULT_CONFIG: dict[str, Any] = {
    "scenes": {"train": 4, "test": 2, "seed": 0, "n_objects": 6},
    "mapping": {"resolution": 0.01, "max_duration": 120.0},
    "supercells": {"cells_per_supercell": 150, "compactness": 0.3},
    "paths": {"per_scene": 40},
    "hmm": {
        "bakis_lengths": [3, 5, 7, 8, 9, 10, 15, 20, 30],
        "default_length": 10,
        "init_var": 0.1,
        "n_mix": 1,
        "n_iter": 10,
        "class_means": {
            "ground": [0.50, 0.50, 0.50],
            "table": [0.39, 0.40, 0.38],
            "object": [0.62, 0.40, 0.78],
        },
    },
    "sources": ["clustered", "cell", "point_cloud"],
    "repetitions": 5,
}

#: Why each value is what it is (written into the results and the summary).
_COMMENTS = {
    "scenes": "train/test scene counts per repetition; seeds derive from seed and the repetition",
    "mapping": "1 cm grid as in the paper's maps; 120 s covers a table of up to 1.8 m",
    "supercells": "about 150 cells (1.5 dm^2) per supercell; compactness on [0, 1]-rescaled "
    "logits, chosen on training scenes so supercells follow object contours",
    "hmm.class_means": "hand-chosen per layer (anomaly, corner, obstacle) by looking at "
    "training maps (scene seeds below 1000 of repetition 0, never a test scene): the floor "
    "lies below the tilted laser's reach and reads 0.5 (unobserved), table cells are seen "
    "once or twice (about 0.4), objects are high in anomaly (0.6) and obstacle (0.8)",
    "hmm.init_var": "the paper's initial variance 0.1 on the logits",
    "repetitions": "independent repetitions of the whole protocol with other seeds",
}

#: The quick protocol (under a minute on two cores): fewer scenes, paths and lengths.
QUICK: dict[str, Any] = {
    "scenes": {"train": 2, "test": 1},
    "mapping": {"resolution": 0.01, "max_duration": 40.0},
    "paths": {"per_scene": 20},
    "hmm": {"bakis_lengths": [3, 10], "n_iter": 5},
    "repetitions": 2,
}


def _merge(base: dict[str, Any], override: dict[str, Any], where: str = "") -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in override.items():
        if key not in out:
            raise InvalidArgumentError(
                f"config: unknown key {where + key!r}; known keys: {sorted(out)}"
            )
        if isinstance(out[key], dict) and key != "class_means":
            if not isinstance(value, dict):
                raise InvalidArgumentError(f"config: {where + key!r} must be an object")
            out[key] = _merge(out[key], value, f"{where}{key}.")
        else:
            out[key] = value
    return out


def load_config(
    path: str | os.PathLike[str] | None = None, quick: bool = False, seed: int | None = None
) -> dict[str, Any]:
    """The experiment's configuration: the defaults, then ``QUICK`` if asked, then the
    JSON file at ``path`` (only known keys), then ``seed``."""
    config = _merge(DEFAULT_CONFIG, QUICK) if quick else copy.deepcopy(DEFAULT_CONFIG)
    if path is not None:
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise InvalidArgumentError(f"config: cannot read {path}: {exc}") from exc
        try:
            user = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InvalidArgumentError(f"config: {path} is not valid JSON: {exc}") from exc
        if not isinstance(user, dict):
            raise InvalidArgumentError("config: expected a JSON object at the top level")
        config = _merge(config, user)
    if seed is not None:
        config["scenes"]["seed"] = int(seed)
    _validate(config)
    return config


def _validate(c: dict[str, Any]) -> None:
    def positive_int(name: str, v: Any) -> None:
        if not isinstance(v, int) or v < 1:
            raise InvalidArgumentError(f"config: {name} must be an integer >= 1, got {v!r}")

    positive_int("scenes.train", c["scenes"]["train"])
    positive_int("scenes.test", c["scenes"]["test"])
    positive_int("paths.per_scene", c["paths"]["per_scene"])
    positive_int("repetitions", c["repetitions"])
    lengths = c["hmm"]["bakis_lengths"]
    if not lengths or not all(isinstance(j, int) and j >= 1 for j in lengths):
        raise InvalidArgumentError(
            f"config: hmm.bakis_lengths must be integers >= 1, got {lengths!r}"
        )
    unknown = set(c["sources"]) - {"clustered", "cell", "point_cloud"}
    if unknown or not c["sources"]:
        raise InvalidArgumentError(f"config: unknown sources {sorted(unknown)}")
    means = c["hmm"]["class_means"]
    if set(means) != set(CLASSES) or any(len(means[k]) != 3 for k in CLASSES):
        raise InvalidArgumentError(
            f"config: hmm.class_means needs a 3-layer mean for each of {CLASSES}"
        )
    if not all(0 < v < 1 for k in CLASSES for v in means[k]):
        raise InvalidArgumentError("config: hmm.class_means must be probabilities in (0, 1)")


def _cache_dir() -> Path:
    root = os.environ.get("SOGM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sogm"
    )
    return Path(root)


def _mapped(scene: Scene, mapping: dict[str, Any], seed: int) -> tuple[Any, np.ndarray]:
    key = hashlib.sha256(
        (
            scene.to_json() + json.dumps(mapping, sort_keys=True) + str(seed) + _core.__version__
        ).encode()
    ).hexdigest()[:20]
    cache = _cache_dir() / "maps"
    grid_path, truth_path = cache / f"{key}.npz", cache / f"{key}.truth.npy"
    if grid_path.exists() and truth_path.exists():
        try:
            return _core.SemanticGrid.load(grid_path), np.load(truth_path, allow_pickle=False)
        except Exception:
            pass  # a broken cache entry is simply made again
    grid, truth, _ = _core.simulate_mapping(scene, seed=seed, **mapping)
    try:
        cache.mkdir(parents=True, exist_ok=True)
        grid.save(grid_path)
        np.save(truth_path, truth)
    except OSError:
        pass
    return grid, truth


def _scene_paths(
    config: dict[str, Any], scene_seed: int, path_seed: int, sources: Sequence[str]
) -> tuple[dict[str, list[np.ndarray]], list[np.ndarray]]:
    scene = Scene.random(scene_seed, n_objects=int(config["scenes"]["n_objects"]))
    grid, truth = _mapped(scene, config["mapping"], scene_seed)
    probs = grid.probabilities()
    logits = _core.transform(probs, "logit", _core.DEFAULT_EPS)
    observed = grid.observed
    n_segments = max(1, int(observed.sum() / config["supercells"]["cells_per_supercell"]))
    labels = slic(
        logits,
        n_segments=n_segments,
        compactness=config["supercells"]["compactness"],
        mask=observed,
    )
    cells = Supercells.from_grid(grid, labels)
    obs: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    classes: list[np.ndarray] = []
    for path in random_paths(scene, int(config["paths"]["per_scene"]), path_seed):
        steps, _ = grid.traverse(path)
        if len(steps) < 2:
            continue
        for s in sources:
            obs[s].append(observations(grid, steps, s, cells))
        classes.append(true_classes(truth, steps))
    return obs, classes


def run_repetition(config: dict[str, Any], repetition: int) -> list[dict[str, Any]]:
    """One repetition of the protocol; a pure function of ``config`` and ``repetition``
    (so local processes and a cluster give identical rows)."""
    base = int(config["scenes"]["seed"]) * 100_000 + repetition * 1000
    sources = list(config["sources"])
    n_train, n_test = int(config["scenes"]["train"]), int(config["scenes"]["test"])
    train_obs: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    test_obs: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    train_cls: list[np.ndarray] = []
    test_cls: list[np.ndarray] = []
    for i in range(n_train + n_test):
        obs, cls = _scene_paths(config, base + i, base + 500 + i, sources)
        target_obs, target_cls = (train_obs, train_cls) if i < n_train else (test_obs, test_cls)
        for s in sources:
            target_obs[s].extend(obs[s])
        target_cls.extend(cls)
    y_train = np.concatenate(train_cls)
    y_test = np.concatenate(test_cls)
    hmm_cfg = config["hmm"]
    means = hmm_cfg["class_means"]
    rows: list[dict[str, Any]] = []

    def row(method: str, source: str, length: int | None, pred: np.ndarray) -> None:
        rows.append(
            {
                "repetition": repetition,
                "method": method,
                "source": source,
                "bakis_length": length,
                "macro_f1": metrics.macro_f1(y_test, pred, len(CLASSES)),
            }
        )

    default = int(hmm_cfg["default_length"])
    for source in sources:
        x_train = np.concatenate(train_obs[source])
        x_test = np.concatenate(test_obs[source])
        lengths_train = [len(o) for o in train_obs[source]]
        lengths_test = [len(o) for o in test_obs[source]]
        todo = hmm_cfg["bakis_lengths"] if source == "clustered" else [default]
        for j in todo:
            model = BakisHMM(
                classes=CLASSES,
                n_states=int(j),
                n_mix=int(hmm_cfg["n_mix"]),
                class_means=means,
                init_var=float(hmm_cfg["init_var"]),
                n_iter=int(hmm_cfg["n_iter"]),
                random_state=repetition,
            )
            model.fit(x_train, lengths_train)
            row("hmm", source, int(j), model.predict_classes(x_test, lengths_test))
    x_test = np.concatenate(test_obs[sources[0]])
    class_means = np.array([means[k] for k in CLASSES])
    row("majority", sources[0], None, baselines.majority(y_train, 3, len(y_test)))
    row("stratified", sources[0], None, baselines.stratified(y_train, 3, len(y_test), base))
    row("kmeans", sources[0], None, baselines.kmeans(x_test, class_means))
    return rows


def _summary(rows: list[dict[str, Any]], config: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    def stats(values: list[float]) -> tuple[float, float, float]:
        a = np.asarray(values)
        return float(np.median(a)), float(np.percentile(a, 25)), float(np.percentile(a, 75))

    default = int(config["hmm"]["default_length"])
    conditions: dict[str, list[float]] = {}
    for r in rows:
        if r["method"] == "hmm" and r["bakis_length"] == default:
            conditions.setdefault(r["source"], []).append(r["macro_f1"])
        elif r["method"] != "hmm":
            conditions.setdefault(r["method"], []).append(r["macro_f1"])
    lengths: dict[int, list[float]] = {}
    for r in rows:
        if r["method"] == "hmm" and r["source"] == config["sources"][0]:
            lengths.setdefault(int(r["bakis_length"]), []).append(r["macro_f1"])
    lines = [
        "# Path decoding: macro F1 (median [interquartile range])",
        "",
        f"{config['repetitions']} repetitions; {config['scenes']['train']} training and "
        f"{config['scenes']['test']} test scenes each; Bakis length {default} where not "
        "varied.",
        "",
        "| condition | sogm | paper |",
        "|---|---|---|",
    ]
    summary: dict[str, Any] = {"conditions": {}, "bakis_lengths": {}}
    for name, values in conditions.items():
        med, q1, q3 = stats(values)
        summary["conditions"][name] = {"median": med, "q1": q1, "q3": q3}
        paper = PAPER.get(name, "")
        lines.append(f"| {name} | {med:.2f} [{q1:.2f}, {q3:.2f}] | {paper} |")
    lines += [
        "",
        f"Bakis lengths ({config['sources'][0]} input):",
        "",
        "| J | sogm | paper |",
        "|---|---|---|",
    ]
    bakis_paper: dict[int, float] = PAPER["bakis"]  # type: ignore[assignment]
    for j in sorted(lengths):
        med, q1, q3 = stats(lengths[j])
        summary["bakis_lengths"][j] = {"median": med, "q1": q1, "q3": q3}
        lines.append(f"| {j} | {med:.2f} [{q1:.2f}, {q3:.2f}] | {bakis_paper.get(j, '')} |")
    lines += ["", "Why the configuration is what it is:", ""]
    lines += [f"- `{k}`: {v}" for k, v in _COMMENTS.items()]
    return "\n".join(lines) + "\n", summary


def _plots(rows: list[dict[str, Any]], config: dict[str, Any], out: Path) -> list[Path]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from .plot import boxplots
    except ImportError:  # pragma: no cover - the plot extra is optional
        return []
    default = int(config["hmm"]["default_length"])
    by_source = {
        s: [
            r["macro_f1"]
            for r in rows
            if r["method"] == "hmm" and r["source"] == s and r["bakis_length"] == default
        ]
        for s in config["sources"]
    }
    refs = {
        m: float(np.median([r["macro_f1"] for r in rows if r["method"] == m]))
        for m in ("kmeans", "stratified", "majority")
    }
    written = []
    fig, ax = plt.subplots(figsize=(6, 4))
    boxplots(by_source, reference_lines=refs, ax=ax)
    ax.set_title(f"data sources (Bakis length {default})")
    fig.tight_layout()
    fig.savefig(out / "sources.png", dpi=90)
    written.append(out / "sources.png")
    by_length = {
        str(j): [
            r["macro_f1"]
            for r in rows
            if r["method"] == "hmm"
            and r["source"] == config["sources"][0]
            and r["bakis_length"] == j
        ]
        for j in config["hmm"]["bakis_lengths"]
    }
    fig, ax = plt.subplots(figsize=(7, 4))
    boxplots(by_length, reference_lines=refs, ax=ax)
    ax.set_xlabel("Bakis length J")
    ax.set_title(f"Bakis lengths ({config['sources'][0]} input)")
    fig.tight_layout()
    fig.savefig(out / "bakis.png", dpi=90)
    written.append(out / "bakis.png")
    plt.close("all")
    return written


def run(
    config: dict[str, Any],
    out: str | os.PathLike[str],
    jobs: int = 1,
    progress: bool | Callable[[int, int], Any] = True,
) -> dict[str, Any]:
    """Runs every repetition (in ``jobs`` processes) and writes the results to ``out``.

    Returns
    -------
    dict
        ``rows`` (the raw scores), ``summary`` (medians and quartiles), ``files`` written,
        ``seconds``.
    """
    _validate(config)
    if not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgumentError(f"jobs: expected an integer >= 1, got {jobs!r}")
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    n = int(config["repetitions"])
    report: Callable[[int, int], Any] | None
    if progress is True:

        def report(done: int, total: int) -> None:
            print(f"\rreproduce: repetition {done}/{total}", end="", file=sys.stderr)
            if done == total:
                print(file=sys.stderr)
    else:
        report = progress or None
    rows: list[dict[str, Any]] = []
    if jobs == 1:
        for r in range(n):
            rows.extend(run_repetition(config, r))
            if report:
                report(r + 1, n)
    else:
        # Spawned, not forked: a forked child would inherit a half-initialised thread
        # pool of the Rust core and could hang.
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = [pool.submit(run_repetition, config, r) for r in range(n)]
            for done, f in enumerate(futures, 1):
                rows.extend(f.result())
                if report:
                    report(done, n)
    rows.sort(key=lambda r: (r["repetition"], r["method"], r["source"], r["bakis_length"] or 0))
    text, summary = _summary(rows, config)
    files = [out_dir / "results.csv", out_dir / "results.json", out_dir / "summary.md"]
    with open(files[0], "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    files[1].write_text(json.dumps({"config": config, "rows": rows, "summary": summary}, indent=1))
    files[2].write_text(text)
    files += _plots(rows, config, out_dir)
    return {
        "rows": rows,
        "summary": summary,
        "files": files,
        "seconds": time.perf_counter() - start,
    }
