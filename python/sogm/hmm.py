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
- Only ``covariance_type="diag"`` is implemented so far.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import InvalidArgumentError, SogmError

__all__ = ["GMMHMM", "ConvergenceMonitor", "GaussianHMM", "NotFittedError"]

_LETTERS = "stmcw"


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
        """The hyper-parameters, as given to ``__init__``."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params: Any) -> _Estimator:
        """Sets hyper-parameters; unknown names raise ``InvalidArgumentError``."""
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
    covariance_type : {"diag"}, default "diag"
    min_covar : float, default 1e-3
        Floor of every variance after each M-step.
    startprob_prior, transmat_prior, weights_prior : float, default 1.0
        Dirichlet concentrations (1: no prior).
    algorithm : {"viterbi", "map"}, default "viterbi"
        Decoder used by ``decode`` and ``predict``.
    random_state : int or None
        Seed of the initialisation.
    n_iter : int, default 10
    tol : float, default 1e-2
    params, init_params : str, default "stmcw"
        Parameter groups updated by EM / initialised by ``fit`` (``s`` start, ``t``
        transitions, ``m`` means, ``c`` covariances, ``w`` weights).

    Attributes
    ----------
    startprob_ : ndarray, shape (n,)
    transmat_ : ndarray, shape (n, n)
    weights_ : ndarray, shape (n, M)
    means_ : ndarray, shape (n, M, F)
    covars_ : ndarray, shape (n, M, F)
    monitor_ : ConvergenceMonitor
    n_features : int
    """

    _transform: Literal["identity", "logit"] = "identity"

    def __init__(
        self,
        n_components: int = 1,
        n_mix: int = 1,
        covariance_type: str = "diag",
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
    ) -> None:
        self.n_components = n_components
        self.n_mix = n_mix
        self.covariance_type = covariance_type
        self.min_covar = min_covar
        self.startprob_prior = startprob_prior
        self.transmat_prior = transmat_prior
        self.weights_prior = weights_prior
        self.algorithm = algorithm
        self.random_state = random_state
        self.n_iter = n_iter
        self.tol = tol
        self.params = params
        self.init_params = init_params

    # -- checks ---------------------------------------------------------------------------

    def _check_hyper(self) -> None:
        if not isinstance(self.n_components, (int, np.integer)) or self.n_components < 1:
            raise InvalidArgumentError(
                f"n_components: expected an integer >= 1, got {self.n_components!r}"
            )
        if not isinstance(self.n_mix, (int, np.integer)) or self.n_mix < 1:
            raise InvalidArgumentError(f"n_mix: expected an integer >= 1, got {self.n_mix!r}")
        if self.covariance_type != "diag":
            raise InvalidArgumentError(
                f"covariance_type: expected 'diag' (the only one implemented so far), "
                f"got {self.covariance_type!r}"
            )
        if self.algorithm not in ("viterbi", "map"):
            raise InvalidArgumentError(
                f"algorithm: expected 'viterbi' or 'map', got {self.algorithm!r}"
            )
        for name in ("min_covar", "startprob_prior", "transmat_prior", "weights_prior"):
            value = getattr(self, name)
            if not (
                isinstance(value, (int, float, np.number)) and np.isfinite(value) and value > 0
            ):
                raise InvalidArgumentError(f"{name}: expected a finite number > 0, got {value!r}")
        if not isinstance(self.n_iter, (int, np.integer)) or self.n_iter < 0:
            raise InvalidArgumentError(f"n_iter: expected an integer >= 0, got {self.n_iter!r}")
        _check_letters("params", self.params)
        _check_letters("init_params", self.init_params)

    def _core_model(self) -> _core.Hmm:
        missing = [
            a
            for a in ("startprob_", "transmat_", "weights_", "means_", "covars_")
            if not hasattr(self, a)
        ]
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
        rng = np.random.default_rng(self.random_state)
        if "s" in self.init_params or not hasattr(self, "startprob_"):
            self.startprob_ = np.full(n, 1.0 / n)
        if "t" in self.init_params or not hasattr(self, "transmat_"):
            self.transmat_ = np.full((n, n), 1.0 / n)
        if "w" in self.init_params or not hasattr(self, "weights_"):
            self.weights_ = np.full((n, m), 1.0 / m)
        if "m" in self.init_params or not hasattr(self, "means_"):
            idx = rng.choice(Z.shape[0], size=n * m, replace=Z.shape[0] < n * m)
            centres = _core.kmeans(Z, Z[idx], 100, 1e-8)[0]
            self.means_ = centres.reshape(n, m, f)
        if "c" in self.init_params or not hasattr(self, "covars_"):
            var = Z.var(axis=0) + self.min_covar
            self.covars_ = np.broadcast_to(var, (n, m, f)).copy()

    # -- the estimator API ----------------------------------------------------------------

    def fit(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> GMMHMM:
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
        previous = {
            a: getattr(self, a)
            for a in ("startprob_", "transmat_", "weights_", "means_", "covars_")
            if hasattr(self, a)
        }
        try:
            self._init(X)
            model = self._core_model()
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
            )
        except Exception:
            for a in ("startprob_", "transmat_", "weights_", "means_", "covars_"):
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

    def score(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> float:
        """Summed log-likelihood ``ln P(X)`` of the sequences."""
        X = _as_2d(X)
        return float(self._core_model().score(X, _lengths(lengths, X.shape[0])))

    def score_samples(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> tuple[float, npt.NDArray[np.float64]]:
        """Log-likelihood and state posteriors ``(n_samples, n)``."""
        X = _as_2d(X)
        return self._core_model().score_samples(X, _lengths(lengths, X.shape[0]))

    def predict_proba(
        self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None
    ) -> npt.NDArray[np.float64]:
        """State posteriors ``(n_samples, n)``."""
        return self.score_samples(X, lengths)[1]

    def decode(
        self,
        X: npt.ArrayLike,
        lengths: npt.ArrayLike | None = None,
        algorithm: str | None = None,
    ) -> tuple[float, npt.NDArray[np.int64]]:
        """Most likely states.

        Returns
        -------
        log_prob : float
            ``ln P(X, states)`` for Viterbi; ``ln P(X)`` for ``"map"``.
        states : ndarray of int64, shape (n_samples,)
        """
        algorithm = self.algorithm if algorithm is None else algorithm
        if algorithm not in ("viterbi", "map"):
            raise InvalidArgumentError(f"algorithm: expected 'viterbi' or 'map', got {algorithm!r}")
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
        """Most likely states ``(n_samples,)`` (see ``decode``)."""
        return self.decode(X, lengths)[1]

    def _n_parameters(self) -> int:
        """Free parameters: structural zeros of ``transmat_`` and ``startprob_`` are not."""
        n, m, f = self._core_model().means.shape
        start = int(np.count_nonzero(self.startprob_)) - 1
        trans = int(np.sum(np.maximum(np.count_nonzero(self.transmat_, axis=1) - 1, 0)))
        return int(start + trans + n * (m - 1) + 2 * n * m * f)

    def aic(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> float:
        """Akaike information criterion, ``-2 ln L + 2 k``."""
        return -2 * self.score(X, lengths) + 2 * self._n_parameters()

    def bic(self, X: npt.ArrayLike, lengths: npt.ArrayLike | None = None) -> float:
        """Bayesian information criterion, ``-2 ln L + k ln n_samples``."""
        n_samples = _as_2d(X).shape[0]
        return float(-2 * self.score(X, lengths) + self._n_parameters() * np.log(n_samples))

    def sample(
        self, n_samples: int = 1, random_state: int | None = None
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """Draws a sequence ``(X (n_samples, F), states (n_samples,))``, seeded."""
        if not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
            raise InvalidArgumentError(f"n_samples: expected an integer >= 1, got {n_samples!r}")
        seed = self.random_state if random_state is None else random_state
        seed = 0 if seed is None else int(seed)
        return self._core_model().sample(int(n_samples), seed)


class GaussianHMM(GMMHMM):
    """A :class:`GMMHMM` with one Gaussian per state (``n_mix=1``)."""

    def __init__(
        self,
        n_components: int = 1,
        covariance_type: str = "diag",
        min_covar: float = 1e-3,
        startprob_prior: float = 1.0,
        transmat_prior: float = 1.0,
        algorithm: str = "viterbi",
        random_state: int | None = None,
        n_iter: int = 10,
        tol: float = 1e-2,
        params: str = "stmc",
        init_params: str = "stmc",
    ) -> None:
        super().__init__(
            n_components=n_components,
            n_mix=1,
            covariance_type=covariance_type,
            min_covar=min_covar,
            startprob_prior=startprob_prior,
            transmat_prior=transmat_prior,
            algorithm=algorithm,
            random_state=random_state,
            n_iter=n_iter,
            tol=tol,
            params=params,
            init_params=init_params,
        )

    @property
    def covars_(self) -> npt.NDArray[np.float64]:
        """Diagonal variances ``(n, F)``."""
        return self._covars[:, 0, :]

    @covars_.setter
    def covars_(self, value: npt.ArrayLike) -> None:
        v = np.asarray(value, dtype=np.float64)
        self._covars = v[:, None, :] if v.ndim == 2 else v

    @property
    def means_(self) -> npt.NDArray[np.float64]:
        """Means ``(n, F)``."""
        return self._means[:, 0, :]

    @means_.setter
    def means_(self, value: npt.ArrayLike) -> None:
        v = np.asarray(value, dtype=np.float64)
        self._means = v[:, None, :] if v.ndim == 2 else v

    def _core_model(self) -> _core.Hmm:
        if not hasattr(self, "_means") or not hasattr(self, "_covars"):
            return super()._core_model()  # raises NotFittedError naming what is missing
        if not hasattr(self, "weights_"):
            self.weights_ = np.ones((self._means.shape[0], 1))
        return _core.Hmm(self.startprob_, self.transmat_, self.weights_, self._means, self._covars)
