//! `sogm._core.ClassModel` (the path decoder), `sogm._core.OnlineDecoder`, and the input
//! transform as a function.

use crate::convert;
use crate::errors::{IntoPy, invalid_argument};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use sogm_core::hmm::{ClassModel, Decoding, InputTransform, OnlineDecoder};
use std::path::PathBuf;

pub(crate) fn transform_arg(kind: &str, eps: f64) -> PyResult<InputTransform> {
    let t = match kind {
        "identity" => InputTransform::Identity,
        "logit" => InputTransform::Logit { eps },
        other => {
            return Err(invalid_argument(format!(
                "transform: expected \"identity\" or \"logit\", got {other:?}"
            )));
        }
    };
    t.validate().py()?;
    Ok(t)
}

/// Applies an input transform to observations of any shape.
///
/// Parameters
/// ----------
/// X : array_like
/// kind : {"identity", "logit"}
/// eps : float
///     Clipping of probabilities to ``[eps, 1 - eps]`` before the logit.
///
/// Returns
/// -------
/// numpy.ndarray
///     float64, the shape of ``X``.
#[pyfunction]
#[pyo3(signature = (X, kind = "logit", eps = 1e-6))]
#[allow(non_snake_case)]
pub fn transform<'py>(
    py: Python<'py>,
    X: &Bound<'py, PyAny>,
    kind: &str,
    #[pyo3(from_py_with = convert::real)] eps: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let t = transform_arg(kind, eps)?;
    let (v, shape) = convert::floats(X, "X")?;
    let z = t.apply(&v).py()?.into_owned();
    Ok(PyArray1::from_vec(py, z).reshape(shape)?.into_any())
}

/// The path decoder: an HMM whose states belong to classes, with its input transform.
///
/// Parameters
/// ----------
/// startprob, transmat, weights, means, covars : array_like
///     As ``sogm._core.Hmm`` (zeros of ``transmat`` are structural).
/// classes : sequence of str, length C
/// state_class : sequence of int, length n
///     The class of every state.
/// transform : {"identity", "logit"}, default "logit"
/// eps : float, default 1e-6
#[pyclass(name = "ClassModel", module = "sogm._core")]
pub struct PyClassModel {
    inner: ClassModel,
}

impl PyClassModel {
    fn sequences(
        &self,
        x: &Bound<'_, PyAny>,
        lengths: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Vec<f64>, Vec<usize>)> {
        let (v, shape) = convert::floats(x, "X")?;
        let f = self.inner.hmm().emissions().n_features();
        if shape.len() != 2 || shape[1] != f || shape[0] == 0 {
            return Err(invalid_argument(format!(
                "X: expected a non-empty array of shape (n_samples, {f}), got shape {shape:?}"
            )));
        }
        let lens = match lengths {
            Some(l) if !l.is_none() => {
                convert::vector(convert::ints(l, "lengths")?, "lengths", None)?
            }
            _ => vec![shape[0] as i64],
        };
        if lens.is_empty()
            || lens.iter().any(|&l| l <= 0)
            || lens.iter().sum::<i64>() != shape[0] as i64
        {
            return Err(invalid_argument(format!(
                "lengths: expected positive lengths summing to len(X) = {}, got {lens:?}",
                shape[0]
            )));
        }
        Ok((v, lens.into_iter().map(|l| l as usize * f).collect()))
    }
}

/// `x` cut into consecutive pieces of `sizes` values.
fn split<'a>(x: &'a [f64], sizes: &[usize]) -> Vec<&'a [f64]> {
    let mut at = 0;
    sizes
        .iter()
        .map(|&s| {
            at += s;
            &x[at - s..at]
        })
        .collect()
}

#[pymethods]
impl PyClassModel {
    #[new]
    #[pyo3(signature = (startprob, transmat, weights, means, covars, classes, state_class, transform = "logit", eps = 1e-6, covariance_type = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        startprob: &Bound<'_, PyAny>,
        transmat: &Bound<'_, PyAny>,
        weights: &Bound<'_, PyAny>,
        means: &Bound<'_, PyAny>,
        covars: &Bound<'_, PyAny>,
        classes: Vec<String>,
        state_class: Vec<usize>,
        transform: &str,
        #[pyo3(from_py_with = convert::real)] eps: f64,
        covariance_type: Option<&str>,
    ) -> PyResult<Self> {
        let hmm =
            crate::hmm::build_hmm(startprob, transmat, weights, means, covars, covariance_type)?;
        let inner =
            ClassModel::new(hmm, classes, state_class, transform_arg(transform, eps)?).py()?;
        Ok(Self { inner })
    }

    /// Class names.
    #[getter]
    fn classes(&self) -> Vec<String> {
        self.inner.classes().to_vec()
    }

    /// Class of every state.
    #[getter]
    fn state_class(&self) -> Vec<usize> {
        self.inner.state_class().to_vec()
    }

    /// ``"identity"`` or ``"logit"``.
    #[getter]
    fn transform(&self) -> &'static str {
        match self.inner.transform() {
            InputTransform::Identity => "identity",
            InputTransform::Logit { .. } => "logit",
        }
    }

    /// The logit clipping constant (``DEFAULT_EPS`` for the identity transform).
    #[getter]
    fn eps(&self) -> f64 {
        match self.inner.transform() {
            InputTransform::Identity => sogm_core::logodds::DEFAULT_EPS,
            InputTransform::Logit { eps } => eps,
        }
    }

    /// Start probabilities ``(n,)``.
    #[getter]
    fn startprob<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::hmm::startprob_array(py, self.inner.hmm())
    }

    /// Dense transitions ``(n, n)``.
    #[getter]
    fn transmat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::hmm::transmat_array(py, self.inner.hmm())
    }

    /// Mixture weights ``(n, M)``.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::hmm::weights_array(py, self.inner.hmm().emissions())
    }

    /// Means ``(n, M, F)`` in the transformed space.
    #[getter]
    fn means<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        crate::hmm::means_array(py, self.inner.hmm().emissions())
    }

    /// Covariances ``(n, M, F)`` (diagonal) or ``(n, M, F, F)`` (full).
    #[getter]
    fn covars<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::hmm::covars_array(py, self.inner.hmm().emissions())
    }

    /// Summed log-likelihood and class posteriors ``(n_samples, C)``.
    #[pyo3(signature = (X, lengths = None))]
    #[allow(non_snake_case)]
    fn class_posteriors<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        lengths: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(f64, Bound<'py, PyArray2<f64>>)> {
        let (x, sizes) = self.sequences(X, lengths)?;
        let inner = &self.inner;
        let seqs = split(&x, &sizes);
        let per = py.detach(|| inner.class_posteriors_sequences(&seqs)).py()?;
        let ll = per.iter().map(|(l, _)| l).sum();
        let post = convert::concat(per.into_iter().map(|(_, p)| p).collect());
        let c = self.inner.classes().len();
        let rows = post.len() / c;
        Ok((ll, PyArray1::from_vec(py, post).reshape([rows, c])?))
    }

    /// The class of every step, ``(n_samples,)`` int64.
    #[pyo3(signature = (X, lengths = None, algorithm = "viterbi"))]
    #[allow(non_snake_case)]
    fn decode_classes<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        lengths: Option<&Bound<'py, PyAny>>,
        algorithm: &str,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let decoding = match algorithm {
            "viterbi" => Decoding::Viterbi,
            "map" => Decoding::Map,
            other => {
                return Err(invalid_argument(format!(
                    "algorithm: expected \"viterbi\" or \"map\", got {other:?}"
                )));
            }
        };
        let (x, sizes) = self.sequences(X, lengths)?;
        let inner = &self.inner;
        let seqs = split(&x, &sizes);
        let per = py
            .detach(|| inner.decode_classes_sequences(&seqs, decoding))
            .py()?;
        Ok(PyArray1::from_vec(
            py,
            per.into_iter().flatten().map(|c| c as i64).collect(),
        ))
    }

    /// Writes the model file (versioned JSON); ``metadata`` is a JSON text or None.
    #[pyo3(signature = (path, metadata = None))]
    fn save(
        &self,
        #[pyo3(from_py_with = convert::path)] path: PathBuf,
        metadata: Option<&str>,
    ) -> PyResult<()> {
        let meta = match metadata {
            None => None,
            Some(text) => Some(
                serde_json::from_str(text)
                    .map_err(|e| invalid_argument(format!("metadata: expected JSON text: {e}")))?,
            ),
        };
        self.inner.save(&path, meta).py()
    }

    /// Reads a model file: ``(model, metadata JSON text or None)``.
    #[staticmethod]
    fn load(
        #[pyo3(from_py_with = convert::path)] path: PathBuf,
    ) -> PyResult<(Self, Option<String>)> {
        let (inner, meta) = ClassModel::load(&path).map_err(|e| match e {
            sogm_core::hmm::HmmError::Io { path, source } => {
                crate::errors::os_error(&path, &source)
            }
            other => crate::errors::file_format(other.to_string()),
        })?;
        Ok((Self { inner }, meta.map(|m| m.to_string())))
    }

    /// A streaming decoder at the start of a stream; ``lag`` steps of smoothing.
    #[pyo3(signature = (lag = 0))]
    fn online(
        &self,
        #[pyo3(from_py_with = convert::wide_integer)] lag: i128,
    ) -> PyResult<PyOnlineDecoder> {
        Ok(PyOnlineDecoder {
            inner: OnlineDecoder::new(self.inner.clone(), convert::count(lag, "lag")?),
        })
    }
}

/// A lagged decision: step, class, class posterior.
type Decision<'py> = (usize, usize, Bound<'py, PyArray1<f64>>);

/// Streaming decoder: push one observation at a time (see ``ClassModel.online``).
#[pyclass(name = "OnlineDecoder", module = "sogm._core")]
pub struct PyOnlineDecoder {
    inner: OnlineDecoder,
}

#[pymethods]
impl PyOnlineDecoder {
    /// Pushes one observation ``(F,)``; returns ``None`` or the lagged decision
    /// ``(step, class, posterior (C,))`` about step ``t - lag``.
    fn push<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Decision<'py>>> {
        let (v, shape) = convert::floats(x, "x")?;
        if shape.len() != 1 {
            return Err(invalid_argument(format!(
                "x: expected one observation of shape (n_features,), got shape {shape:?}"
            )));
        }
        let d = self.inner.push(&v).py()?;
        Ok(d.map(|d| (d.step, d.class, PyArray1::from_vec(py, d.posterior))))
    }

    /// Filtered class posterior of the last step, ``(C,)``.
    #[getter]
    fn filtered<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.filtered())
    }

    /// Most probable class of the last step (filtered).
    #[getter]
    fn filtered_class(&self) -> usize {
        self.inner.filtered_class()
    }

    /// Observations pushed so far.
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }

    /// The smoothing lag.
    #[getter]
    fn lag(&self) -> usize {
        self.inner.lag()
    }

    /// ``ln P`` of the observations pushed so far.
    #[getter]
    fn log_likelihood(&self) -> f64 {
        self.inner.log_likelihood()
    }

    /// Forgets the stream.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The stream as a JSON checkpoint (model and filter window; see ``from_json``).
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Resumes a stream from ``to_json``'s checkpoint; it continues bit for bit.
    #[staticmethod]
    fn from_json(#[pyo3(from_py_with = convert::text)] text: String) -> PyResult<Self> {
        Ok(Self {
            inner: OnlineDecoder::from_json(&text).py()?,
        })
    }

    /// Pickling goes through ``to_json`` / ``from_json``.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = slf.py().get_type::<Self>().getattr("from_json")?;
        Ok((from_json, (slf.borrow().to_json(),)))
    }

    /// An independent copy of the stream.
    fn __copy__(&self) -> Self {
        Self {
            inner: self.inner.clone(),
        }
    }

    /// An independent copy of the stream (it holds no Python objects).
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.__copy__()
    }
}
