"""Hidden Markov models with Gaussian-mixture emissions, in hmmlearn's estimator shape.

:class:`GMMHMM` and :class:`GaussianHMM` follow hmmlearn's API (hyper-parameters in
``__init__``, learned attributes ending in ``_``, ``fit(X, lengths)``, ``decode`` returning
``(log_prob, states)``) so that code written for ``hmmlearn.hmm.GMMHMM`` runs after changing
the import. The arithmetic runs in the Rust core (``sogm._core.Hmm``): sparse transitions
(zeros of ``transmat_`` are structural and stay zero), scaled forward-backward, Viterbi in
log space, Baum-Welch in parallel over sequences with a thread-count independent result.

Differences from hmmlearn, on purpose:

- The covariance update is centred on the *new* means (the standard EM update); hmmlearn's
  ``GMMHMM`` centres on the previous iteration's means. Start, transition, weight and mean
  updates are the same. ``min_covar`` is a floor applied after every M-step.
- ``decode(..., algorithm="map")`` returns the log-likelihood of ``X`` as ``log_prob``
  (hmmlearn returns the sum of the maximal posteriors).
- ``monitor_.converged`` is true only if the improvement fell below ``tol`` (hmmlearn also
  reports convergence when ``n_iter`` is reached).
- For ``"full"`` and ``"tied"`` covariances, ``min_covar`` floors every eigenvalue.
"""

from __future__ import annotations

import inspect
import json
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar, cast

import numpy as np
import numpy.typing as npt

from . import _checks, _core
from .errors import ImpossibleSequenceError, InvalidArgumentError, SogmError

__all__ = [
    "GMMHMM",
    "BakisHMM",
    "ConvergenceMonitor",
    "GaussianHMM",
    "NotFittedError",
    "OnlineDecoder",
    "bakis_transmat",
]

_LETTERS = "stmcw"
_Model = TypeVar("_Model", bound="GMMHMM")

#: Most states a model may have: its transition matrix is dense, (n, n) float64 (2 GiB).
MAX_STATES = 16384
#: Most mixture components (states x components per state) a model may have.
MAX_COMPONENTS = 2**22

#: hmmlearn's covariance structures.
COVARIANCE_TYPES = ("diag", "spherical", "full", "tied")
_Structure = Literal["spherical", "diag", "full", "tied"]


class NotFittedError(SogmError, AttributeError):
    """The model was asked to score or decode before it was fitted or given parameters."""


@dataclass
class ConvergenceMonitor:
    """What EM did: the log-likelihood before each M-step and whether it converged."""

    tol: float
    n_iter: int
    history: list[float] = field(default_factory=list)
    converged: bool = False

    @property
    def iter(self) -> int:
        """Number of EM iterations run."""
        return len(self.history)


def _check_letters(name: str, value: str) -> str:
    if not isinstance(value, str) or any(c not in _LETTERS for c in value):
        raise InvalidArgumentError(f"{name}: expected letters from {_LETTERS!r}, got {value!r}")
    return value


def _as_2d(X: npt.ArrayLike, name: str = "X") -> npt.NDArray[np.float64]:
    arr = np.asarray(X)
    if arr.dtype.kind not in "fiu":
        raise InvalidArgumentError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise InvalidArgumentError(
            f"{name}: expected a non-empty array of shape (n_samples, n_features), "
            f"got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise InvalidArgumentError(f"{name}: expected finite values, got NaN or infinity")
    return arr


def _lengths(lengths: npt.ArrayLike | None, n_samples: int) -> npt.NDArray[np.int64] | None:
    if lengths is None:
        return None
    arr = np.asarray(lengths)
    if arr.dtype.kind not in "iu":
        raise InvalidArgumentError(f"lengths: expected integers, got dtype {arr.dtype}")
    arr = np.atleast_1d(arr).astype(np.int64)
    if arr.ndim != 1 or arr.size == 0 or (arr <= 0).any() or arr.sum() != n_samples:
        raise InvalidArgumentError(
            f"lengths: expected positive lengths summing to len(X) = {n_samples}, "
            f"got {arr.tolist()}"
        )
    return arr


class _Estimator:
    """scikit-learn's ``get_params`` / ``set_params`` over the ``__init__`` arguments."""

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The hyper-parameters, as given to ``__init__`` (scikit-learn's API).

        Parameters
        ----------
        deep : bool, default True
            Accepted for scikit-learn compatibility; there are no nested estimators.

        Returns
        -------
        dict
            Every ``__init__`` argument by name.
        """
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params: Any) -> _Estimator:
        """Sets hyper-parameters (scikit-learn's API); learned attributes stay.

        Parameters
        ----------
        **params
            ``__init__`` arguments by name; an unknown name raises
            ``InvalidArgumentError`` and nothing is set.

        Returns
        -------
        self
        """
        valid = set(self._param_names())
        for key in params:
            if key not in valid:
                raise InvalidArgumentError(
                    f"set_params: unknown parameter {key!r}; valid: {sorted(valid)}"
                )
        for key, value in params.items():
            setattr(self, key, value)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"


class GMMHMM(_Estimator):
    """Hidden Markov model with Gaussian-mixture emissions (hmmlearn-compatible).

    Parameters
    ----------
    n_components : int
        Number of states ``n``.
    n_mix : int, default 1
        Mixture components per state ``M``.
    covariance_type : {"diag", "spherical", "full", "tied"}, default "diag"
        hmmlearn's structures: per component one variance per feature (``"diag"``), one
        variance for all features (``"spherical"``) or a full matrix (``"full"``); or one
        full matrix per state shared by its components (``"tied"``).
    min_covar : float, default 1e-3
        Floor of every variance after each M-step.
    startprob_prior, transmat_prior, weights_prior : float, default 1.0
        Dirichlet concentrations (1: no prior).
    means_prior, means_weight : array_like, default 0.0
        Prior means ``(n, M, F)`` and their pseudo-counts ``(n, M)`` (broadcast); weight 0:
        no prior.
    covars_prior, covars_weight : array_like, default 0.0 and 1.0
        Prior scatter (broadcast to the shape of ``covars_``) and degrees of freedom
        ``(n, M)`` (tied: ``(n,)``); with them the M-step gives hmmlearn ``GaussianHMM``'s
        MAP estimates, per component (see ``sogm_core::hmm::EmissionPriors``). The
        defaults give the maximum likelihood update (hmmlearn's ``GMMHMM`` defaults
        differ).
    algorithm : {"viterbi", "map"}, default "viterbi"
        Decoder used by ``decode`` and ``predict``.
    random_state : int or None
        Seed of the initialisation and of ``sample``; ``None`` means seed 0, so that
        every fit is reproducible (sogm draws nothing without a seed).
    n_iter : int, default 10
    tol : float, default 1e-2
    params, init_params : str, default "stmcw"
        Parameter groups updated by EM / initialised by ``fit`` (``s`` start, ``t``
        transitions, ``m`` means, ``c`` covariances, ``w`` weights).
    verbose : bool, default False
        Print each EM iteration's log-likelihood and its change to ``sys.stderr`` while
        fitting (hmmlearn's format).
    implementation : {"log", "scaling"}, default "log"
        Accepted for hmmlearn compatibility; both give the same results here (scaled
        forward-backward, Viterbi in log space).

    Attributes
    ----------
    startprob_ : ndarray, shape (n,)
    transmat_ : ndarray, shape (n, n)
    weights_ : ndarray, shape (n, M)
    means_ : ndarray, shape (n, M, F)
    covars_ : ndarray
        Shape ``(n, M, F)`` (diag), ``(n, M)`` (spherical), ``(n, M, F, F)`` (full) or
        ``(n, F, F)`` (tied), as hmmlearn's ``GMMHMM``.
    monitor_ : ConvergenceMonitor
    n_features : int
    """

    _transform: Literal["identity", "logit"] = "identity"
    #: The learned attributes ``fit`` sets (and restores when it fails).
    _learned: tuple[str, ...] = ("startprob_", "transmat_", "weights_", "means_", "covars_")

    def __init__(
        self,
        n_components: int = 1,
        n_mix: int = 1,
        covariance_type: str = "diag",
        min_covar: float = 1e-3,
        startprob_prior: float = 1.0,
        transmat_prior: float = 1.0,
        weights_prior: float = 1.0,
        means_prior: npt.ArrayLike = 0.0,
        means_weight: npt.ArrayLike = 0.0,
        covars_prior: npt.ArrayLike = 0.0,
        covars_weight: npt.ArrayLike = 1.0,
        algorithm: str = "viterbi",
        random_state: int | None = None,
        n_iter: int = 10,
        tol: float = 1e-2,
        params: str = "stmcw",
        init_params: str = "stmcw",
        verbose: bool = False,
        implementation: str = "log",
    ) -> None:
        self.n_components = n_components
        self.n_mix = n_mix
        self.covariance_type = covariance_type
        self.min_covar = min_covar
        self.startprob_prior = startprob_prior
        self.transmat_prior = transmat_prior
        self.weights_prior = weights_prior
        self.means_prior = means_prior
        self.means_weight = means_weight
        self.covars_prior = covars_prior
        self.covars_weight = covars_weight
        self.algorithm = algorithm
        self.random_state = random_state
        self.n_iter = n_iter
        self.tol = tol
        self.params = params
        self.init_params = init_params
        self.verbose = verbose
        self.implementation = implementation

    # -- checks ---------------------------------------------------------------------------

    def _check_hyper(self) -> None:
        n = _checks.integer(self.n_components, "n_components", 1, MAX_STATES + 1)
        m = _checks.integer(self.n_mix, "n_mix", 1)
        if n * m > MAX_COMPONENTS:
            raise InvalidArgumentError(
                f"n_mix: expected at most {MAX_COMPONENTS} mixture components in all "
                f"(n_components x n_mix), got {n} x {m}"
            )
        _checks.choice(self.covariance_type, "covariance_type", COVARIANCE_TYPES)
        _checks.choice(self.algorithm, "algorithm", ("viterbi", "map"))
        _checks.choice(self.implementation, "implementation", ("log", "scaling"))
        for name in ("min_covar", "startprob_prior", "transmat_prior", "weights_prior"):
            value = _checks.number(getattr(self, name), name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidArgumentError(f"{name}: expected a finite number > 0, got {value!r}")
        _checks.integer(self.n_iter, "n_iter", 0)
        _checks.number(self.tol, "tol")  # its range (NaN) is the core's to refuse
        _checks.optional_seed(self.random_state, "random_state")
        _check_letters("params", self.params)
        _check_letters("init_params", self.init_params)

    def _core_model(self) -> _core.Hmm:
        missing = [a.lstrip("_") for a in self._learned if not hasattr(self, a)]
        if missing:
            raise NotFittedError(
                f"{type(self).__name__} is not fitted: call fit() or set {', '.join(missing)}"
            )
        return _core.Hmm(
            self.startprob_,
            self.transmat_,
            self.weights_,
            self.means_,
            self.covars_,
            transform=self._transform,
            eps=getattr(self, "eps", _core.DEFAULT_EPS),
            covariance_type=cast(_Structure, self.covariance_type),
        )

    def _set_from_core(self, model: _core.Hmm) -> None:
        self.startprob_ = model.startprob
        self.transmat_ = model.transmat
        self.weights_ = model.weights
        self.means_ = model.means
        self.covars_ = model.covars

    # -- initialisation -------------------------------------------------------------------

    def _features(self, X: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Observations in the emissions' feature space (identity here)."""
        return X

    def _init(self, X: npt.NDArray[np.float64]) -> None:
        """hmmlearn-style initialisation of the groups in ``init_params``."""
        n, m = int(self.n_components), int(self.n_mix)
        Z = self._features(X)
        f = Z.shape[1]
        rng = np.random.default_rng(self._seed())
        if "s" in self.init_params or not hasattr(self, "startprob_"):
            self.startprob_ = np.full(n, 1.0 / n)
        if "t" in self.init_params or not hasattr(self, "transmat_"):
            self.transmat_ = np.full((n, n), 1.0 / n)
        if "w" in self.init_params or not hasattr(self, "weights_"):
            self.weights_ = np.full((n, m), 1.0 / m)
        if "m" in self.init_params or not hasattr(self, "means_"):
            idx = rng.choice(Z.shape[0], size=n * m, replace=Z.shape[0] < n * m)
            # Tolerance relative to the data's spread: data in any unit start alike.
            centres = _core.kmeans(Z, Z[idx], 100, 1e-8)[0]
            self.means_ = centres.reshape(n, m, f)
        if "c" in self.init_params or not hasattr(self, "covars_"):
            self.covars_ = self._initial_covars(Z, n, m)

    def _initial_covars(
        self, Z: npt.NDArray[np.float64], n: int, m: int
    ) -> npt.NDArray[np.float64]:
        """The data's (co)variance in the shape of the structure."""
        f = Z.shape[1]
        kind = self.covariance_type
        if kind in ("full", "tied"):
            # One sample has no spread (np.cov would divide by zero): the floor alone.
            spread = np.atleast_2d(np.cov(Z.T)) if Z.shape[0] > 1 else np.zeros((f, f))
            cov = spread + self.min_covar * np.eye(f)
            shape = (n, m, f, f) if kind == "full" else (n, f, f)
            return np.array(np.broadcast_to(cov, shape), dtype=np.float64)
        if kind == "spherical":
            return np.full((n, m), float(Z.var(axis=0).mean()) + self.min_covar)
        var = np.asarray(Z.var(axis=0) + self.min_covar, dtype=np.float64)
        return np.array(np.broadcast_to(var, (n, m, f)), dtype=np.float64)

    # -- the estimator API ----------------------------------------------------------------

    def fit(self: _Model, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> _Model:
        """Estimates the parameters with Baum-Welch.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_features)
            Concatenated sequences.
        lengths : array_like of int, shape (n_sequences,), optional
            Lengths of the sequences in ``X``; they must sum to ``n_samples``.

        Returns
        -------
        self
        """
        self._check_hyper()
        X = _as_2d(X)
        lens = _lengths(lengths, X.shape[0])
        previous = {a: getattr(self, a) for a in self._learned if hasattr(self, a)}
        try:
            self._init(X)
            model = self._core_model()
            priors = self._core_priors(model)

            reported: list[float] = []

            def report(iteration: int, log_likelihood: float) -> None:
                delta = log_likelihood - reported[-1] if reported else float("nan")
                reported.append(log_likelihood)
                if self.verbose:
                    print(
                        f"{iteration:>10d} {log_likelihood:>16.8f} {delta:>+16.8f}",
                        file=sys.stderr,
                    )

            # One core call for the whole fit. It looks at Python after each iteration,
            # so that Ctrl-C stops a long fit (KeyboardInterrupt, the model left as it
            # was) and verbose reports each iteration as it ends.
            try:
                history, converged = model.fit(
                    X,
                    lens,
                    n_iter=int(self.n_iter),
                    tol=float(self.tol),
                    params=self.params,
                    startprob_prior=float(self.startprob_prior),
                    transmat_prior=float(self.transmat_prior),
                    weights_prior=float(self.weights_prior),
                    min_covar=float(self.min_covar),
                    tie=self._tie(),
                    shared_covariance=self._shared_covariance(),
                    callback=report,
                    **priors,
                )
            except ImpossibleSequenceError as e:
                # Data impossible before the first iteration ended: the initial model
                # cannot explain them, so say where that model came from.
                if reported:
                    raise
                raise ImpossibleSequenceError(
                    f"X: {e}, the initial model: {self._initial_model_origin()}"
                ) from e
        except BaseException:  # KeyboardInterrupt too
            for a in self._learned:
                if a in previous:
                    setattr(self, a, previous[a])
                elif hasattr(self, a):
                    delattr(self, a)
            raise
        self._set_from_core(model)
        self.n_features = X.shape[1]
        self.monitor_ = ConvergenceMonitor(float(self.tol), int(self.n_iter), history, converged)
        return self

    def _tie(self) -> list[int] | None:
        return None

    def _initial_model_origin(self) -> str:
        """Where the parameters that EM starts from came from, for error messages."""
        return (
            "startprob_, transmat_, weights_, means_ and covars_ as set, or made by "
            f"init_params={self.init_params!r}"
        )

    def _shared_covariance(self) -> bool:
        return False

    def _seed(self) -> int:
        """``random_state``, or 0 without one."""
        return 0 if self.random_state is None else int(self.random_state)

    def _prior_shapes(self, n: int, m: int, f: int) -> dict[str, tuple[int, ...]]:
        """The shapes of the four prior arguments, in this estimator's conventions."""
        covars = {
            "spherical": (n, m),
            "diag": (n, m, f),
            "full": (n, m, f, f),
            "tied": (n, f, f),
        }[self.covariance_type]
        weights = (n,) if self.covariance_type == "tied" else (n, m)
        return {
            "means_prior": (n, m, f),
            "means_weight": (n, m),
            "covars_prior": covars,
            "covars_weight": weights,
        }

    def _core_priors(self, model: _core.Hmm) -> dict[str, list[float]]:
        """The priors, broadcast and flattened for the core; none at their defaults."""
        n, m, f = model.means.shape
        values: dict[str, npt.NDArray[np.float64]] = {}
        for name, shape in self._prior_shapes(n, m, f).items():
            raw = getattr(self, name, None)
            default = 1.0 if name == "covars_weight" else 0.0
            v = _checks.reals(default if raw is None else raw, name)
            try:
                values[name] = np.broadcast_to(v, shape)
            except ValueError:
                raise InvalidArgumentError(
                    f"{name}: expected an array that broadcasts to {shape}, got shape {v.shape}"
                ) from None
            if not np.all(np.isfinite(v)):
                raise InvalidArgumentError(f"{name}: expected finite values, got {raw!r}")
        if not (
            np.any(values["means_weight"] != 0)
            or np.any(values["covars_prior"] != 0)
            or np.any(values["covars_weight"] != 1)
        ):
            return {}
        return {k: [float(x) for x in self._prior_to_core(k, v).ravel()] for k, v in values.items()}

    def _prior_to_core(self, name: str, value: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """A broadcast prior in the core's shape (the same here)."""
        return value

    def score(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> float:
        """Summed log-likelihood ``ln P(X)`` of the sequences.

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other.
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.

        Returns
        -------
        float
            The sum over the sequences of ``ln P(sequence | model)``.
        """
        X = _as_2d(X)
        return float(self._core_model().score(X, _lengths(lengths, X.shape[0])))

    def score_samples(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> tuple[float, npt.NDArray[np.float64]]:
        """Log-likelihood and state posteriors (forward-backward).

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other.
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.

        Returns
        -------
        log_prob : float
            Summed ``ln P(X)``, as :meth:`score`.
        posteriors : ndarray, shape (n_samples, n)
            ``P(state_t = i | X)``; every row sums to 1.
        """
        X = _as_2d(X)
        return self._core_model().score_samples(X, _lengths(lengths, X.shape[0]))

    def predict_proba(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> npt.NDArray[np.float64]:
        """State posteriors ``P(state_t = i | X)``.

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other.
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.

        Returns
        -------
        ndarray, shape (n_samples, n)
            Every row sums to 1.
        """
        return self.score_samples(X, lengths)[1]

    def decode(
        self,
        X: npt.ArrayLike,
        lengths: npt.ArrayLike | None = None,
        algorithm: str | None = None,
    ) -> tuple[float, npt.NDArray[np.int64]]:
        """Most likely states.

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other.
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.
        algorithm : {"viterbi", "map"}, optional
            The estimator's ``algorithm`` when omitted: the most probable state path
            (Viterbi) or the most probable state at each step (MAP).

        Returns
        -------
        log_prob : float
            ``ln P(X, states)`` for Viterbi; ``ln P(X)`` for ``"map"``.
        states : ndarray of int64, shape (n_samples,)
        """
        algorithm = _checks.choice(
            self.algorithm if algorithm is None else algorithm, "algorithm", ("viterbi", "map")
        )
        X = _as_2d(X)
        lens = _lengths(lengths, X.shape[0])
        model = self._core_model()
        if algorithm == "viterbi":
            return model.viterbi(X, lens)
        log_prob, post = model.score_samples(X, lens)
        return log_prob, np.argmax(post, axis=1).astype(np.int64)

    def predict(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> npt.NDArray[np.int64]:
        """Most likely states (see :meth:`decode`).

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other.
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.

        Returns
        -------
        ndarray of int64, shape (n_samples,)
        """
        return self.decode(X, lengths)[1]

    def _n_parameters(self) -> int:
        """Free parameters: structural zeros of ``transmat_`` and ``startprob_`` are not."""
        n, m, f = self._core_model().means.shape
        start = int(np.count_nonzero(self.startprob_)) - 1
        trans = int(np.sum(np.maximum(np.count_nonzero(self.transmat_, axis=1) - 1, 0)))
        cov = {
            "diag": n * m * f,
            "spherical": n * m,
            "full": n * m * f * (f + 1) // 2,
            "tied": n * f * (f + 1) // 2,
        }[self.covariance_type]
        return int(start + trans + n * (m - 1) + n * m * f + cov)

    def aic(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> float:
        """Akaike information criterion, ``-2 ln L + 2 k``.

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other.
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.

        Returns
        -------
        float
            With ``k`` the free parameters (structural zeros of ``startprob_`` and
            ``transmat_`` not counted).
        """
        return -2 * self.score(X, lengths) + 2 * self._n_parameters()

    def bic(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> float:
        """Bayesian information criterion, ``-2 ln L + k ln n_samples``.

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other.
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.

        Returns
        -------
        float
            With ``k`` the free parameters, as in :meth:`aic`.
        """
        n_samples = _as_2d(X).shape[0]
        return float(-2 * self.score(X, lengths) + self._n_parameters() * np.log(n_samples))

    def sample(
        self,
        n_samples: int = 1,
        random_state: int | None = None,
        currstate: int | None = None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """Draws a sequence, seeded.

        Parameters
        ----------
        n_samples : int, default 1
        random_state : int, optional
            Seed; the estimator's ``random_state`` (or 0) when omitted.
        currstate : int, optional
            State of the first sample; drawn from ``startprob_`` when omitted.

        Returns
        -------
        X : ndarray, shape (n_samples, F)
        states : ndarray of int64, shape (n_samples,)
        """
        n = _checks.integer(n_samples, "n_samples", 1)
        seed = _checks.optional_seed(random_state, "random_state")
        if seed is None:
            seed = _checks.optional_seed(self.random_state, "random_state") or 0
        first = None if currstate is None else _checks.whole(currstate, "currstate")
        return self._core_model().sample(n, seed, first)

    def get_stationary_distribution(self) -> npt.NDArray[np.float64]:
        """The stationary distribution ``pi = pi A`` of ``transmat_``.

        Returns
        -------
        ndarray, shape (n,)
            The left eigenvector of the eigenvalue nearest 1, normalised to sum 1 (as
            hmmlearn).
        """
        if not hasattr(self, "transmat_"):
            raise NotFittedError(
                f"{type(self).__name__} is not fitted: call fit() or set transmat_"
            )
        values, vectors = np.linalg.eig(np.asarray(self.transmat_, dtype=np.float64).T)
        v = np.real(vectors[:, np.argmin(np.abs(values - 1.0))])
        return np.asarray(v / v.sum(), dtype=np.float64)


class GaussianHMM(GMMHMM):
    """A :class:`GMMHMM` with one Gaussian per state (``n_mix=1``), with hmmlearn
    ``GaussianHMM``'s covariance conventions.

    The priors take hmmlearn ``GaussianHMM``'s shapes: ``means_prior`` ``(n, F)``,
    ``means_weight`` and ``covars_weight`` ``(n,)``, ``covars_prior`` that of
    ``_covars_`` (all broadcast); by default none (hmmlearn's ``covars_prior`` is 0.01).

    ``covars_`` is set in the shape of ``covariance_type`` — ``"spherical"`` ``(n,)``,
    ``"diag"`` ``(n, F)``, ``"full"`` ``(n, F, F)``, ``"tied"`` ``(F, F)``, one matrix
    shared by all states — and read, as in hmmlearn, as the full matrices ``(n, F, F)``.
    The structure's own array is ``_covars_``. ``means_`` has shape ``(n, F)``.

    Parameters
    ----------
    n_components, covariance_type, min_covar, startprob_prior, transmat_prior
        As in :class:`GMMHMM`.
    algorithm, random_state, n_iter, tol, verbose, implementation
        As in :class:`GMMHMM`.
    means_prior, means_weight, covars_prior, covars_weight : array_like
        In hmmlearn ``GaussianHMM``'s shapes, above.
    params, init_params : str, default "stmc"
        Letters of the groups to train and to initialise (there are no mixture
        weights).
    """

    _learned = ("startprob_", "transmat_", "_means", "_covars_")
    _means: npt.NDArray[np.float64]
    _covars_: npt.NDArray[np.float64]

    def __init__(
        self,
        n_components: int = 1,
        covariance_type: str = "diag",
        min_covar: float = 1e-3,
        startprob_prior: float = 1.0,
        transmat_prior: float = 1.0,
        means_prior: npt.ArrayLike = 0.0,
        means_weight: npt.ArrayLike = 0.0,
        covars_prior: npt.ArrayLike = 0.0,
        covars_weight: npt.ArrayLike = 1.0,
        algorithm: str = "viterbi",
        random_state: int | None = None,
        n_iter: int = 10,
        tol: float = 1e-2,
        params: str = "stmc",
        init_params: str = "stmc",
        verbose: bool = False,
        implementation: str = "log",
    ) -> None:
        super().__init__(
            n_components=n_components,
            n_mix=1,
            covariance_type=covariance_type,
            min_covar=min_covar,
            startprob_prior=startprob_prior,
            transmat_prior=transmat_prior,
            means_prior=means_prior,
            means_weight=means_weight,
            covars_prior=covars_prior,
            covars_weight=covars_weight,
            algorithm=algorithm,
            random_state=random_state,
            n_iter=n_iter,
            tol=tol,
            params=params,
            init_params=init_params,
            verbose=verbose,
            implementation=implementation,
        )

    @property
    def covars_(self) -> npt.NDArray[np.float64]:
        """Covariance matrices ``(n, F, F)`` of the states, whatever the structure."""
        c = self._covars_
        n = int(self.n_components)
        kind = self.covariance_type
        if kind == "spherical":
            return np.asarray(c[:, None, None] * np.eye(self._means.shape[-1])[None], np.float64)
        if kind == "diag":
            return np.asarray(np.stack([np.diag(v) for v in c]), np.float64)
        if kind == "tied":
            return np.array(np.broadcast_to(c, (n, *c.shape)), dtype=np.float64)
        return np.array(c, dtype=np.float64)

    @covars_.setter
    def covars_(self, value: npt.ArrayLike) -> None:
        self._covars_ = np.array(value, dtype=np.float64)

    @property
    def means_(self) -> npt.NDArray[np.float64]:
        """Means ``(n, F)``."""
        return self._means[:, 0, :]

    @means_.setter
    def means_(self, value: npt.ArrayLike) -> None:
        v = np.asarray(value, dtype=np.float64)
        self._means = v[:, None, :] if v.ndim == 2 else v

    def _initial_covars(
        self, Z: npt.NDArray[np.float64], n: int, m: int
    ) -> npt.NDArray[np.float64]:
        # GMMHMM's, without the component axis (tied: one matrix for all states).
        c = super()._initial_covars(Z, n, 1)
        return c[0] if self.covariance_type == "tied" else c[:, 0]

    def _core_covars(self) -> tuple[npt.NDArray[np.float64], str]:
        """``_covars_`` as the core's ``(n, 1, ...)`` array and covariance type."""
        c = self._covars_
        n, f = int(self.n_components), self._means.shape[-1]
        kind = self.covariance_type
        want = {"spherical": (n,), "diag": (n, f), "full": (n, f, f), "tied": (f, f)}[kind]
        if c.shape != want:
            raise InvalidArgumentError(
                f"covars_: expected shape {want} for covariance_type={kind!r}, got {c.shape}"
            )
        if kind == "tied":
            return np.broadcast_to(c, (n, 1, f, f)).copy(), "full"
        return c[:, None], kind

    def _shared_covariance(self) -> bool:
        return self.covariance_type == "tied"

    def _prior_shapes(self, n: int, m: int, f: int) -> dict[str, tuple[int, ...]]:
        covars = {"spherical": (n,), "diag": (n, f), "full": (n, f, f), "tied": (f, f)}
        return {
            "means_prior": (n, f),
            "means_weight": (n,),
            "covars_prior": covars[self.covariance_type],
            "covars_weight": (n,),
        }

    def _prior_to_core(self, name: str, value: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        n = int(self.n_components)
        if name == "covars_prior" and self.covariance_type == "tied":
            return np.broadcast_to(value, (n, 1, *value.shape))
        return value[:, None]

    def _core_model(self) -> _core.Hmm:
        if not all(hasattr(self, a) for a in self._learned):
            return super()._core_model()  # raises NotFittedError naming what is missing
        covars, kind = self._core_covars()
        return _core.Hmm(
            self.startprob_,
            self.transmat_,
            np.ones((self._means.shape[0], 1)),
            self._means,
            covars,
            covariance_type=cast(_Structure, kind),
        )

    def _set_from_core(self, model: _core.Hmm) -> None:
        self.startprob_ = model.startprob
        self.transmat_ = model.transmat
        self._means = model.means
        c = model.covars[:, 0]
        self._covars_ = c[0] if self.covariance_type == "tied" else c

    def _n_parameters(self) -> int:
        n, f = int(self.n_components), self._means.shape[-1]
        start = int(np.count_nonzero(self.startprob_)) - 1
        trans = int(np.sum(np.maximum(np.count_nonzero(self.transmat_, axis=1) - 1, 0)))
        cov = {
            "spherical": n,
            "diag": n * f,
            "full": n * f * (f + 1) // 2,
            "tied": f * (f + 1) // 2,
        }[self.covariance_type]
        return int(start + trans + n * f + cov)


class OnlineDecoder:
    """Streaming class decoder of a fitted :class:`BakisHMM` (see ``BakisHMM.online``).

    Push one observation (probabilities, ``(F,)``) at a time; read the filtered class
    posterior of the last step, and, with ``lag > 0``, the fixed-lag smoothed decision
    about step ``t - lag``.
    """

    def __init__(self, core: _core.OnlineDecoder, classes: Sequence[str]) -> None:
        self._core = core
        self.classes_ = list(classes)

    def push(self, x: npt.ArrayLike) -> tuple[int, str, npt.NDArray[np.float64]] | None:
        """Adds one observation to the stream.

        Parameters
        ----------
        x : array_like, shape (F,)
            The observation (probabilities with ``transform="logit"``). A refused
            observation raises and leaves the decoder as it was.

        Returns
        -------
        tuple of (int, str, ndarray of shape (C,)) or None
            The fixed-lag decision ``(step, class name, class posterior)`` about step
            ``t - lag``, once ``lag`` further observations have arrived; None before.
        """
        d = self._core.push(_checks.reals(x, "x"))
        if d is None:
            return None
        step, cls, post = d
        return step, self.classes_[cls], post

    @property
    def filtered(self) -> npt.NDArray[np.float64]:
        """Filtered class posterior ``P(w_t | o_1..o_t)``, ``(C,)``."""
        return self._core.filtered

    @property
    def filtered_class(self) -> str:
        """Most probable class of the last step."""
        return self.classes_[self._core.filtered_class]

    @property
    def steps(self) -> int:
        """Observations pushed so far."""
        return self._core.steps

    @property
    def log_likelihood(self) -> float:
        """``ln P`` of the observations pushed so far."""
        return self._core.log_likelihood

    @property
    def lag(self) -> int:
        """The smoothing lag (0: filtering only)."""
        return self._core.lag

    def reset(self) -> None:
        """Forgets the stream."""
        self._core.reset()

    def to_json(self) -> str:
        """The stream as a JSON checkpoint: the model and the filter's last ``lag + 1``
        steps, every number written so that it reads back to the same bits.

        Returns
        -------
        str
            A ``sogm.online_decoder`` document (version 1), readable by
            :meth:`from_json` here and ``OnlineDecoder::from_json`` in Rust.
        """
        return self._core.to_json()

    @classmethod
    def from_json(cls, text: str) -> OnlineDecoder:
        """Resumes a stream from :meth:`to_json`'s checkpoint; pushes after it give
        exactly what the original decoder would have given.

        Parameters
        ----------
        text : str
            The checkpoint.

        Returns
        -------
        OnlineDecoder
            At the checkpoint's step, with its model and lag.

        Raises
        ------
        InvalidArgumentError
            Another format, a newer version, an invalid model, or a window that does not
            fit the model, the lag and the step count.
        """
        if not isinstance(text, str):
            raise InvalidArgumentError(f"text: expected a str, got {type(text).__name__}")
        core = _core.OnlineDecoder.from_json(text)
        return cls(core, json.loads(text)["model"]["classes"])

    def __repr__(self) -> str:
        return f"OnlineDecoder(classes={self.classes_!r}, lag={self._core.lag}, steps={self.steps})"


class BakisHMM(GMMHMM):
    """The paper's hierarchical left-right HMM over path classes.

    Each class is a Bakis chain of ``n_states`` states (self, next, and up to ``skip``
    states skipped); the last state of a chain stays with ``1 - exit_prob`` and passes to
    the first state of every other class's chain. Emissions are Gaussian mixtures on the
    logits of the observed probabilities (``transform="logit"``), initialised at the
    hand-chosen ``class_means`` with variance ``init_var`` (the paper: 0.1) and a small
    seeded jitter that breaks the symmetry across a chain's states and components.

    Parameters
    ----------
    classes : sequence of str
        Class names, for example ``("ground", "table", "object")``.
    n_states : int, default 10
        Bakis length ``J`` (states per class).
    n_mix : int, default 1
    skip : int, default 1
        States a transition may skip (1: self, next, skip-one).
    class_means : mapping or array_like, shape (C, F), optional
        Initial mean of each class in observation space (probabilities when
        ``transform="logit"``). Without it, k-means on the data initialises the means and
        clusters are given to classes in the order of their first feature.
    init_var : float, default 0.1
        Initial variance of every component (in the transformed space).
    transform : {"logit", "identity"}, default "logit"
    tie : {"state", "class"}, default "state"
        ``"class"``: all states of a class share one mixture.
    exit_prob : float, default 0.1
        Initial probability of leaving a chain's last state.
    jitter : float, default 0.1
        Scale of the symmetry-breaking noise, in standard deviations ``sqrt(init_var)``.
    eps : float, default 1e-6
        Probabilities are clipped to ``[eps, 1 - eps]`` before the logit.
    min_covar, startprob_prior, transmat_prior, weights_prior, algorithm, random_state,
    n_iter, tol, params, init_params, verbose, implementation
        As in :class:`GMMHMM`.

    Attributes
    ----------
    classes_ : list of str
    state_class_ : ndarray of int, shape (n,)
        The class of every state.
    startprob_, transmat_, weights_, means_, covars_, monitor_
        As in :class:`GMMHMM`; ``means_`` and ``covars_`` live in the transformed space.
    """

    def __init__(
        self,
        classes: Sequence[str] = ("ground", "table", "object"),
        n_states: int = 10,
        n_mix: int = 1,
        skip: int = 1,
        class_means: Any = None,
        init_var: float = 0.1,
        transform: str = "logit",
        tie: str = "state",
        exit_prob: float = 0.1,
        jitter: float = 0.1,
        eps: float = 1e-6,
        min_covar: float = 1e-3,
        startprob_prior: float = 1.0,
        transmat_prior: float = 1.0,
        weights_prior: float = 1.0,
        algorithm: str = "viterbi",
        random_state: int | None = None,
        n_iter: int = 10,
        tol: float = 1e-2,
        params: str = "stmcw",
        init_params: str = "stmcw",
        verbose: bool = False,
        implementation: str = "log",
    ) -> None:
        self.classes = classes
        self.n_states = n_states
        self.skip = skip
        self.class_means = class_means
        self.init_var = init_var
        self.transform = transform
        self.tie = tie
        self.exit_prob = exit_prob
        self.jitter = jitter
        self.eps = eps
        super().__init__(
            n_components=1,
            n_mix=n_mix,
            min_covar=min_covar,
            startprob_prior=startprob_prior,
            transmat_prior=transmat_prior,
            weights_prior=weights_prior,
            algorithm=algorithm,
            random_state=random_state,
            n_iter=n_iter,
            tol=tol,
            params=params,
            init_params=init_params,
            verbose=verbose,
            implementation=implementation,
        )

    @property
    def n_components(self) -> int:
        """Number of states, ``len(classes) * n_states``."""
        return len(self.classes) * int(self.n_states)

    @n_components.setter
    def n_components(self, value: int) -> None:
        pass  # derived from classes and n_states

    @property
    def covariance_type(self) -> str:
        """Always ``"diag"``."""
        return "diag"

    @covariance_type.setter
    def covariance_type(self, value: str) -> None:
        pass

    @property
    def _transform(self) -> Literal["identity", "logit"]:  # type: ignore[override]
        return "logit" if self.transform == "logit" else "identity"

    def _check_hyper(self) -> None:
        names = _checks.names(self.classes, "classes", "class names")
        if len(set(self.classes)) != len(self.classes):
            raise InvalidArgumentError(f"classes: expected unique names, got {self.classes!r}")
        _checks.integer(self.n_states, "n_states", 1, MAX_STATES // len(names) + 1)
        _checks.integer(self.skip, "skip", 0)
        _checks.choice(self.transform, "transform", ("logit", "identity"))
        _checks.choice(self.tie, "tie", ("state", "class"))
        init_var = _checks.number(self.init_var, "init_var")
        exit_prob = _checks.number(self.exit_prob, "exit_prob")
        _checks.number(self.eps, "eps")  # its range is the core's to refuse
        jitter = _checks.number(self.jitter, "jitter")
        if not (np.isfinite(jitter) and jitter >= 0):
            raise InvalidArgumentError(f"jitter: expected a finite number >= 0, got {jitter!r}")
        if not (np.isfinite(init_var) and init_var > 0):
            raise InvalidArgumentError(f"init_var: expected a number > 0, got {self.init_var!r}")
        n_classes = len(self.classes)
        if not (0 <= exit_prob < 1) or (n_classes == 1 and exit_prob != 0):
            raise InvalidArgumentError(
                f"exit_prob: expected 0 <= exit_prob < 1 (0 with one class), got {self.exit_prob!r}"
            )
        super()._check_hyper()

    @property
    def classes_(self) -> list[str]:
        """Class names, in index order."""
        return list(self.classes)

    @property
    def state_class_(self) -> npt.NDArray[np.int64]:
        """The class of every state."""
        return np.repeat(np.arange(len(self.classes)), int(self.n_states)).astype(np.int64)

    def _features(self, X: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return np.asarray(_core.transform(X, self._transform, float(self.eps)))

    def _tie(self) -> list[int] | None:
        return self.state_class_.tolist() if self.tie == "class" else None

    def _initial_model_origin(self) -> str:
        return (
            "the Bakis chains made from class_means, init_var, jitter, exit_prob and skip "
            f"(init_params={self.init_params!r}), or the parameters as set"
        )

    def _class_means(self, Z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Initial class means in the transformed space, ``(C, F)``."""
        f = Z.shape[1]
        c = len(self.classes)
        given = self.class_means
        if given is None:
            rng = np.random.default_rng(self._seed())
            init = Z[rng.choice(Z.shape[0], size=c, replace=Z.shape[0] < c)]
            centres = _core.kmeans(Z, init, 100, 1e-8)[0]  # tolerance relative to spread
            return centres[np.argsort(centres[:, 0], kind="stable")]
        if isinstance(given, dict):
            unknown = sorted(set(given) - set(self.classes))
            missing = [k for k in self.classes if k not in given]
            if unknown or missing:
                raise InvalidArgumentError(
                    f"class_means: expected one mean per class {list(self.classes)}, "
                    f"unknown {unknown}, missing {missing}"
                )
            given = [given[k] for k in self.classes]
        arr = _checks.reals(given, "class_means")
        if arr.shape != (c, f):
            raise InvalidArgumentError(f"class_means: expected shape ({c}, {f}), got {arr.shape}")
        return np.asarray(_core.transform(arr, self._transform, float(self.eps)))

    def _init(self, X: npt.NDArray[np.float64]) -> None:
        c, j, m = len(self.classes), int(self.n_states), int(self.n_mix)
        n = c * j
        Z = self._features(X)
        f = Z.shape[1]
        rng = np.random.default_rng(self._seed())
        if "s" in self.init_params or not hasattr(self, "startprob_"):
            start = np.zeros(n)
            start[::j] = 1.0 / c
            self.startprob_ = start
        if "t" in self.init_params or not hasattr(self, "transmat_"):
            self.transmat_ = bakis_transmat(c, j, int(self.skip) + 1, float(self.exit_prob))
        if "w" in self.init_params or not hasattr(self, "weights_"):
            self.weights_ = np.full((n, m), 1.0 / m)
        if "m" in self.init_params or not hasattr(self, "means_"):
            base = np.repeat(self._class_means(Z), j, axis=0)[:, None, :]
            sd = np.sqrt(float(self.init_var)) * float(self.jitter)
            if self.tie == "class":
                # Tied states share a mixture: jitter the components, not the states.
                noise = np.repeat(rng.normal(0, sd, size=(c, 1, m, f)), j, axis=1)
                noise = noise.reshape(n, m, f)
            else:
                noise = rng.normal(0, sd, size=(n, m, f))
            self.means_ = base + noise
        if "c" in self.init_params or not hasattr(self, "covars_"):
            self.covars_ = np.full((n, m, f), float(self.init_var))

    def _class_model(self) -> _core.ClassModel:
        model = self._core_model()  # checks fitted parameters
        return _core.ClassModel(
            model.startprob,
            model.transmat,
            model.weights,
            model.means,
            model.covars,
            list(self.classes),
            self.state_class_.tolist(),
            transform=self._transform,
            eps=float(self.eps),
        )

    def predict_class_proba(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> npt.NDArray[np.float64]:
        """Class posteriors ``P(w_t = c | X)``: state posteriors summed over each class's
        chain.

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other (probabilities with
            ``transform="logit"``).
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.

        Returns
        -------
        ndarray, shape (n_samples, C)
            Columns in the order of ``classes``; every row sums to 1.
        """
        X = _as_2d(X)
        return self._class_model().class_posteriors(X, _lengths(lengths, X.shape[0]))[1]

    def predict_classes(
        self,
        X: npt.ArrayLike,
        lengths: npt.ArrayLike | None = None,
        algorithm: str | None = None,
    ) -> npt.NDArray[np.int64]:
        """The class of every step.

        Parameters
        ----------
        X : array_like, shape (n_samples, F)
            The observations of all sequences, one after the other (probabilities with
            ``transform="logit"``).
        lengths : array_like of int, shape (n_sequences,), optional
            Length of each sequence (summing to ``n_samples``); one sequence when omitted.
        algorithm : {"viterbi", "map"}, optional
            The estimator's ``algorithm`` when omitted: ``"viterbi"`` takes the classes
            of the most probable state path, ``"map"`` the most probable class of each
            step.

        Returns
        -------
        ndarray of int64, shape (n_samples,)
            Class indices; their names are ``classes_[i]``.
        """
        algorithm = _checks.choice(
            self.algorithm if algorithm is None else algorithm, "algorithm", ("viterbi", "map")
        )
        X = _as_2d(X)
        return self._class_model().decode_classes(
            X, _lengths(lengths, X.shape[0]), algorithm=algorithm
        )

    def online(self, lag: int = 0) -> OnlineDecoder:
        """A streaming decoder of this model, for a controller that decodes while it
        drives.

        Parameters
        ----------
        lag : int, default 0
            Steps of fixed-lag smoothing (0: filtering only).

        Returns
        -------
        OnlineDecoder
            At the start of a stream.
        """
        lag = _checks.integer(lag, "lag", 0)
        return OnlineDecoder(self._class_model().online(lag), self.classes)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Writes the fitted model as a versioned JSON model file (readable in Rust by
        ``sogm_core::hmm::ClassModel::load``), with the hyper-parameters as metadata.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write; every number reads back to the same bits.
        """
        params = self.get_params()
        params["classes"] = list(params["classes"])
        cm = params["class_means"]
        if cm is not None and not isinstance(cm, dict):
            params["class_means"] = np.asarray(cm, dtype=float).tolist()
        elif isinstance(cm, dict):
            params["class_means"] = {k: np.asarray(v, dtype=float).tolist() for k, v in cm.items()}
        meta = {"estimator": "sogm.BakisHMM", "params": params, "sogm_version": _core.__version__}
        if hasattr(self, "monitor_"):
            meta["monitor"] = {
                "history": self.monitor_.history,
                "converged": self.monitor_.converged,
            }
        self._class_model().save(path, json.dumps(meta))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> BakisHMM:
        """Reads a model file written by :meth:`save` (or by Rust).

        Parameters
        ----------
        path : str or os.PathLike
            A ``sogm.class_hmm`` JSON model file.

        Returns
        -------
        BakisHMM
            Fitted, with the hyper-parameters of the file's metadata where it has them.
        """
        core, meta_text = _core.ClassModel.load(path)
        meta = json.loads(meta_text) if meta_text else {}
        params = dict(meta.get("params", {}))
        params["classes"] = tuple(core.classes)
        params["transform"] = core.transform
        params["eps"] = core.eps
        counts = np.bincount(np.asarray(core.state_class))
        if not (counts == counts[0]).all():
            raise InvalidArgumentError(
                "model file: a BakisHMM needs the same number of states per class"
            )
        params["n_states"] = int(counts[0])
        params["n_mix"] = int(core.means.shape[1])
        valid = set(cls._param_names())
        model = cls(**{k: v for k, v in params.items() if k in valid})
        model.startprob_ = core.startprob
        model.transmat_ = core.transmat
        model.weights_ = core.weights
        model.means_ = core.means
        model.covars_ = core.covars
        model.n_features = int(core.means.shape[2])
        if "monitor" in meta:
            model.monitor_ = ConvergenceMonitor(
                float(model.tol),
                int(model.n_iter),
                list(meta["monitor"]["history"]),
                bool(meta["monitor"]["converged"]),
            )
        return model


def bakis_transmat(
    n_classes: int, n_per_class: int, max_jump: int, exit_prob: float
) -> npt.NDArray[np.float64]:
    """The hierarchical Bakis transition matrix (see :class:`BakisHMM`).

    Parameters
    ----------
    n_classes : int
        Number of classes ``C``, one chain each.
    n_per_class : int
        States per chain ``J``.
    max_jump : int
        A state moves to itself or up to ``max_jump`` states on, equally likely (1: self
        and next; 2: also skip one).
    exit_prob : float
        Probability that a chain's last state passes to the first state of another
        chain (shared equally among them).

    Returns
    -------
    ndarray, shape (C J, C J)
        Row-stochastic; state ``c J + s`` is state ``s`` of class ``c``.
    """
    n_classes = _checks.integer(n_classes, "n_classes", 1)
    n_per_class = _checks.integer(n_per_class, "n_per_class", 1)
    max_jump = _checks.integer(max_jump, "max_jump", 1)
    exit_prob = _checks.number(exit_prob, "exit_prob")
    if not 0 <= exit_prob < 1:
        raise InvalidArgumentError(f"exit_prob: expected 0 <= exit_prob < 1, got {exit_prob!r}")
    n = n_classes * n_per_class
    if n > MAX_STATES:
        raise InvalidArgumentError(
            f"n_classes * n_per_class: expected at most {MAX_STATES} states (an "
            f"(n, n) matrix of float64), got {n_classes} * {n_per_class} = {n}"
        )
    t = np.zeros((n, n))
    for c in range(n_classes):
        b = c * n_per_class
        for s in range(n_per_class - 1):
            last = min(s + max_jump, n_per_class - 1)
            t[b + s, b + s : b + last + 1] = 1.0 / (last - s + 1)
        end = b + n_per_class - 1
        t[end, end] = 1.0 - exit_prob if n_classes > 1 else 1.0
        for o in range(n_classes):
            if o != c and exit_prob > 0:
                t[end, o * n_per_class] = exit_prob / (n_classes - 1)
    return t
