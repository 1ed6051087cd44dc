//! `sogm._core.slic`: multi-channel SLIC.

use crate::convert;
use crate::errors::invalid_argument;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use sogm_core::supercell::{SlicParams, slic as core_slic};

/// SLIC over an ``(H, W, C)`` float image (see ``sogm.slic`` for the parameters).
///
/// Returns
/// -------
/// labels : numpy.ndarray
///     ``(H, W)`` int64, ``0..L`` and ``-1`` for masked cells.
/// iterations : int
#[pyfunction]
#[pyo3(signature = (image, n_segments, compactness, max_num_iter, spacing, feature_weights, slic_zero, enforce_connectivity, min_size_factor, max_size_factor, tol, mask))]
#[allow(clippy::too_many_arguments)]
pub fn slic<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    n_segments: i64,
    compactness: f64,
    max_num_iter: usize,
    spacing: (f64, f64),
    feature_weights: Option<Vec<f64>>,
    slic_zero: bool,
    enforce_connectivity: bool,
    min_size_factor: f64,
    max_size_factor: f64,
    tol: f64,
    mask: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyArray2<i64>>, usize)> {
    let (v, shape) = convert::floats(image, "image")?;
    if shape.len() != 3 {
        return Err(invalid_argument(format!(
            "image: expected an (H, W, C) array, got shape {shape:?}"
        )));
    }
    let (h, w, c) = (shape[0], shape[1], shape[2]);
    let mask = match mask {
        None => None,
        Some(m) => {
            let (mv, ms) = convert::bools(m, "mask")?;
            if ms != [h, w] {
                return Err(invalid_argument(format!(
                    "mask: expected shape ({h}, {w}) like the image, got {ms:?}"
                )));
            }
            Some(mv)
        }
    };
    if n_segments <= 0 {
        return Err(invalid_argument(format!(
            "n_segments: expected a positive number of segments, got {n_segments}"
        )));
    }
    let params = SlicParams {
        n_segments: n_segments as usize,
        compactness,
        max_num_iter,
        spacing: [spacing.0, spacing.1],
        feature_weights,
        slic_zero,
        enforce_connectivity,
        min_size_factor,
        max_size_factor,
        tol,
    };
    let seg = py
        .detach(|| core_slic(&v, h, w, c, mask.as_deref(), &params))
        .map_err(|e| invalid_argument(e.to_string()))?;
    let labels: Vec<i64> = seg.labels.iter().map(|&l| l as i64).collect();
    Ok((
        PyArray1::from_vec(py, labels).reshape([h, w])?,
        seg.iterations,
    ))
}
