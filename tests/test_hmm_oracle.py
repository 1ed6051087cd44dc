"""GMMHMM and GaussianHMM against hmmlearn 0.3.3 on random models with structural zeros."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import logsumexp

import sogm

hmm = pytest.importorskip("hmmlearn.hmm")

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
    _, post = theirs.score_samples(X, LENGTHS)
    ours.fit(X, LENGTHS)
    theirs.fit(X, LENGTHS)
    for attr in ("startprob_", "transmat_", "weights_", "means_"):
        np.testing.assert_allclose(
            getattr(ours, attr), getattr(theirs, attr), rtol=1e-7, atol=1e-12
        )
    np.testing.assert_allclose(ours.covars_, standard_em_covars(params, X, post), rtol=1e-7)
    # Structural zeros stay zero.
    np.testing.assert_array_equal(ours.transmat_ == 0, params["transmat_"] == 0)
    assert ours.startprob_[-1] == 0.0


def test_gaussian_hmm_equals_hmmlearn_with_the_standard_update() -> None:
    rng = np.random.default_rng(7)
    params = random_model(rng, n=4, m=1, f=3)
    X = data(rng, 3)
    ours = sogm.GaussianHMM(4, init_params="", n_iter=1, tol=-np.inf)
    # covars_prior=0, covars_weight=1 make hmmlearn's update the standard one.
    theirs = hmm.GaussianHMM(
        4,
        covariance_type="diag",
        init_params="",
        n_iter=1,
        covars_prior=0.0,
        covars_weight=1.0,
        implementation="log",
    )
    for model in (ours, theirs):
        model.startprob_ = params["startprob_"].copy()
        model.transmat_ = params["transmat_"].copy()
        model.means_ = params["means_"][:, 0].copy()
        model.covars_ = params["covars_"][:, 0].copy()
    assert ours.score(X, LENGTHS) == pytest.approx(theirs.score(X, LENGTHS), rel=1e-9)
    np.testing.assert_array_equal(ours.predict(X, LENGTHS), theirs.predict(X, LENGTHS))
    ours.fit(X, LENGTHS)
    theirs.fit(X, LENGTHS)
    for attr in ("startprob_", "transmat_", "means_"):
        np.testing.assert_allclose(
            getattr(ours, attr), getattr(theirs, attr), rtol=1e-7, atol=1e-12
        )
    # hmmlearn's covars_ property expands diagonal variances to full matrices.
    np.testing.assert_allclose(ours.covars_, theirs._covars_, rtol=1e-7)
    assert ours.means_.shape == (4, 3) and ours.covars_.shape == (4, 3)
