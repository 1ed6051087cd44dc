"""Properties of the GMM-HMM: EM monotone, structural zeros, determinism, bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

import sogm
from sogm.hmm import NotFittedError


def blocks(rng: np.random.Generator, n: int = 600) -> np.ndarray:
    levels = np.repeat(rng.integers(0, 3, size=n // 30), 30).astype(float)
    return np.column_stack([levels, -levels]) + rng.normal(0, 0.3, size=(n, 2))


def test_em_never_decreases_the_likelihood_and_keeps_structural_zeros(
    rng: np.random.Generator,
) -> None:
    X = blocks(rng)
    model = sogm.GMMHMM(3, n_mix=2, n_iter=30, tol=-np.inf, random_state=1, init_params="mcw")
    model.startprob_ = np.array([0.5, 0.5, 0.0])
    model.transmat_ = np.array([[0.8, 0.2, 0.0], [0.0, 0.8, 0.2], [0.2, 0.0, 0.8]])
    model.fit(X, [200, 250, 150])
    h = np.array(model.monitor_.history)
    assert len(h) == 30 and not model.monitor_.converged
    assert np.all(np.diff(h) >= -1e-9 * np.abs(h[1:]))
    np.testing.assert_array_equal(model.transmat_[[0, 1, 2], [2, 0, 1]], 0.0)
    assert model.startprob_[2] == 0.0
    np.testing.assert_allclose(model.transmat_.sum(axis=1), 1.0)
    assert (model.covars_ >= 1e-3).all()


def test_convergence_monitor_stops_at_tol(rng: np.random.Generator) -> None:
    model = sogm.GMMHMM(2, n_iter=200, tol=1e-3, random_state=0).fit(blocks(rng))
    assert model.monitor_.converged
    assert model.monitor_.iter < 200
    assert model.monitor_.history[-1] - model.monitor_.history[-2] < 1e-3


def test_same_seed_same_model_and_sampling_is_reproducible(rng: np.random.Generator) -> None:
    X = blocks(rng)
    a = sogm.GMMHMM(3, n_mix=2, random_state=4).fit(X)
    b = sogm.GMMHMM(3, n_mix=2, random_state=4).fit(X)
    for attr in ("startprob_", "transmat_", "weights_", "means_", "covars_"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
    x1, s1 = a.sample(50, random_state=3)
    x2, s2 = a.sample(50, random_state=3)
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_array_equal(s1, s2)
    assert x1.shape == (50, 2) and s1.shape == (50,)


FIT_SCRIPT = textwrap.dedent(
    """
    import numpy as np, sogm
    rng = np.random.default_rng(0)
    X = rng.normal(size=(4000, 3)) + np.repeat(rng.integers(0, 4, 200), 20)[:, None]
    m = sogm.GMMHMM(4, n_mix=2, n_iter=5, random_state=0).fit(X, [400] * 10)
    print(repr((m.monitor_.history, m.means_.tolist(), m.transmat_.tolist())))
    # Scoring and decoding many sequences, which also run in parallel.
    lengths = [400, 1, 399, 1200, 2000]
    print(repr((m.score(X, lengths), m.predict(X, lengths).tolist(),
                m.predict_proba(X, lengths).round(12).tolist())))
    # One long sequence: Viterbi evaluates emissions ahead on the other threads.
    for t in (2049, 3073, 12000):
        log_prob, states = m.decode(np.tile(X, (3, 1))[:t])
        print(repr((log_prob, states.tolist())))
    b = sogm.BakisHMM(classes=("a", "b"), n_states=3, transform="identity", n_iter=3).fit(X)
    print(repr((b.predict_classes(X, lengths).tolist(),
                b.predict_class_proba(X, lengths).round(12).tolist())))
    """
)


def test_fit_and_decoding_are_identical_with_one_and_two_threads() -> None:
    out = []
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        r = subprocess.run(
            [sys.executable, "-c", FIT_SCRIPT], capture_output=True, text=True, env=env, check=True
        )
        out.append(r.stdout)
    assert out[0] == out[1]


def test_estimator_contract(rng: np.random.Generator) -> None:
    model = sogm.GMMHMM(3, n_mix=2)
    params = model.get_params()
    assert params["n_components"] == 3 and params["init_params"] == "stmcw"
    assert model.set_params(n_iter=3, tol=0.5) is model and model.n_iter == 3
    with pytest.raises(sogm.InvalidArgumentError, match="unknown parameter"):
        model.set_params(n_states=3)
    X = blocks(rng)
    model.fit(X)
    assert model.n_features == 2
    assert model.aic(X) < model.bic(X)
    log_prob, states = model.decode(X, algorithm="map")
    assert log_prob == pytest.approx(model.score(X))
    np.testing.assert_array_equal(states, model.predict_proba(X).argmax(axis=1))
    assert "GMMHMM(n_components=3" in repr(model)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda m, X: m.fit(X, [100, 100]), "lengths"),
        (lambda m, X: m.fit(X, [600, 0]), "lengths"),
        (lambda m, X: m.fit(X[:0]), "non-empty"),
        (lambda m, X: m.fit(X[:, 0]), "shape"),
        (lambda m, X: m.fit(np.where(X > 2, np.nan, X)), "finite"),
        (lambda m, X: m.fit(X.astype(str)), "real numbers"),
        (lambda m, X: m.fit(X, [600.0]), "integers"),
        (lambda m, X: m.set_params(params="stx").fit(X), "params"),
        (lambda m, X: m.set_params(algorithm="fast").fit(X), "algorithm"),
        (lambda m, X: m.set_params(covariance_type="banana").fit(X), "covariance_type"),
        # A structure whose covariances keep the old shape (nothing re-initialised).
        (
            lambda m, X: m.set_params(covariance_type="tied", init_params="").fit(X),
            r"covars.*\(3, 2, 2\) \(tied\)",
        ),
        (
            lambda m, X: m.set_params(covariance_type="spherical", init_params="").fit(X),
            r"covars.*\(3, 1\) \(spherical\)",
        ),
        (lambda m, X: m.set_params(n_components=0).fit(X), "n_components"),
        (lambda m, X: m.set_params(min_covar=-1.0).fit(X), "min_covar"),
    ],
)
def test_bad_input_raises_clearly_and_leaves_the_model(call, match, rng) -> None:
    X = blocks(rng)
    model = sogm.GMMHMM(3, random_state=0).fit(X)
    before = {a: getattr(model, a).copy() for a in ("startprob_", "transmat_", "means_")}
    with pytest.raises(sogm.SogmError, match=match):
        call(model, X)
    for a, v in before.items():
        np.testing.assert_array_equal(getattr(model, a), v)


def test_rows_not_summing_to_one_and_unfitted_models_are_refused(rng: np.random.Generator) -> None:
    X = blocks(rng)
    with pytest.raises(NotFittedError, match="not fitted"):
        sogm.GMMHMM(3).decode(X)
    model = sogm.GMMHMM(2, random_state=0).fit(X)
    model.transmat_ = np.array([[0.5, 0.4], [0.5, 0.5]])
    with pytest.raises(sogm.InvalidArgumentError, match="row 0"):
        model.score(X)
    model.transmat_ = np.array([[0.5, 0.5], [0.5, 0.5]])
    model.covars_ = -model.covars_
    with pytest.raises(sogm.InvalidArgumentError, match="covars"):
        model.predict(X)
    tied = sogm.GMMHMM(2, covariance_type="tied", random_state=0).fit(X)
    tied.covars_ = tied.covars_.copy()
    tied.covars_[1, 0, 1] += 1.0  # no longer symmetric
    with pytest.raises(sogm.InvalidArgumentError, match="state 1"):
        tied.predict(X)
    spherical = sogm.GMMHMM(2, covariance_type="spherical", random_state=0).fit(X)
    spherical.covars_ = np.array([[1.0], [0.0]])
    with pytest.raises(sogm.InvalidArgumentError, match="variances > 0"):
        spherical.score(X)


def test_verbose_reports_every_iteration_and_fits_the_same_model(
    rng: np.random.Generator, capsys: pytest.CaptureFixture[str]
) -> None:
    X = blocks(rng)
    quiet = sogm.GMMHMM(3, n_mix=2, random_state=0, n_iter=6, tol=-np.inf).fit(X)
    capsys.readouterr()
    loud = sogm.GMMHMM(3, n_mix=2, random_state=0, n_iter=6, tol=-np.inf, verbose=True).fit(X)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 6
    for i, (line, ll) in enumerate(zip(lines, quiet.monitor_.history)):
        it, value, delta = line.split()
        assert int(it) == i + 1 and float(value) == pytest.approx(ll, abs=1e-7)
        assert delta == "+nan" if i == 0 else float(delta) > -1e-6
    assert loud.monitor_.history == quiet.monitor_.history
    for a in ("startprob_", "transmat_", "weights_", "means_", "covars_"):
        np.testing.assert_array_equal(getattr(loud, a), getattr(quiet, a))
    # The same stopping rule as without verbose.
    stop = sogm.GMMHMM(3, random_state=0, n_iter=50, tol=1.0)
    stop_loud = sogm.GMMHMM(3, random_state=0, n_iter=50, tol=1.0, verbose=True)
    stop.fit(X)
    stop_loud.fit(X)
    assert stop_loud.monitor_.history == stop.monitor_.history
    assert stop_loud.monitor_.converged == stop.monitor_.converged is True
    assert len(capsys.readouterr().err.strip().splitlines()) == stop.monitor_.iter


def test_ctrl_c_stops_a_long_fit_and_leaves_the_model_as_it_was(
    rng: np.random.Generator,
) -> None:
    X = blocks(rng)
    model = sogm.GMMHMM(3, n_mix=2, random_state=0, n_iter=5).fit(X)
    before = {a: getattr(model, a).copy() for a in ("startprob_", "transmat_", "means_")}
    history = list(model.monitor_.history)
    # 10^5 iterations that never converge take minutes; SIGINT arrives after 0.2 s.
    model.set_params(n_iter=100_000, tol=-np.inf, random_state=1)
    timer = threading.Timer(0.2, os.kill, args=(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            model.fit(X)
    finally:
        timer.cancel()
    for a, value in before.items():
        np.testing.assert_array_equal(getattr(model, a), value)
    assert model.monitor_.history == history


def test_a_fit_callback_sees_each_iteration_and_its_exception_leaves_the_model(
    rng: np.random.Generator,
) -> None:
    X = blocks(rng)
    fitted = sogm.GMMHMM(3, n_mix=2, random_state=0, n_iter=2).fit(X)
    seen: list[tuple[int, float]] = []
    core = fitted._core_model()
    history, converged = core.fit(
        X, n_iter=7, tol=-np.inf, callback=lambda i, ll: seen.append((i, ll))
    )
    assert seen == list(enumerate(history, start=1)) and len(seen) == 7
    assert converged is False
    # Watching changes nothing: the same fit without a callback.
    quiet = fitted._core_model()
    assert quiet.fit(X, n_iter=7, tol=-np.inf)[0] == history
    np.testing.assert_array_equal(quiet.means, core.means)

    class Enough(Exception):
        pass

    def stop_at_three(i: int, ll: float) -> None:
        if i == 3:
            raise Enough(f"stopped at {i}")

    stopped = fitted._core_model()
    before = (stopped.startprob, stopped.transmat, stopped.means, stopped.covars)
    with pytest.raises(Enough, match="stopped at 3"):
        stopped.fit(X, n_iter=7, tol=-np.inf, callback=stop_at_three)
    for value, was in zip(
        (stopped.startprob, stopped.transmat, stopped.means, stopped.covars), before
    ):
        np.testing.assert_array_equal(value, was)
    with pytest.raises(
        sogm.ArgumentTypeError, match="callback: expected a callable or None, got int"
    ):
        stopped.fit(X, callback=3)
    np.testing.assert_array_equal(stopped.means, before[2])


def test_implementation_is_accepted_as_hmmlearn_spells_it(rng: np.random.Generator) -> None:
    X = blocks(rng)
    log = sogm.GMMHMM(2, random_state=0, implementation="log").fit(X)
    scaling = sogm.GMMHMM(2, random_state=0, implementation="scaling").fit(X)
    np.testing.assert_array_equal(log.means_, scaling.means_)
    with pytest.raises(sogm.InvalidArgumentError, match="implementation"):
        sogm.GMMHMM(2, implementation="fast").fit(X)
    assert sogm.BakisHMM(verbose=True).get_params()["verbose"] is True
    assert sogm.GaussianHMM(implementation="scaling").get_params()["implementation"] == "scaling"


def test_without_a_seed_fits_are_reproducible(rng: np.random.Generator) -> None:
    X = blocks(rng)
    for make in (
        lambda: sogm.GMMHMM(3, n_mix=2, n_iter=3),
        lambda: sogm.BakisHMM(classes=("a", "b"), n_states=3, transform="identity", n_iter=3),
    ):
        a, b = make().fit(X), make().fit(X)
        np.testing.assert_array_equal(a.means_, b.means_)
        np.testing.assert_array_equal(a.transmat_, b.transmat_)
    seeded = sogm.GMMHMM(3, n_mix=2, n_iter=3, random_state=0).fit(X)
    np.testing.assert_array_equal(seeded.means_, sogm.GMMHMM(3, n_mix=2, n_iter=3).fit(X).means_)


@pytest.mark.parametrize("kind", ["diag", "spherical", "full", "tied"])
def test_a_single_observation_fits_without_warnings(kind: str) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = sogm.GMMHMM(2, covariance_type=kind, random_state=0).fit(np.zeros((1, 2)))
    assert np.all(np.isfinite(model.covars_))


@pytest.mark.parametrize("kind", ["spherical", "diag", "full", "tied"])
def test_training_on_timestamps_equals_training_on_their_offsets(kind: str) -> None:
    # EM commutes with translation: a model fitted to features around 1.7e9 (timestamps
    # in seconds) is the model fitted to the same data around 0, moved back. Evaluated
    # and accumulated about zero, such features lost their spread: the score came out
    # +1595 instead of -216 and the covariances thousands off. hmmlearn's fit breaks here
    # (NaN start probabilities), so translation is the oracle.
    rng = np.random.default_rng(3)
    t0 = 1.7e9
    means = np.array([[0.0, 10.0], [4.0, 2.0]])
    X = means[np.repeat([0, 1, 0, 1], 100)] + rng.normal(0.0, 2.0, (400, 2))
    covars = {
        "spherical": np.array([4.0, 1.0]),
        "diag": np.array([[4.0, 9.0], [1.0, 2.0]]),
        "full": np.array([np.diag([4.0, 9.0]), np.diag([1.0, 2.0])]),
        "tied": np.diag([4.0, 9.0]),
    }[kind]
    fitted = []
    for shift in (0.0, t0):
        model = sogm.GaussianHMM(2, covariance_type=kind, init_params="", n_iter=5, tol=-np.inf)
        model.startprob_ = np.array([0.6, 0.4])
        model.transmat_ = np.array([[0.9, 0.1], [0.2, 0.8]])
        model.means_ = means + shift
        model.covars_ = covars
        model.fit(X + shift)
        fitted.append((model, model.score(X + shift), model.predict_proba(X + shift)))
    (near, near_score, near_proba), (far, far_score, far_proba) = fitted
    # Up to the rounding of the data themselves: a double near 1.7e9 is exact to 2.4e-7.
    np.testing.assert_allclose(far.means_ - t0, near.means_, atol=1e-5)
    np.testing.assert_allclose(far._covars_, near._covars_, rtol=1e-6)
    np.testing.assert_allclose(far.transmat_, near.transmat_, atol=1e-6)
    assert far_score == pytest.approx(near_score, rel=1e-8)
    np.testing.assert_allclose(far_proba, near_proba, atol=1e-6)
    assert far.monitor_.history == pytest.approx(near.monitor_.history, rel=1e-8)


@pytest.mark.parametrize("kind", ["diag", "full"])
def test_fitting_means_far_apart_keeps_their_small_spread(kind: str) -> None:
    # Blocks at 0 and 1e6 with a spread of 1e-3: the data's own mean is not far from
    # zero for their spread, so only statistics about each component's mean keep it
    # (sums of x^2 about zero came out at the covariance floor). Every step is certain of
    # its state, so one M-step gives each state its block's mean and two-pass covariance.
    rng = np.random.default_rng(5)
    centres = np.array([[0.0, 0.0], [1e6, -3e5]])
    states = np.repeat([0, 1] * 6, 50)
    noise = rng.normal(0.0, 1e-3, (len(states), 2)) @ np.array([[1.0, 0.5], [0.0, 1.0]])
    X = centres[states] + noise
    model = sogm.GaussianHMM(
        2, covariance_type=kind, init_params="", params="mc", n_iter=1, min_covar=1e-12
    )
    model.startprob_ = np.array([0.5, 0.5])
    model.transmat_ = np.array([[0.9, 0.1], [0.1, 0.9]])
    model.means_ = centres + np.array([[2e-4, -1e-4], [-3e-4, 2e-4]])
    model.covars_ = np.full((2, 2), 1e-6) if kind == "diag" else np.array([np.eye(2) * 1e-6] * 2)
    model.fit(X)
    for s in range(2):
        block = X[states == s]
        np.testing.assert_allclose(model.means_[s], block.mean(axis=0), rtol=0, atol=1e-9)
        want = np.cov(block, rowvar=False, bias=True)
        got = model.covars_[s]
        if kind == "diag":
            want = np.diag(want)
            got = np.diag(got) if got.ndim == 2 else got
        np.testing.assert_allclose(got, want, rtol=1e-6)


@pytest.mark.parametrize("kind", ["diag", "spherical", "full", "tied"])
def test_fitting_the_same_data_in_another_unit_gives_the_same_model(kind: str) -> None:
    # The data times 2^-100 (exact): the initial k-means stopped after its first step
    # when its tolerance was absolute, every move of a centre being below it, so the
    # means started elsewhere (by 1.9 in the data's unit) and tied covariances converged
    # to another model. The tolerance is relative to the data's spread now.
    rng = np.random.default_rng(1)
    X = np.concatenate(
        [rng.normal(0, 1, (200, 2)), rng.normal(3, 0.5, (200, 2)), rng.normal(-2, 2, (200, 2))]
    )
    unit = sogm.GaussianHMM(3, covariance_type=kind, random_state=0, n_iter=5, min_covar=1e-300)
    unit.fit(X)
    for s in (2.0**-100, 2.0**-20, 2.0**40):
        other = sogm.GaussianHMM(
            3, covariance_type=kind, random_state=0, n_iter=5, min_covar=1e-300
        ).fit(X * s)
        np.testing.assert_allclose(other.means_ / s, unit.means_, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(other.covars_ / s**2, unit.covars_, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(other.transmat_, unit.transmat_, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(other.predict(X * s), unit.predict(X))
