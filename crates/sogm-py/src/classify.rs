//! `sogm._core` functions for scoring decoded classes and the baselines.

use crate::convert;
use crate::errors::{classify_error, invalid_argument};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn classes(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<usize>> {
    let v = convert::vector(convert::ints(obj, name)?, name, None)?;
    v.into_iter()
        .map(|c| {
            usize::try_from(c).map_err(|_| {
                invalid_argument(format!("{name}: expected class indices >= 0, got {c}"))
            })
        })
        .collect()
}

/// Confusion matrix, per-class precision, recall and F1, and macro F1.
#[pyfunction]
pub fn classification_scores<'py>(
    py: Python<'py>,
    truth: &Bound<'py, PyAny>,
    predicted: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::wide_integer)] n_classes: i128,
) -> PyResult<Bound<'py, PyDict>> {
    let n_classes = convert::count(n_classes, "n_classes")?;
    let t = classes(truth, "truth")?;
    let p = classes(predicted, "predicted")?;
    let s = sogm_core::classify::score(&t, &p, n_classes).map_err(classify_error)?;
    let d = PyDict::new(py);
    let conf: Vec<i64> = s.confusion.iter().map(|&v| v as i64).collect();
    d.set_item(
        "confusion",
        numpy::PyArrayMethods::reshape(&PyArray1::from_vec(py, conf), [n_classes, n_classes])?,
    )?;
    d.set_item("precision", PyArray1::from_vec(py, s.precision))?;
    d.set_item("recall", PyArray1::from_vec(py, s.recall))?;
    d.set_item("f1", PyArray1::from_vec(py, s.f1))?;
    d.set_item("macro_f1", s.macro_f1)?;
    Ok(d)
}

/// The majority class of the training labels.
#[pyfunction]
pub fn majority_class(
    train_classes: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = convert::wide_integer)] n_classes: i128,
) -> PyResult<usize> {
    Ok(sogm_core::classify::majority_class(
        &classes(train_classes, "train_classes")?,
        convert::count(n_classes, "n_classes")?,
    ))
}

/// ``n`` classes drawn from the training distribution, seeded.
#[pyfunction]
pub fn stratified_random<'py>(
    py: Python<'py>,
    train_classes: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::wide_integer)] n_classes: i128,
    #[pyo3(from_py_with = convert::wide_integer)] n: i128,
    #[pyo3(from_py_with = convert::wide_integer)] seed: i128,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let n_classes = convert::count(n_classes, "n_classes")?;
    let (n, seed) = (convert::count(n, "n")?, convert::seed(seed, "seed")?);
    let v = sogm_core::classify::stratified_random(
        &classes(train_classes, "train_classes")?,
        n_classes,
        n,
        seed,
    )
    .map_err(classify_error)?;
    Ok(PyArray1::from_vec(
        py,
        v.into_iter().map(|c| c as i64).collect(),
    ))
}
