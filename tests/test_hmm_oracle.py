"""GMMHMM and GaussianHMM against hmmlearn 0.3.3 on random models with structural zeros."""

from __future__ import annotations

import numpy as np
import pytest
from hmmlearn import hmm
from scipy.special import logsumexp

import sogm

LENGTHS = [50, 37, 81]


def random_model(rng: np.random.Generator, n: int, m: int, f: int) -> dict[str, np.ndarray]:
    trans = rng.uniform(0.1, 1.0, size=(n, n))
    trans[rng.random((n, n)) < 0.4] = 0.0  # structural zeros
    np.fill_diagonal(trans, rng.uniform(0.5, 1.0, size=n))
    trans /= trans.sum(axis=1, keepdims=True)
    start = rng.uniform(0.1, 1.0, size=n)
    start[-1] = 0.0
    start /= start.sum()
    weights = rng.uniform(0.2, 1.0, size=(n, m))
    weights /= weights.sum(axis=1, keepdims=True)
    return {
        "startprob_": start,
        "transmat_": trans,
        "weights_": weights,
        "means_": rng.uniform(-3, 3, size=(n, m, f)),
        "covars_": rng.uniform(0.3, 1.5, size=(n, m, f)),
    }


def data(rng: np.random.Generator, f: int) -> np.ndarray:
    return rng.uniform(-4, 4, size=(sum(LENGTHS), f))


def pair(params: dict[str, np.ndarray], **kw: object) -> tuple[sogm.GMMHMM, hmm.GMMHMM]:
    n, m, _ = params["means_"].shape
    ours = sogm.GMMHMM(n, n_mix=m, init_params="", **kw)
    theirs = hmm.GMMHMM(
        n, n_mix=m, covariance_type="diag", init_params="", implementation="log", **kw
    )
    for k, v in params.items():
        setattr(ours, k, v.copy())
        setattr(theirs, k, v.copy())
    return ours, theirs


@pytest.mark.parametrize("seed", range(6))
def test_score_posteriors_and_viterbi_equal_hmmlearn(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = random_model(rng, n=5, m=2, f=3)
    X = data(rng, 3)
    ours, theirs = pair(params)
    assert ours.score(X, LENGTHS) == pytest.approx(theirs.score(X, LENGTHS), rel=1e-9)
    ll, post = ours.score_samples(X, LENGTHS)
    ll_h, post_h = theirs.score_samples(X, LENGTHS)
    assert ll == pytest.approx(ll_h, rel=1e-9)
    np.testing.assert_allclose(post, post_h, atol=1e-8, rtol=0)
    lp, path = ours.decode(X, LENGTHS, algorithm="viterbi")
    lp_h, path_h = theirs.decode(X, LENGTHS, algorithm="viterbi")
    np.testing.assert_array_equal(path, path_h)
    assert lp == pytest.approx(lp_h, rel=1e-9)
    np.testing.assert_array_equal(ours.predict(X, LENGTHS), theirs.predict(X, LENGTHS))
    np.testing.assert_allclose(ours.predict_proba(X, LENGTHS), post_h, atol=1e-8)


def standard_em_covars(
    params: dict[str, np.ndarray], X: np.ndarray, post: np.ndarray
) -> np.ndarray:
    """One standard M-step of the diagonal covariances, centred on the new means."""
    w, mu, var = params["weights_"], params["means_"], params["covars_"]
    # log w_k N(x | mu_k, var_k) per sample, state and component.
    d = X[:, None, None, :] - mu[None]
    comp = np.log(w)[None] - 0.5 * (
        np.log(2 * np.pi * var).sum(-1)[None] + (d**2 / var[None]).sum(-1)
    )
    resp = post[:, :, None] * np.exp(comp - logsumexp(comp, axis=2, keepdims=True))
    r = resp.sum(axis=0)
    new_mu = np.einsum("tsm,tf->smf", resp, X) / r[..., None]
    return (
        np.einsum("tsm,tsmf->smf", resp, (X[:, None, None, :] - new_mu[None]) ** 2) / r[..., None]
    )


@pytest.mark.parametrize("seed", range(4))
def test_one_em_step_equals_hmmlearn_and_the_standard_covariance_update(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    params = random_model(rng, n=4, m=2, f=2)
    X = data(rng, 2)
    ours, theirs = pair(params, n_iter=1, tol=-np.inf)
    post = assert_em_step_equal(ours, theirs, X)
    np.testing.assert_allclose(ours.covars_, standard_em_covars(params, X, post), rtol=1e-7)
    # Structural zeros stay zero.
    np.testing.assert_array_equal(ours.transmat_ == 0, params["transmat_"] == 0)
    assert ours.startprob_[-1] == 0.0


def gaussian_case(
    rng: np.random.Generator, kind: str, n: int, f: int
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """A random one-Gaussian-per-state model and its covariances in GaussianHMM's shape
    for ``kind`` (every structure draws the same numbers)."""
    params = random_model(rng, n=n, m=1, f=f)
    covars = {
        "diag": params["covars_"][:, 0],
        "spherical": params["covars_"][:, 0, 0],
        "full": random_full(rng, n, 1, f)[:, 0],
        "tied": random_full(rng, 1, 1, f)[0, 0],
    }[kind]
    return params, covars


def set_gaussian(models, params: dict[str, np.ndarray], covars: np.ndarray) -> None:
    for model in models:
        model.startprob_ = params["startprob_"].copy()
        model.transmat_ = params["transmat_"].copy()
        model.means_ = params["means_"][:, 0].copy()
        model.covars_ = covars.copy()


@pytest.mark.parametrize("kind", ["diag", "spherical", "full", "tied"])
def test_gaussian_hmm_equals_hmmlearn_with_the_standard_update(kind: str) -> None:
    rng = np.random.default_rng(7)
    n, f = 4, 3
    params, covars = gaussian_case(rng, kind, n, f)
    X = data(rng, f)
    ours = sogm.GaussianHMM(n, covariance_type=kind, init_params="", n_iter=1, tol=-np.inf)
    # covars_prior=0, covars_weight=1 make hmmlearn's update the standard one.
    theirs = hmm.GaussianHMM(
        n,
        covariance_type=kind,
        init_params="",
        n_iter=1,
        covars_prior=0.0,
        covars_weight=1.0,
        implementation="log",
    )
    set_gaussian((ours, theirs), params, covars)
    assert ours.score(X, LENGTHS) == pytest.approx(theirs.score(X, LENGTHS), rel=1e-9)
    np.testing.assert_array_equal(ours.predict(X, LENGTHS), theirs.predict(X, LENGTHS))
    # Free parameters for aic/bic: hmmlearn's count less the structural zeros.
    zeros = np.sum(params["startprob_"] == 0) + np.sum(params["transmat_"] == 0)
    assert ours._n_parameters() + zeros == sum(theirs._get_n_fit_scalars_per_param().values())
    ours.fit(X, LENGTHS)
    theirs.fit(X, LENGTHS)
    for attr in ("startprob_", "transmat_", "means_"):
        np.testing.assert_allclose(
            getattr(ours, attr), getattr(theirs, attr), rtol=1e-7, atol=1e-12
        )
    # hmmlearn 0.3.3 keeps fitted spherical variances repeated per feature, (n, F).
    theirs_c = theirs._covars_[:, 0] if kind == "spherical" else theirs._covars_
    np.testing.assert_allclose(ours._covars_, theirs_c, rtol=1e-7)
    assert ours.means_.shape == (n, f) and ours._covars_.shape == covars.shape
    # Read as full matrices, as hmmlearn's covars_ property gives them.
    assert ours.covars_.shape == (n, f, f)
    if kind != "spherical":  # hmmlearn 0.3.3 expands spherical variances to (n f, f, f)
        np.testing.assert_allclose(ours.covars_, theirs.covars_, rtol=1e-7)
    else:
        np.testing.assert_allclose(ours.covars_, ours._covars_[:, None, None] * np.eye(f))


def assert_inference_equal(ours: sogm.GMMHMM, theirs: hmm.GMMHMM, X: np.ndarray) -> None:
    """Score, posteriors and the Viterbi path with its log-probability, to the oracle's
    tolerances."""
    assert ours.score(X, LENGTHS) == pytest.approx(theirs.score(X, LENGTHS), rel=1e-9)
    np.testing.assert_allclose(
        ours.predict_proba(X, LENGTHS), theirs.predict_proba(X, LENGTHS), atol=1e-8
    )
    lp, path = ours.decode(X, LENGTHS)
    lp_h, path_h = theirs.decode(X, LENGTHS)
    np.testing.assert_array_equal(path, path_h)
    assert lp == pytest.approx(lp_h, rel=1e-9)


def assert_em_step_equal(ours: sogm.GMMHMM, theirs: hmm.GMMHMM, X: np.ndarray) -> np.ndarray:
    """One EM step of both models: start, transitions, weights and means to rtol 1e-7.
    Returns the state posteriors before the step (for the covariance references)."""
    _, post = theirs.score_samples(X, LENGTHS)
    ours.fit(X, LENGTHS)
    theirs.fit(X, LENGTHS)
    for attr in ("startprob_", "transmat_", "weights_", "means_"):
        np.testing.assert_allclose(
            getattr(ours, attr), getattr(theirs, attr), rtol=1e-7, atol=1e-12
        )
    return np.asarray(post)


def random_full(rng: np.random.Generator, n: int, m: int, f: int) -> np.ndarray:
    a = rng.normal(size=(n, m, f, f))
    return np.einsum("smij,smkj->smik", a, a) / f + 0.3 * np.eye(f)


def standard_em_full(params: dict[str, np.ndarray], X: np.ndarray, post: np.ndarray) -> np.ndarray:
    """One standard M-step of full covariances, centred on the new means."""
    w, mu, cov = params["weights_"], params["means_"], params["covars_"]
    d = X[:, None, None, :] - mu[None]
    inv = np.linalg.inv(cov)
    maha = np.einsum("tsmi,smij,tsmj->tsm", d, inv, d)
    logdet = np.linalg.slogdet(cov)[1]
    comp = np.log(w)[None] - 0.5 * (X.shape[1] * np.log(2 * np.pi) + logdet[None] + maha)
    resp = post[:, :, None] * np.exp(comp - logsumexp(comp, axis=2, keepdims=True))
    r = resp.sum(axis=0)
    new_mu = np.einsum("tsm,tf->smf", resp, X) / r[..., None]
    c = X[:, None, None, :] - new_mu[None]
    return np.einsum("tsm,tsmi,tsmj->smij", resp, c, c) / r[..., None, None]


@pytest.mark.parametrize("kind", ["diag", "spherical"])
def test_features_far_from_zero_score_and_decode_as_hmmlearn(kind: str) -> None:
    # Timestamps in seconds around 1.7e9, a spread of seconds: the expanded quadratic
    # form that diagonal densities are evaluated with loses about 1e-16 mu^2 / v nats,
    # here some 70, so such models are evaluated directly, as hmmlearn does.
    rng = np.random.default_rng(3)
    t0 = 1.7e9
    means = t0 + np.array([[0.0, 10.0], [4.0, 2.0]])
    covars = np.array([[4.0, 9.0], [1.0, 2.0]]) if kind == "diag" else np.array([4.0, 1.0])
    params = {
        "startprob_": np.array([0.6, 0.4]),
        "transmat_": np.array([[0.9, 0.1], [0.2, 0.8]]),
        "means_": means,
    }
    X = means[rng.integers(0, 2, 40)] + rng.normal(0.0, 2.0, (40, 2))
    ours = sogm.GaussianHMM(2, covariance_type=kind, init_params="")
    theirs = hmm.GaussianHMM(2, covariance_type=kind, init_params="", implementation="log")
    for model in (ours, theirs):
        for name, value in params.items():
            setattr(model, name, value)
        model.covars_ = covars
    assert ours.score(X) == pytest.approx(theirs.score(X), rel=1e-9)
    np.testing.assert_allclose(ours.predict_proba(X), theirs.predict_proba(X), atol=1e-9)
    np.testing.assert_array_equal(ours.predict(X), theirs.predict(X))


@pytest.mark.parametrize("n_features", [2, 5])
def test_means_far_apart_for_their_variances_score_and_decode_as_hmmlearn(
    n_features: int,
) -> None:
    # Variances of 1e-8 for means spread over [0, 1]: (mu - centre)^2 / v reaches 2.5e7,
    # beyond the limit of 2^20, so the expanded forms are inaccurate about zero and about the centre
    # alike and the densities run in direct form (5 features: the kernel's general
    # loop, 2: an unrolled one).
    rng = np.random.default_rng(11)
    n, m = 4, 2
    params = random_model(rng, n=n, m=m, f=n_features)
    params["means_"] = rng.uniform(0.0, 1.0, size=(n, m, n_features))
    params["covars_"] = rng.uniform(1e-8, 3e-8, size=(n, m, n_features))
    comps = params["means_"].reshape(n * m, n_features)
    centre = (comps.min(axis=0) + comps.max(axis=0)) / 2
    assert ((comps - centre) ** 2 / params["covars_"].reshape(n * m, -1)).max() > 2**20
    X = comps[rng.integers(0, n * m, sum(LENGTHS))] + rng.normal(
        0.0, 1.5e-4, (sum(LENGTHS), n_features)
    )
    ours = sogm.GMMHMM(n, n_mix=m, covariance_type="diag", init_params="")
    theirs = hmm.GMMHMM(n, n_mix=m, covariance_type="diag", init_params="", implementation="log")
    for k, v in params.items():
        setattr(ours, k, v.copy())
        setattr(theirs, k, v.copy())
    assert_inference_equal(ours, theirs, X)


@pytest.mark.parametrize("seed", range(3))
def test_full_covariances_equal_hmmlearn_and_the_standard_update(seed: int) -> None:
    rng = np.random.default_rng(300 + seed)
    params = random_model(rng, n=4, m=2, f=3)
    params["covars_"] = random_full(rng, 4, 2, 3)
    X = data(rng, 3)
    ours = sogm.GMMHMM(4, n_mix=2, covariance_type="full", init_params="", n_iter=1, tol=-np.inf)
    theirs = hmm.GMMHMM(
        4, n_mix=2, covariance_type="full", init_params="", implementation="log", n_iter=1
    )
    for k, v in params.items():
        setattr(ours, k, v.copy())
        setattr(theirs, k, v.copy())
    assert_inference_equal(ours, theirs, X)
    post = assert_em_step_equal(ours, theirs, X)
    assert ours.covars_.shape == (4, 2, 3, 3)
    np.testing.assert_allclose(ours.covars_, standard_em_full(params, X, post), rtol=1e-7)
    # A sample from the fitted model has the model's shapes.
    x, s = ours.sample(10, random_state=0)
    assert x.shape == (10, 3) and s.shape == (10,)


def test_full_covariance_floor_raises_small_eigenvalues() -> None:
    rng = np.random.default_rng(5)
    # Data on a line: the scatter matrix is singular, the floor keeps it positive definite.
    t = rng.normal(size=400)
    X = np.column_stack([t, 2 * t, -t])
    model = sogm.GMMHMM(2, covariance_type="full", min_covar=1e-3, random_state=0, n_iter=5)
    model.fit(X)
    eig = np.linalg.eigvalsh(model.covars_.reshape(-1, 3, 3))
    assert (eig >= 1e-3 * (1 - 1e-9)).all()


def expanded_full(kind: str, covars: np.ndarray, n: int, m: int, f: int) -> np.ndarray:
    """Every component's own covariance matrix ``(n, m, f, f)``."""
    if kind == "spherical":
        return covars[:, :, None, None] * np.eye(f)
    if kind == "tied":
        return np.broadcast_to(covars[:, None], (n, m, f, f)).copy()
    raise ValueError(kind)


def standard_em_structured(
    kind: str, params: dict[str, np.ndarray], X: np.ndarray, post: np.ndarray
) -> np.ndarray:
    """One standard M-step of spherical or tied covariances, centred on the new means,
    written from the definitions: spherical is the mean over the features of the
    per-feature variances, tied pools each state's component scatter matrices; then the
    documented ``min_covar`` floor (1e-3) on the variances or on every eigenvalue."""
    w, mu = params["weights_"], params["means_"]
    n, m, f = mu.shape
    cov = expanded_full(kind, params["covars_"], n, m, f)
    d = X[:, None, None, :] - mu[None]
    maha = np.einsum("tsmi,smij,tsmj->tsm", d, np.linalg.inv(cov), d)
    logdet = np.linalg.slogdet(cov)[1]
    comp = np.log(w)[None] - 0.5 * (f * np.log(2 * np.pi) + logdet[None] + maha)
    resp = post[:, :, None] * np.exp(comp - logsumexp(comp, axis=2, keepdims=True))
    r = resp.sum(axis=0)
    new_mu = np.einsum("tsm,tf->smf", resp, X) / r[..., None]
    c = X[:, None, None, :] - new_mu[None]
    if kind == "spherical":
        return np.maximum(np.einsum("tsm,tsmf->sm", resp, c**2) / (f * r), 1e-3)
    tied = np.einsum("tsm,tsmi,tsmj->sij", resp, c, c) / r.sum(axis=1)[:, None, None]
    lam, vec = np.linalg.eigh(tied)
    return np.einsum("sij,sj,skj->sik", vec, np.maximum(lam, 1e-3), vec)


def random_structured(kind: str, rng: np.random.Generator, n: int, m: int, f: int) -> np.ndarray:
    if kind == "spherical":
        return rng.uniform(0.4, 1.5, size=(n, m))
    return random_full(rng, n, 1, f)[:, 0]


@pytest.mark.parametrize("kind", ["spherical", "tied"])
@pytest.mark.parametrize("seed", range(3))
def test_spherical_and_tied_equal_hmmlearn_and_the_standard_update(kind: str, seed: int) -> None:
    rng = np.random.default_rng(400 + seed)
    n, m, f = 4, 2, 3
    params = random_model(rng, n=n, m=m, f=f)
    params["covars_"] = random_structured(kind, rng, n, m, f)
    X = data(rng, f)
    ours = sogm.GMMHMM(n, n_mix=m, covariance_type=kind, init_params="", n_iter=1, tol=-np.inf)
    theirs = hmm.GMMHMM(
        n, n_mix=m, covariance_type=kind, init_params="", implementation="log", n_iter=1
    )
    for k, v in params.items():
        setattr(ours, k, v.copy())
        setattr(theirs, k, v.copy())
    assert_inference_equal(ours, theirs, X)
    # Free parameters (for aic/bic): the covariances count as in hmmlearn, measured
    # against the same model with diagonal covariances.
    diag = sogm.GMMHMM(n, n_mix=m, init_params="")
    diag_h = hmm.GMMHMM(n, n_mix=m, covariance_type="diag")
    for model in (diag, diag_h, theirs):
        model.n_features = f
    for k, v in params.items():
        if k != "covars_":
            setattr(diag, k, v.copy())
    diag.covars_ = np.ones((n, m, f))
    assert ours._n_parameters() - diag._n_parameters() == (
        theirs._get_n_fit_scalars_per_param()["c"] - diag_h._get_n_fit_scalars_per_param()["c"]
    )
    post = assert_em_step_equal(ours, theirs, X)
    assert ours.covars_.shape == theirs.covars_.shape
    np.testing.assert_allclose(
        ours.covars_, standard_em_structured(kind, params, X, post), rtol=1e-7
    )
    x, s = ours.sample(10, random_state=0)
    assert x.shape == (10, f) and s.shape == (10,)


@pytest.mark.parametrize("kind", ["diag", "spherical", "full", "tied"])
def test_every_structure_fits_from_scratch_and_the_likelihood_rises(kind: str) -> None:
    rng = np.random.default_rng(9)
    X = np.concatenate([rng.normal(-2, 0.5, size=(150, 2)), rng.normal(2, 1.0, size=(150, 2))])
    model = sogm.GMMHMM(3, n_mix=2, covariance_type=kind, random_state=0, n_iter=20, tol=-np.inf)
    model.fit(X)
    history = model.monitor_.history
    assert len(history) == 20
    assert all(b >= a - 1e-9 * abs(a) for a, b in zip(history, history[1:]))
    # hmmlearn's GMMHMM shapes for 3 states, 2 components, 2 features.
    shapes = {"diag": (3, 2, 2), "spherical": (3, 2), "full": (3, 2, 2, 2), "tied": (3, 2, 2)}
    assert model.covars_.shape == shapes[kind]
    assert np.isfinite(model.score(X))


@pytest.mark.parametrize("kind", ["diag", "spherical", "full", "tied"])
def test_gaussian_hmm_map_updates_equal_hmmlearn_with_priors(kind: str) -> None:
    rng = np.random.default_rng(11)
    n, f = 3, 2
    params, covars = gaussian_case(rng, kind, n, f)
    priors = {
        "means_prior": rng.normal(size=(n, f)),
        # Scalar weights: hmmlearn 0.3.3 broadcasts per-state weights wrongly.
        "means_weight": 7.5,
        "covars_prior": {
            "diag": rng.uniform(0.1, 2.0, size=(n, f)),
            "spherical": rng.uniform(0.1, 2.0, size=n),
            "full": random_full(rng, n, 1, f)[:, 0],
            "tied": random_full(rng, 1, 1, f)[0, 0],
        }[kind],
        # Degrees of freedom above F, so that they count for every structure.
        "covars_weight": 5.0,
    }
    X = data(rng, f)
    ours = sogm.GaussianHMM(
        n, covariance_type=kind, init_params="", n_iter=1, tol=-np.inf, min_covar=1e-12, **priors
    )
    theirs_priors = dict(priors)
    if kind == "spherical":  # hmmlearn 0.3.3 needs the per-state priors as a column
        theirs_priors["covars_prior"] = priors["covars_prior"][:, None]
    theirs = hmm.GaussianHMM(
        n, covariance_type=kind, init_params="", n_iter=1, implementation="log", **theirs_priors
    )
    set_gaussian((ours, theirs), params, covars)
    ours.fit(X, LENGTHS)
    theirs.fit(X, LENGTHS)
    np.testing.assert_allclose(ours.means_, theirs.means_, rtol=1e-9)
    theirs_c = theirs._covars_[:, 0] if kind == "spherical" else theirs._covars_
    np.testing.assert_allclose(ours._covars_, theirs_c, rtol=1e-9)
    # The priors moved the estimate: without them the update is another one.
    plain = sogm.GaussianHMM(n, covariance_type=kind, init_params="", n_iter=1, tol=-np.inf)
    set_gaussian((plain,), params, covars)
    plain.fit(X, LENGTHS)
    assert not np.allclose(plain.means_, ours.means_)


def test_gmmhmm_means_prior_equals_hmmlearn_and_bad_priors_are_refused() -> None:
    rng = np.random.default_rng(12)
    params = random_model(rng, n=4, m=2, f=3)
    X = data(rng, 3)
    mu0 = rng.normal(size=(4, 2, 3))
    w = rng.uniform(1.0, 10.0, size=(4, 2))
    ours, theirs = pair(params, n_iter=1, tol=-np.inf, means_prior=mu0, means_weight=w)
    ours.fit(X, LENGTHS)
    theirs.fit(X, LENGTHS)
    np.testing.assert_allclose(ours.means_, theirs.means_, rtol=1e-9)
    before = ours.means_.copy()
    for kw, match in (
        ({"means_weight": -np.ones((4, 2))}, "means_weight"),
        ({"means_prior": np.zeros((4, 5))}, "means_prior.*broadcasts to"),
        ({"covars_prior": np.nan}, "covars_prior"),
    ):
        ours.set_params(**kw)
        with pytest.raises(sogm.InvalidArgumentError, match=match):
            ours.fit(X, LENGTHS)
        np.testing.assert_array_equal(ours.means_, before)
        ours.set_params(means_prior=mu0, means_weight=w, covars_prior=0.0)


def test_sampling_from_a_given_state_and_the_stationary_distribution() -> None:
    rng = np.random.default_rng(13)
    params = random_model(rng, n=4, m=2, f=3)
    ours, theirs = pair(params)
    for s in range(4):
        x, states = ours.sample(30, random_state=5, currstate=s)
        assert states[0] == s and x.shape == (30, 3)
        np.testing.assert_array_equal(ours.sample(30, random_state=5, currstate=s)[1], states)
        # Every step follows a stored edge.
        assert all(params["transmat_"][a, b] > 0 for a, b in zip(states, states[1:]))
    for bad in (4, -1, 1.5, True):
        with pytest.raises(sogm.InvalidArgumentError, match="currstate"):
            ours.sample(5, currstate=bad)  # type: ignore[arg-type]
    pi = ours.get_stationary_distribution()
    np.testing.assert_allclose(pi @ params["transmat_"], pi, atol=1e-12)
    np.testing.assert_allclose(pi, theirs.get_stationary_distribution(), rtol=1e-10)


# hmmlearn's GMMHMM runs k-means on the data in fit even with init_params="" (its result
# is not used then); 82 points of two values make it warn.
@pytest.mark.filterwarnings("ignore:Number of distinct clusters")
def test_posteriors_and_em_stay_exact_where_the_filter_ruled_the_truth_out() -> None:
    """Two left-right chains of 30 states. 37 steps fit the early states of chain 0 and
    push chain 1's filtered probability below 1e-308; the next 45 steps fit chain 1 only,
    so the smoothed posterior is almost all on states the filter found impossible.
    Rabiner's scaled backward variables overflow there (they gave NaN posteriors and a
    failed EM step until the log-space fallback); the posteriors and one EM step must
    equal hmmlearn's log-space implementation."""
    n = 60
    trans = np.zeros((n, n))
    for c in range(2):
        for s in range(30):
            i = c * 30 + s
            if s < 29:
                targets = [i, i + 1] + ([i + 2] if s < 28 else [])
                trans[i, targets] = 1.0 / len(targets)
            else:
                trans[i, i], trans[i, (1 - c) * 30] = 0.9, 0.1
    start = np.zeros(n)
    start[[0, 30]] = 0.5
    means = np.array([1.0] * 10 + [6.0] * 20 + [-1.0] * 30)
    model = {
        "startprob_": start,
        "transmat_": trans,
        "weights_": np.ones((n, 1)),
        "means_": means.reshape(n, 1, 1),
        "covars_": np.full((n, 1, 1), 0.1),
    }
    X = np.array([1.0] * 37 + [-1.0] * 45)[:, None]
    ours, theirs = pair(model, n_iter=1)
    ours.params = theirs.params = "stm"
    post = ours.predict_proba(X)
    assert np.isfinite(post).all()
    assert post[40, 30:].sum() > 0.99  # the case meant: the posterior is on chain 1
    np.testing.assert_allclose(post, theirs.predict_proba(X), atol=1e-8)
    assert ours.score(X) == pytest.approx(theirs.score(X), rel=1e-9)
    ours.fit(X)
    theirs.fit(X)
    # States the posterior barely visits differ: hmmlearn renormalises their rows from
    # vanishing statistics (1e-98 and less here), where sogm's round to zero and the rows
    # keep their values.
    used = post[:-1].sum(axis=0) > 1e-6
    assert used.sum() > 20
    np.testing.assert_allclose(ours.startprob_, theirs.startprob_, atol=1e-7)
    np.testing.assert_allclose(ours.transmat_[used], theirs.transmat_[used], atol=1e-7)
    np.testing.assert_allclose(ours.means_[used], theirs.means_[used], atol=1e-7)


@pytest.mark.parametrize("n_mix", [1, 2])
def test_score_posteriors_and_em_stay_exact_where_the_filter_dropped_the_only_way_on(
    n_mix: int,
) -> None:
    """From state 0 the chain goes to a dead end (state 3) or on through states 1 and 2.
    The second step fits state 1 some 5000 nats worse than the dead end, so the scaled
    filter keeps state 1 as exactly 0; the steps after it fit only state 2, which only
    state 1 leads to. The scaled pass then gave a score 35000 nats too low and the
    posteriors of the dead end; its bound on the dropped mass now sends the sequence to
    the log-space pass. Score, posteriors and one EM step must equal hmmlearn's log
    implementation, in a batch with an ordinary sequence."""
    n = 4
    trans = np.array([[0, 0.5, 0, 0.5], [0, 0, 1.0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    centres = np.array([-50.0, 0.0, 300.0, 100.0])
    offsets = np.array([0.0, 1.5])[:n_mix]
    model = {
        "startprob_": np.array([1.0, 0, 0, 0]),
        "transmat_": trans,
        "weights_": np.full((n, n_mix), 1.0 / n_mix),
        "means_": (centres[:, None] + offsets[None, :])[:, :, None],
        "covars_": np.full((n, n_mix, 1), 1.0),
    }
    X = np.array([-50.0, 100.0, 300.5, 299.0, 301.0, -49.0, 101.0, 99.5, 100.2])[:, None]
    lengths = [5, 4]  # the second sequence stays in the dead end: the scaled pass
    ours, theirs = pair(model, n_iter=1)
    ours.params = theirs.params = "stmw"
    score = ours.score(X, lengths)
    assert score == pytest.approx(theirs.score(X, lengths), rel=1e-12)
    assert score > -6000  # the path through states 1 and 2, not the dead end's -40000
    post = ours.predict_proba(X, lengths)
    assert post[1, 1] > 0.99 and post[2:5, 2].min() > 0.99
    np.testing.assert_allclose(post, theirs.predict_proba(X, lengths), atol=1e-10)
    ours.fit(X, lengths)
    theirs.fit(X, lengths)
    np.testing.assert_allclose(ours.startprob_, theirs.startprob_, atol=1e-9)
    np.testing.assert_allclose(ours.transmat_, theirs.transmat_, atol=1e-9)
    np.testing.assert_allclose(ours.weights_, theirs.weights_, atol=1e-9)
    np.testing.assert_allclose(ours.means_, theirs.means_, rtol=1e-9)


def test_the_dropped_mass_bound_survives_an_emission_that_underflowed() -> None:
    """Found by fuzzing against hmmlearn. State 0 absorbs; state 1 stays or moves to it.
    The emissions differ by some 1200 nats, and the data switch back and forth. The best
    path stays in state 1 through the first switch to state 0's data: there the scaled
    pass drops state 1, and the next step's emission of state 1 underflows to 0, which
    made the bound on the dropped mass vanish too (it now keeps a floor). When the data
    return to state 1, only the dropped path explains them."""
    model = {
        "startprob_": np.array([0.2, 0.8]),
        "transmat_": np.array([[1.0, 0.0], [0.55, 0.45]]),
        "weights_": np.ones((2, 1)),
        "means_": np.array([-206.0, -255.0]).reshape(2, 1, 1),
        "covars_": np.ones((2, 1, 1)),
    }
    X = np.array([-253.5] * 7 + [-204.6] * 3 + [-253.5] * 4 + [-204.6] * 2 + [-253.5])[:, None]
    ours, theirs = pair(model)
    assert ours.score(X) == pytest.approx(theirs.score(X), rel=1e-12)
    post = ours.predict_proba(X)
    assert post[7:14, 1].min() > 0.99  # in state 1 through the first switch
    np.testing.assert_allclose(post, theirs.predict_proba(X), atol=1e-10)
