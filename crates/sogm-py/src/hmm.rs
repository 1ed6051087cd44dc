//! `sogm._core.Hmm`: a Gaussian-mixture HMM with sparse transitions and an input
//! transform, in hmmlearn's array shapes. The estimators of `sogm.hmm` build one from
//! their attributes for every call.

use crate::convert;
use crate::errors::{IntoPy, invalid_argument};
use crate::watch::Watch;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use sogm_core::hmm::{
    CovarianceType, EmissionPriors, Gmm, Hmm, InputTransform, ParamSet, TrainOptions, Transitions,
};

/// Observations `(n, F)` and states `(n,)`.
type Sample<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<i64>>);
/// Centres `(k, F)`, labels `(N,)`, inertia.
type Clusters<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<i64>>, f64);

/// A Gaussian-mixture HMM with sparse transitions: only the non-zero entries of
/// ``transmat`` are edges, and they alone can change in training.
///
/// Parameters
/// ----------
/// startprob : array_like, shape (n,)
/// transmat : array_like, shape (n, n)
///     Rows sum to 1; zeros are structural.
/// weights : array_like, shape (n, n_mix)
/// means : array_like, shape (n, n_mix, n_features)
/// covars : array_like
///     In hmmlearn's ``GMMHMM`` shape of ``covariance_type``: spherical ``(n, n_mix)``,
///     diag ``(n, n_mix, n_features)``, full ``(n, n_mix, n_features, n_features)``,
///     tied ``(n, n_features, n_features)``.
/// transform : {"identity", "logit"}, default "identity"
///     ``"logit"``: observations are probabilities, modelled on ``logit(clip(p, eps, 1 - eps))``.
/// eps : float, default 1e-6
/// covariance_type : {"spherical", "diag", "full", "tied"}, optional
///     Without it a 3-D ``covars`` is diagonal and a 4-D one full.
#[pyclass(name = "Hmm", module = "sogm._core")]
pub struct PyHmm {
    hmm: Hmm,
    transform: InputTransform,
}

/// Builds the core HMM from hmmlearn-shaped arrays; the non-zero entries of the dense
/// `transmat` are the edges. `covars` has the shape of `covariance_type` (spherical
/// `(n, M)`, diag `(n, M, F)`, full `(n, M, F, F)`, tied `(n, F, F)`); without a type, a
/// 3-D array is diagonal and a 4-D one full.
pub(crate) fn build_hmm(
    startprob: &Bound<'_, PyAny>,
    transmat: &Bound<'_, PyAny>,
    weights: &Bound<'_, PyAny>,
    means: &Bound<'_, PyAny>,
    covars: &Bound<'_, PyAny>,
    covariance_type: Option<&str>,
) -> PyResult<Hmm> {
    let (start, _) = shaped(startprob, "startprob", 1)?;
    let (trans, tshape) = shaped(transmat, "transmat", 2)?;
    let (w, wshape) = shaped(weights, "weights", 2)?;
    let (mu, mshape) = shaped(means, "means", 3)?;
    let (var, cshape) = convert::floats(covars, "covars")?;
    convert::finite(&var, "covars")?;
    let n = start.len();
    let (m, f) = (mshape[1], mshape[2]);
    let kind = match covariance_type {
        Some(text) => CovarianceType::parse(text).py()?,
        None => match cshape.len() {
            3 => CovarianceType::Diag,
            4 => CovarianceType::Full,
            _ => {
                return Err(invalid_argument(format!(
                    "covars: expected shape ({n}, {m}, {f}) (diagonal) or ({n}, {m}, {f}, {f}) (full), got {cshape:?}"
                )));
            }
        },
    };
    let want_c = covars_shape(kind, n, m, f);
    if tshape != [n, n] || wshape != [n, m] || mshape[0] != n || cshape != want_c {
        return Err(invalid_argument(format!(
            "startprob/transmat/weights/means/covars: expected shapes ({n},), ({n}, {n}), ({n}, {m}), ({n}, {m}, {f}), {} ({}); got ({n},), {}, {}, {}, {}",
            convert::shape_text(&want_c),
            kind.as_str(),
            convert::shape_text(&tshape),
            convert::shape_text(&wshape),
            convert::shape_text(&mshape),
            convert::shape_text(&cshape),
        )));
    }
    let edges: Vec<(usize, usize, f64)> = (0..n * n)
        .filter(|&k| trans[k] != 0.0)
        .map(|k| (k / n, k % n, trans[k]))
        .collect();
    let transitions = Transitions::from_edges(n, &edges).py()?;
    let emissions = Gmm::new(kind, n, m, f, w, mu, var).py()?;
    Hmm::new(start, transitions, emissions).py()
}

/// Start probabilities `(n,)`.
pub(crate) fn startprob_array<'py>(py: Python<'py>, hmm: &Hmm) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, hmm.start().to_vec())
}

/// The dense transition matrix `(n, n)`.
pub(crate) fn transmat_array<'py>(
    py: Python<'py>,
    hmm: &Hmm,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = hmm.n_states();
    PyArray1::from_vec(py, hmm.transitions().to_dense()).reshape([n, n])
}

/// Mixture weights `(n, M)`.
pub(crate) fn weights_array<'py>(py: Python<'py>, g: &Gmm) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, g.weights().to_vec()).reshape([g.n_states(), g.n_mix()])
}

/// Means `(n, M, F)`.
pub(crate) fn means_array<'py>(py: Python<'py>, g: &Gmm) -> PyResult<Bound<'py, PyArray3<f64>>> {
    PyArray1::from_vec(py, g.means().to_vec()).reshape([g.n_states(), g.n_mix(), g.n_features()])
}

/// hmmlearn's `GMMHMM` shape of the covariances of `kind`.
fn covars_shape(kind: CovarianceType, n: usize, m: usize, f: usize) -> Vec<usize> {
    match kind {
        CovarianceType::Spherical => vec![n, m],
        CovarianceType::Diag => vec![n, m, f],
        CovarianceType::Full => vec![n, m, f, f],
        CovarianceType::Tied => vec![n, f, f],
    }
}

/// The covariances of `g` in hmmlearn's shape.
pub(crate) fn covars_array<'py>(py: Python<'py>, g: &Gmm) -> PyResult<Bound<'py, PyAny>> {
    let shape = covars_shape(g.covariance_type(), g.n_states(), g.n_mix(), g.n_features());
    Ok(PyArray1::from_vec(py, g.covars().to_vec())
        .reshape(shape)?
        .into_any())
}

pub(crate) fn shaped(
    obj: &Bound<'_, PyAny>,
    name: &str,
    ndim: usize,
) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let (v, shape) = convert::floats(obj, name)?;
    if shape.len() != ndim {
        return Err(invalid_argument(format!(
            "{name}: expected a {ndim}-D array, got shape {shape:?}"
        )));
    }
    convert::finite(&v, name)?;
    Ok((v, shape))
}

/// Splits `(T, F)` row-major data into sequences by `lengths` (all of it when `None`).
fn sequences(
    x: &[f64],
    n_samples: usize,
    n_features: usize,
    lengths: Option<Vec<i64>>,
) -> PyResult<Vec<&[f64]>> {
    let lengths = match lengths {
        None => vec![n_samples as i64],
        Some(l) => l,
    };
    if lengths.is_empty() {
        return Err(invalid_argument(
            "lengths: expected at least one sequence, got none",
        ));
    }
    if let Some(&bad) = lengths.iter().find(|&&l| l <= 0) {
        return Err(invalid_argument(format!(
            "lengths: expected positive sequence lengths, got {bad}"
        )));
    }
    let total: i64 = lengths.iter().sum();
    if total != n_samples as i64 {
        return Err(invalid_argument(format!(
            "lengths: expected lengths summing to len(X) = {n_samples}, got a sum of {total}"
        )));
    }
    let mut out = Vec::with_capacity(lengths.len());
    let mut at = 0usize;
    for l in lengths {
        let l = l as usize;
        out.push(&x[at * n_features..(at + l) * n_features]);
        at += l;
    }
    Ok(out)
}

impl PyHmm {
    /// `X` as a transformed `(T, F)` row-major buffer and its sequences' lengths.
    fn observations(
        &self,
        x: &Bound<'_, PyAny>,
        lengths: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Vec<f64>, usize, Option<Vec<i64>>)> {
        let (v, shape) = convert::floats(x, "X")?;
        let f = self.hmm.emissions().n_features();
        if shape.len() != 2 || shape[1] != f || shape[0] == 0 {
            return Err(invalid_argument(format!(
                "X: expected a non-empty array of shape (n_samples, {f}), got shape {shape:?}"
            )));
        }
        let v = self.transform.apply(&v).py()?.into_owned();
        let lengths = match lengths {
            None => None,
            Some(l) if l.is_none() => None,
            Some(l) => Some(convert::vector(
                convert::ints(l, "lengths")?,
                "lengths",
                None,
            )?),
        };
        Ok((v, shape[0], lengths))
    }
}

#[pymethods]
impl PyHmm {
    #[new]
    #[pyo3(signature = (startprob, transmat, weights, means, covars, transform = "identity", eps = 1e-6, covariance_type = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        startprob: &Bound<'_, PyAny>,
        transmat: &Bound<'_, PyAny>,
        weights: &Bound<'_, PyAny>,
        means: &Bound<'_, PyAny>,
        covars: &Bound<'_, PyAny>,
        transform: &str,
        #[pyo3(from_py_with = convert::real)] eps: f64,
        covariance_type: Option<&str>,
    ) -> PyResult<Self> {
        let hmm = build_hmm(startprob, transmat, weights, means, covars, covariance_type)?;
        let transform = crate::class_model::transform_arg(transform, eps)?;
        Ok(Self { hmm, transform })
    }

    /// Number of states.
    #[getter]
    fn n_states(&self) -> usize {
        self.hmm.n_states()
    }

    /// Start probabilities, ``(n,)``.
    #[getter]
    fn startprob<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::hmm::startprob_array(py, &self.hmm)
    }

    /// Dense transition matrix, ``(n, n)``.
    #[getter]
    fn transmat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::hmm::transmat_array(py, &self.hmm)
    }

    /// Mixture weights, ``(n, n_mix)``.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::hmm::weights_array(py, self.hmm.emissions())
    }

    /// Means, ``(n, n_mix, n_features)``.
    #[getter]
    fn means<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        crate::hmm::means_array(py, self.hmm.emissions())
    }

    /// Covariances, ``(n, n_mix, n_features)`` (diagonal) or ``(n, n_mix, F, F)`` (full).
    #[getter]
    fn covars<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        covars_array(py, self.hmm.emissions())
    }

    /// Summed log-likelihood of the sequences in ``X``.
    #[pyo3(signature = (X, lengths = None))]
    #[allow(non_snake_case)]
    fn score(
        &self,
        py: Python<'_>,
        X: &Bound<'_, PyAny>,
        lengths: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        let (x, t, lengths) = self.observations(X, lengths)?;
        let f = self.hmm.emissions().n_features();
        let seqs = sequences(&x, t, f, lengths)?;
        let hmm = &self.hmm;
        let scores = py.detach(|| hmm.score_sequences(&seqs)).py()?;
        Ok(scores.iter().sum())
    }

    /// Summed log-likelihood and state posteriors ``(T, n)``.
    #[pyo3(signature = (X, lengths = None))]
    #[allow(non_snake_case)]
    fn score_samples<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        lengths: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(f64, Bound<'py, PyArray2<f64>>)> {
        let (x, t, lengths) = self.observations(X, lengths)?;
        let f = self.hmm.emissions().n_features();
        let seqs = sequences(&x, t, f, lengths)?;
        let hmm = &self.hmm;
        let per = py.detach(|| hmm.posteriors_sequences(&seqs)).py()?;
        let ll = per.iter().map(|p| p.log_likelihood).sum();
        let gamma = crate::convert::concat(per.into_iter().map(|p| p.gamma).collect());
        Ok((
            ll,
            PyArray1::from_vec(py, gamma).reshape([t, self.hmm.n_states()])?,
        ))
    }

    /// Viterbi path: summed ``ln P(X, path)`` and the states ``(T,)`` int64.
    #[pyo3(signature = (X, lengths = None))]
    #[allow(non_snake_case)]
    fn viterbi<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        lengths: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(f64, Bound<'py, PyArray1<i64>>)> {
        let (x, t, lengths) = self.observations(X, lengths)?;
        let f = self.hmm.emissions().n_features();
        let seqs = sequences(&x, t, f, lengths)?;
        let hmm = &self.hmm;
        let per = py.detach(|| hmm.viterbi_sequences(&seqs)).py()?;
        let lp = per.iter().map(|(l, _)| l).sum();
        let path: Vec<i64> = per
            .into_iter()
            .flat_map(|(_, p)| p.into_iter().map(|v| v as i64))
            .collect();
        Ok((lp, PyArray1::from_vec(py, path)))
    }

    /// Draws ``n`` observations (after the inverse transform) and their states, seeded;
    /// from state ``currstate`` when it is given, else from the start probabilities.
    #[pyo3(signature = (n, seed, currstate = None))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = convert::wide_integer)] n: i128,
        #[pyo3(from_py_with = convert::wide_integer)] seed: i128,
        #[pyo3(from_py_with = convert::optional_wide_integer)] currstate: Option<i128>,
    ) -> PyResult<Sample<'py>> {
        let (n, seed) = (
            convert::count(n, "n_samples")?,
            convert::seed(seed, "seed")?,
        );
        let first = currstate
            .map(|s| convert::count(s, "currstate"))
            .transpose()?;
        let hmm = &self.hmm;
        let transform = self.transform;
        let (x, states) = py
            .detach(|| {
                let (mut x, s) = hmm.sample_from(n, seed, first)?;
                transform.invert(&mut x);
                Ok::<_, sogm_core::hmm::HmmError>((x, s))
            })
            .map_err(crate::errors::hmm_error)?;
        let f = self.hmm.emissions().n_features();
        let states: Vec<i64> = states.into_iter().map(|s| s as i64).collect();
        Ok((
            PyArray1::from_vec(py, x).reshape([n, f])?,
            PyArray1::from_vec(py, states),
        ))
    }

    /// Baum–Welch over the sequences in ``X``; updates the model in place.
    ///
    /// Returns
    /// -------
    /// history : list of float
    ///     Log-likelihood before each M-step.
    /// converged : bool
    ///     Whether the improvement fell below ``tol``.
    ///
    /// ``shared_covariance=True``: one matrix for every state and component (hmmlearn
    /// ``GaussianHMM``'s ``"tied"``); needs full or tied covariances that are all equal.
    ///
    /// ``means_prior`` ``(n, M, F)``, ``means_weight`` ``(n, M)``, ``covars_prior`` (the
    /// shape of ``covars``) and ``covars_weight`` ``(n, M)`` (tied: ``(n,)``), flattened,
    /// all four or none: MAP updates of the emissions (``sogm_core::hmm::EmissionPriors``).
    ///
    /// ``callback(iteration, log_likelihood)``, if given, is called after each iteration
    /// (counted from 1). An exception it raises, or Ctrl-C, stops the fit after that
    /// iteration and is raised, with the model left as it was.
    #[pyo3(signature = (X, lengths = None, n_iter = 10, tol = 1e-2, params = "stmcw", startprob_prior = 1.0, transmat_prior = 1.0, weights_prior = 1.0, min_covar = 1e-3, tie = None, shared_covariance = false, means_prior = None, means_weight = None, covars_prior = None, covars_weight = None, callback = None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn fit(
        &mut self,
        py: Python<'_>,
        X: &Bound<'_, PyAny>,
        lengths: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = convert::wide_integer)] n_iter: i128,
        #[pyo3(from_py_with = convert::real)] tol: f64,
        params: &str,
        #[pyo3(from_py_with = convert::real)] startprob_prior: f64,
        #[pyo3(from_py_with = convert::real)] transmat_prior: f64,
        #[pyo3(from_py_with = convert::real)] weights_prior: f64,
        #[pyo3(from_py_with = convert::real)] min_covar: f64,
        tie: Option<Vec<usize>>,
        #[pyo3(from_py_with = convert::flag)] shared_covariance: bool,
        means_prior: Option<Vec<f64>>,
        means_weight: Option<Vec<f64>>,
        covars_prior: Option<Vec<f64>>,
        covars_weight: Option<Vec<f64>>,
        callback: Option<Py<PyAny>>,
    ) -> PyResult<(Vec<f64>, bool)> {
        let mut watch = Watch::new(py, callback.as_ref(), "callback")?;
        let (x, t, lengths) = self.observations(X, lengths)?;
        let f = self.hmm.emissions().n_features();
        let seqs = sequences(&x, t, f, lengths)?;
        let opts = TrainOptions {
            n_iter: convert::count(n_iter, "n_iter")?,
            tol,
            params: ParamSet::parse(params).py()?,
            startprob_prior,
            transmat_prior,
            weights_prior,
            min_covar,
            tie,
            shared_covariance,
            priors: match (means_prior, means_weight, covars_prior, covars_weight) {
                (None, None, None, None) => None,
                (
                    Some(means_prior),
                    Some(means_weight),
                    Some(covars_prior),
                    Some(covars_weight),
                ) => Some(EmissionPriors {
                    means_prior,
                    means_weight,
                    covars_prior,
                    covars_weight,
                }),
                _ => {
                    return Err(invalid_argument(
                        "means_prior/means_weight/covars_prior/covars_weight: expected all four or none",
                    ));
                }
            },
        };
        // Train a copy, so that a failure or an interruption leaves the model as it was.
        let mut hmm = self.hmm.clone();
        let report = py.detach(|| {
            hmm.fit_observed(&seqs, &opts, |iteration, log_likelihood| {
                watch.look((iteration, log_likelihood))
            })
        });
        watch.finish()?;
        let report = report.py()?;
        self.hmm = hmm;
        Ok((report.history, report.converged))
    }
}

/// Lloyd's k-means from given initial centres (deterministic).
///
/// Parameters
/// ----------
/// data : array_like, shape (N, F)
/// init : array_like, shape (k, F)
/// max_iter : int
/// relative_tol : float
///     Stop when no centre moves farther than this times the data's spread (the root
///     mean feature variance), so that data in any unit stop alike.
///
/// Returns
/// -------
/// centres : ndarray, shape (k, F)
/// labels : ndarray of int64, shape (N,)
/// inertia : float
#[pyfunction]
pub fn kmeans<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
    init: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::wide_integer)] max_iter: i128,
    #[pyo3(from_py_with = convert::real)] relative_tol: f64,
) -> PyResult<Clusters<'py>> {
    let max_iter = convert::count(max_iter, "max_iter")?;
    let (x, xs) = shaped(data, "data", 2)?;
    let (c, cs) = shaped(init, "init", 2)?;
    if xs[1] != cs[1] || xs[0] == 0 || cs[0] == 0 {
        return Err(invalid_argument(format!(
            "data/init: expected non-empty (N, F) and (k, F) arrays, got {xs:?} and {cs:?}"
        )));
    }
    let r = py
        .detach(|| sogm_core::kmeans::kmeans_relative(&x, xs[1], &c, max_iter, relative_tol))
        .map_err(crate::errors::kmeans_error)?;
    let labels: Vec<i64> = r.labels.iter().map(|&l| l as i64).collect();
    Ok((
        PyArray1::from_vec(py, r.centres).reshape([cs[0], cs[1]])?,
        PyArray1::from_vec(py, labels),
        r.inertia,
    ))
}
