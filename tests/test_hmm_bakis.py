"""BakisHMM: the paper's hierarchical model over path classes."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import sogm
from sogm.hmm import NotFittedError, bakis_transmat

CLASS_MEANS = {"ground": [0.3, 0.8, 0.7], "table": [0.2, 0.2, 0.15], "object": [0.85, 0.6, 0.9]}


def paths(rng: np.random.Generator, n: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    cls = np.repeat(rng.integers(0, 3, n // 25), 25)
    levels = np.array(list(CLASS_MEANS.values()))
    return np.clip(levels[cls] + rng.normal(0, 0.08, (n, 3)), 0, 1), cls


@pytest.fixture
def fitted(rng: np.random.Generator) -> tuple[sogm.BakisHMM, np.ndarray, np.ndarray]:
    X, y = paths(rng)
    model = sogm.BakisHMM(n_states=5, class_means=CLASS_MEANS, random_state=0)
    return model.fit(X, [500, 500]), X, y


def test_bakis_topology_and_its_zeros_survive_training(fitted) -> None:
    model, _, _ = fitted
    structure = bakis_transmat(3, 5, 2, 0.1) > 0
    np.testing.assert_array_equal(model.transmat_ > 0, structure)
    assert model.transmat_.shape == (15, 15)
    # Paths start at the beginning of a stretch: only first states of chains.
    assert set(np.nonzero(model.startprob_)[0]) <= {0, 5, 10}
    np.testing.assert_array_equal(model.state_class_, np.repeat([0, 1, 2], 5))
    # State 0 of a chain: self, next, skip-one.
    assert np.count_nonzero(bakis_transmat(3, 5, 2, 0.1)[0]) == 3


def test_decodes_the_classes_of_synthetic_paths(fitted) -> None:
    model, X, y = fitted
    pred = model.predict_classes(X, [500, 500])
    assert (pred == y).mean() > 0.97
    proba = model.predict_class_proba(X, [500, 500])
    assert proba.shape == (1000, 3)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    map_pred = model.predict_classes(X, [500, 500], algorithm="map")
    assert (map_pred == proba.argmax(axis=1)).all()
    assert model.classes_ == ["ground", "table", "object"]


def test_initialisation_follows_the_class_means_and_init_var(rng) -> None:
    X, _ = paths(rng)
    model = sogm.BakisHMM(n_states=4, class_means=CLASS_MEANS, init_var=0.1, n_iter=0)
    model.fit(X)
    logits = np.log(
        np.array(list(CLASS_MEANS.values())) / (1 - np.array(list(CLASS_MEANS.values())))
    )
    np.testing.assert_allclose(model.means_[:, 0].reshape(3, 4, 3).mean(axis=1), logits, atol=0.1)
    np.testing.assert_array_equal(model.covars_, 0.1)
    # Symmetry broken, reproducibly.
    assert len({tuple(m) for m in model.means_[:4, 0]}) == 4
    again = sogm.BakisHMM(n_states=4, class_means=CLASS_MEANS, n_iter=0, random_state=None).fit(X)
    assert again.means_.shape == model.means_.shape


def test_class_tying_shares_one_mixture_per_class(rng) -> None:
    X, _ = paths(rng)
    model = sogm.BakisHMM(n_states=4, n_mix=2, class_means=CLASS_MEANS, tie="class", random_state=1)
    model.fit(X)
    means = model.means_.reshape(3, 4, 2, 3)
    for c in range(3):
        for s in range(1, 4):
            np.testing.assert_array_equal(means[c, s], means[c, 0])


def test_online_decoder_matches_the_offline_posteriors(fitted) -> None:
    model, X, _ = fitted
    x = X[:80]
    online = model.online()
    for t in range(80):
        online.push(x[t])
        if t in (0, 10, 79):
            offline = model.predict_class_proba(x[: t + 1])
            np.testing.assert_allclose(online.filtered, offline[-1], atol=1e-10)
    assert online.steps == 80
    assert online.filtered_class == model.classes_[int(model.predict_class_proba(x)[-1].argmax())]
    assert online.log_likelihood == pytest.approx(model.score(x), rel=1e-9)
    lagged = model.online(lag=3)
    decisions = [lagged.push(v) for v in x[:20]]
    assert decisions[:3] == [None, None, None]
    step, name, post = decisions[19]
    assert step == 16
    np.testing.assert_allclose(post, model.predict_class_proba(x[:20])[16], atol=1e-10)
    assert name in model.classes_


def test_a_stream_checkpoint_pickles_copies_and_resumes_bit_for_bit(fitted) -> None:
    model, X, _ = fitted
    x = X[:60]
    online = model.online(lag=2)
    for v in x[:25]:
        online.push(v)
    text = online.to_json()
    assert json.loads(text)["format"] == "sogm.online_decoder"
    resumed = sogm.hmm.OnlineDecoder.from_json(text)
    pickled = pickle.loads(pickle.dumps(online))
    branch = copy.deepcopy(online)
    assert (resumed.steps, resumed.lag, resumed.classes_) == (25, 2, model.classes_)
    assert "lag=2" in repr(resumed)
    # A branch explores other data without touching the original.
    branch.push(x[40])
    assert branch.steps == 26 and online.steps == 25
    for v in x[25:]:
        want = online.push(v)
        for other in (resumed, pickled):
            step, name, post = other.push(v)
            assert (step, name) == want[:2]
            np.testing.assert_array_equal(post, want[2])
    for other in (resumed, pickled):
        np.testing.assert_array_equal(other.filtered, online.filtered)
        assert other.log_likelihood == online.log_likelihood
    for broken in (text[:50], text.replace("sogm.online_decoder", "x"), 3):
        with pytest.raises(sogm.InvalidArgumentError, match=r"text|checkpoint"):
            sogm.hmm.OnlineDecoder.from_json(broken)  # type: ignore[arg-type]


def test_save_load_decode_is_identical(fitted, tmp_path: Path) -> None:
    model, X, _ = fitted
    path = tmp_path / "model.json"
    model.save(path)
    text = json.loads(path.read_text())
    assert text["format"] == "sogm.class_hmm" and text["version"] == 1
    back = sogm.BakisHMM.load(path)
    np.testing.assert_array_equal(back.predict_classes(X), model.predict_classes(X))
    assert back.score(X) == model.score(X)  # bit-identical parameters
    for attr in ("startprob_", "transmat_", "weights_", "means_", "covars_"):
        np.testing.assert_array_equal(getattr(back, attr), getattr(model, attr))
    assert back.get_params()["n_states"] == 5 and back.monitor_.history == model.monitor_.history
    for broken in (
        path.read_text().replace('"version": 1', '"version": 2'),
        path.read_text()[:100],
        path.read_text().replace('"n_mix": 1', '"n_mix": 1, "extra": 0'),
        # A header asking for 10^12 states: refused before anything is allocated.
        path.read_text().replace('"n_states": 15', '"n_states": 1000000000000'),
        path.read_text().replace('"n_features": 3', '"n_features": 9223372036854775807'),
    ):
        (tmp_path / "bad.json").write_text(broken)
        with pytest.raises(sogm.FileFormatError):
            sogm.BakisHMM.load(tmp_path / "bad.json")
    with pytest.raises(FileNotFoundError):
        sogm.BakisHMM.load(tmp_path / "missing.json")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"class_means": {"ground": [0.3, 0.8, 0.7], "sky": [0, 0, 0]}}, "unknown"),
        ({"class_means": [[0.3, 0.8, 0.7]]}, "shape"),
        ({"classes": ("a", "a")}, "unique"),
        ({"classes": "ground"}, "sequence"),
        ({"n_states": 0}, "n_states"),
        ({"tie": "layer"}, "tie"),
        ({"transform": "probit"}, "transform"),
        ({"init_var": 0.0}, "init_var"),
        ({"exit_prob": 1.0}, "exit_prob"),
        # numbers are numbers: never parsed from strings, never taken from bools
        ({"n_states": True}, r"^n_states: expected an integer in \[1, 5462\), got True"),
        ({"n_states": 10**6}, r"^n_states: expected an integer in \[1, 5462\), got 1000000"),
        ({"jitter": -1.0}, r"^jitter: expected a finite number >= 0, got -1.0"),
        ({"classes": np.array(3.0)}, r"^classes: expected a sequence of class names"),
        ({"skip": True}, r"^skip: expected an integer >= 0, got True"),
        ({"n_mix": 1.0}, r"^n_mix: expected an integer >= 1, got 1.0"),
        ({"n_iter": "5"}, r"^n_iter: expected an integer >= 0, got '5'"),
        ({"init_var": "0.1"}, r"^init_var: expected a real number, got '0.1'"),
        ({"exit_prob": "0.1"}, r"^exit_prob: expected a real number, got '0.1'"),
        ({"eps": "0.01"}, r"^eps: expected a real number, got '0.01'"),
        ({"tol": None}, r"^tol: expected a real number, got None"),
        ({"min_covar": True}, r"^min_covar: expected a real number, got True"),
        ({"class_means": "x"}, r"^class_means: expected real numbers, got 'x'"),
        ({"class_means": [[0.3, 0.8], [0.1]]}, r"^class_means: expected real numbers"),
        ({"random_state": 1.5}, r"^random_state: expected None or an integer in \[0, 2\*\*64\)"),
    ],
)
def test_bad_hyper_parameters(kwargs, match, rng) -> None:
    X, _ = paths(rng, 200)
    with pytest.raises(sogm.InvalidArgumentError, match=match):
        sogm.BakisHMM(**{"n_states": 3, **kwargs}).fit(X)


def test_bad_observations_and_unfitted_models(fitted) -> None:
    model, X, _ = fitted
    with pytest.raises(NotFittedError):
        sogm.BakisHMM().predict_classes(X)
    with pytest.raises(sogm.InvalidArgumentError, match=r"\[0, 1\]"):
        model.predict_classes(X + 1.0)
    with pytest.raises(sogm.InvalidArgumentError, match=r"\[0, 1\]"):
        model.online().push([0.5, 0.5, 1.5])
    with pytest.raises(sogm.InvalidArgumentError, match=r"^x: expected length 3, got length 2$"):
        model.online().push([0.5, 0.5])
    with pytest.raises(sogm.InvalidArgumentError, match="lengths"):
        model.predict_class_proba(X, [10, 10])
    before = model.means_.copy()
    with pytest.raises(sogm.InvalidArgumentError):
        model.fit(X - 1.0)
    np.testing.assert_array_equal(model.means_, before)


def test_data_impossible_under_the_initial_model_name_where_it_came_from(fitted) -> None:
    model, X, _ = fitted
    before = {a: getattr(model, a).copy() for a in ("startprob_", "transmat_", "means_")}
    # Noise of 1e308 standard deviations throws the initial means so far from the data
    # that no state can have produced them.
    model.set_params(jitter=1e308)
    with pytest.raises(sogm.ImpossibleSequenceError) as refused:
        model.fit(X)
    assert isinstance(refused.value, sogm.InvalidArgumentError)  # and a ValueError
    said = str(refused.value)
    assert said.startswith("X: the observation sequence is impossible under the model")
    assert "the initial model" in said and "jitter" in said and "class_means" in said
    for a, value in before.items():
        np.testing.assert_array_equal(getattr(model, a), value)
    # The same for a hand-set GMMHMM: the message points at its parameters.
    g = sogm.GMMHMM(2, init_params="", params="st")
    g.startprob_, g.transmat_ = np.array([1.0, 0.0]), np.array([[1.0, 0.0], [0.0, 1.0]])
    g.weights_ = np.ones((2, 1))
    g.means_ = np.array([[[1e300, 0.0, 0.0]], [[0.5, 0.5, 0.5]]])
    g.covars_ = np.full((2, 1, 3), 1e-3)
    with pytest.raises(sogm.ImpossibleSequenceError, match="init_params=''") as refused:
        g.fit(X)
    assert "means_ and covars_ as set" in str(refused.value)
    # Scoring them is refused with the same class, without the fit's context.
    with pytest.raises(sogm.ImpossibleSequenceError, match=r"^the observation sequence"):
        g.score(X)


def test_absurd_sizes_are_refused_or_never_allocated(fitted) -> None:
    model, X, _ = fitted
    before = model.transmat_.copy()
    with pytest.raises(sogm.InvalidArgumentError, match="n_samples"):
        model.sample(10**15)
    np.testing.assert_array_equal(model.transmat_, before)
    # A huge lag or iteration limit is a limit, not an allocation up front.
    online = model.online(lag=10**15)
    assert online.push(X[0]) is None
    assert online.filtered.shape == (3,)
    m = sogm.GaussianHMM(n_components=2, n_iter=10**15, tol=1e-1, random_state=0)
    m.fit(np.random.default_rng(0).normal(size=(200, 2)))
    assert m.monitor_.converged


def test_negative_seeds_name_the_argument(fitted) -> None:
    model, X, _ = fitted
    with pytest.raises(sogm.InvalidArgumentError, match=r"^random_state: expected"):
        model.sample(3, random_state=-1)
    with pytest.raises(sogm.InvalidArgumentError, match=r"^random_state: expected"):
        sogm.GaussianHMM(n_components=2, random_state=-1).fit(X)
    with pytest.raises(sogm.InvalidArgumentError, match=r"^lag: expected"):
        model.online(lag=-1)


def test_bakis_transmat_and_model_sizes_refuse_what_they_cannot_build() -> None:
    assert sogm.hmm.bakis_transmat(2, 3, 1, 0.2).shape == (6, 6)
    for args, message in (
        ((0, 3, 1, 0.1), "n_classes: expected an integer >= 1, got 0"),
        ((2, 2.0, 1, 0.1), "n_per_class: expected an integer >= 1, got 2.0"),
        ((2, 3, 0, 0.1), "max_jump: expected an integer >= 1, got 0"),
        ((2, 3, 1, "0.1"), "exit_prob: expected a real number, got '0.1'"),
        ((2, 3, 1, 1.0), "exit_prob: expected 0 <= exit_prob < 1, got 1.0"),
        (
            (3, 10**6, 1, 0.1),
            "n_classes * n_per_class: expected at most 16384 states (an (n, n) matrix of "
            "float64), got 3 * 1000000 = 3000000",
        ),
    ):
        with pytest.raises(sogm.InvalidArgumentError) as info:
            sogm.hmm.bakis_transmat(*args)
        assert str(info.value) == message
    X = np.random.default_rng(0).normal(size=(50, 2))
    with pytest.raises(sogm.InvalidArgumentError, match=r"^n_components: expected an integer in"):
        sogm.GaussianHMM(n_components=sogm.hmm.MAX_STATES + 1).fit(X)
    with pytest.raises(sogm.InvalidArgumentError, match=r"^n_mix: expected at most 4194304"):
        sogm.GMMHMM(n_components=16, n_mix=2**18 + 1).fit(X)
    with pytest.raises(sogm.InvalidArgumentError, match=r"^algorithm: expected one of"):
        sogm.GaussianHMM(n_components=2).fit(X).decode(X, algorithm=np.array(["map"]))
