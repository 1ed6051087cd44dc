//! `sogm._core.slic`: multi-channel SLIC.

use crate::convert;
use crate::errors::{invalid_argument, supercell_error};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use sogm_core::supercell::{SlicInput, SlicParams, slic as core_slic};

/// SLIC over an ``(H, W, C)`` float image (see ``sogm.slic`` for the parameters).
///
/// Returns
/// -------
/// labels : numpy.ndarray
///     ``(H, W)`` int64, ``0..L`` and ``-1`` for masked cells.
/// iterations : int
#[pyfunction]
#[pyo3(signature = (image, n_segments, compactness, max_num_iter, spacing, feature_weights, slic_zero, enforce_connectivity, min_size_factor, max_size_factor, tol, mask, sigma = (0.0, 0.0), convert2lab = false, subsample_stride = 1))]
#[allow(clippy::too_many_arguments)]
pub fn slic<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::integer)] n_segments: i64,
    #[pyo3(from_py_with = convert::real)] compactness: f64,
    #[pyo3(from_py_with = convert::wide_integer)] max_num_iter: i128,
    #[pyo3(from_py_with = convert::real_pair)] spacing: (f64, f64),
    feature_weights: Option<Vec<f64>>,
    #[pyo3(from_py_with = convert::flag)] slic_zero: bool,
    #[pyo3(from_py_with = convert::flag)] enforce_connectivity: bool,
    #[pyo3(from_py_with = convert::real)] min_size_factor: f64,
    #[pyo3(from_py_with = convert::real)] max_size_factor: f64,
    #[pyo3(from_py_with = convert::real)] tol: f64,
    mask: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = convert::real_pair)] sigma: (f64, f64),
    #[pyo3(from_py_with = convert::flag)] convert2lab: bool,
    #[pyo3(from_py_with = convert::wide_integer)] subsample_stride: i128,
) -> PyResult<(Bound<'py, PyArray2<i64>>, usize)> {
    let max_num_iter = convert::count(max_num_iter, "max_num_iter")?;
    let subsample_stride = usize::try_from(subsample_stride)
        .ok()
        .filter(|&s| s >= 1)
        .ok_or_else(|| {
            invalid_argument(format!(
                "subsample_stride: expected an integer >= 1, got {subsample_stride}"
            ))
        })?;
    let params = |shape: &[usize]| -> PyResult<(SlicParams, [usize; 3], Option<Vec<bool>>)> {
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
            feature_weights: feature_weights.clone(),
            slic_zero,
            enforce_connectivity,
            min_size_factor,
            max_size_factor,
            tol,
            subsample_stride,
            sigma: [sigma.0, sigma.1],
            convert2lab,
        };
        Ok((params, [h, w, c], mask))
    };
    let seg = if convert2lab || sigma.0 > 0.0 || sigma.1 > 0.0 {
        // Colour conversion and smoothing take longer than the GIL should be held: a
        // copy of the image, and everything without the GIL.
        let (v, shape) = convert::floats(image, "image")?;
        let (p, [h, w, c], mask) = params(&shape)?;
        py.detach(|| core_slic(&v, h, w, c, mask.as_deref(), &p))
            .map_err(supercell_error)?
    } else {
        // The image read in place while the GIL is held (checks and single-precision
        // planes, linear passes), the segmentation without it.
        let input = convert::with_floats(image, "image", |v, shape| {
            let (p, [h, w, c], mask) = params(shape)?;
            SlicInput::new(v, h, w, c, mask.as_deref(), &p).map_err(supercell_error)
        })?;
        py.detach(|| input.segment())
    };
    let (h, w) = (seg.height, seg.width);
    let labels: Vec<i64> = seg.labels.iter().map(|&l| l as i64).collect();
    Ok((
        PyArray1::from_vec(py, labels).reshape([h, w])?,
        seg.iterations,
    ))
}

/// An ``(H, W, C)`` float image as a flat vector and its shape.
fn image_arg(obj: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, [usize; 3])> {
    let (v, shape) = convert::floats(obj, "image")?;
    match shape[..] {
        [h, w, c] => Ok((v, [h, w, c])),
        _ => Err(invalid_argument(format!(
            "image: expected an (H, W, C) array, got shape {shape:?}"
        ))),
    }
}

/// Gaussian smoothing of every channel of an ``(H, W, C)`` image, ``sigma = (sigma_y,
/// sigma_x)`` in cells: scipy's ``gaussian_filter`` with ``mode="reflect"`` and
/// ``truncate=4.0`` over the two spatial axes.
#[pyfunction]
pub fn gaussian_filter<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::real_pair)] sigma: (f64, f64),
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let (mut v, [h, w, c]) = image_arg(image)?;
    convert::finite(&v, "image")?;
    py.detach(|| {
        sogm_core::supercell::smoothing::gaussian_filter(&mut v, h, w, c, [sigma.0, sigma.1])
    })
    .map_err(supercell_error)?;
    PyArray1::from_vec(py, v).reshape([h, w, c])
}

/// sRGB ``(H, W, 3)`` in ``[0, 1]`` to CIELAB (D65, 2° observer), as scikit-image's
/// ``rgb2lab``.
#[pyfunction]
pub fn rgb_to_lab<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let (mut v, [h, w, c]) = image_arg(image)?;
    if c != 3 {
        return Err(invalid_argument(format!(
            "image: expected 3 channels (sRGB), got shape ({h}, {w}, {c})"
        )));
    }
    convert::finite(&v, "image")?;
    py.detach(|| sogm_core::supercell::colour::rgb_image_to_lab(&mut v));
    PyArray1::from_vec(py, v).reshape([h, w, c])
}

fn labels_arg(obj: &Bound<'_, PyAny>) -> PyResult<(Vec<i32>, usize, usize)> {
    let (v, shape) = convert::ints(obj, "labels")?;
    if shape.len() != 2 {
        return Err(invalid_argument(format!(
            "labels: expected an (H, W) integer array, got shape {shape:?}"
        )));
    }
    if let Some(&bad) = v.iter().find(|&&l| l < -1 || l > i32::MAX as i64) {
        return Err(invalid_argument(format!(
            "labels: expected labels >= 0 (or -1 outside every supercell), got {bad}"
        )));
    }
    Ok((
        v.into_iter().map(|l| l as i32).collect(),
        shape[0],
        shape[1],
    ))
}

fn features_arg(obj: &Bound<'_, PyAny>, h: usize, w: usize) -> PyResult<(Vec<f64>, usize)> {
    let (v, shape) = convert::floats(obj, "features")?;
    let c = match shape[..] {
        [hh, ww] if (hh, ww) == (h, w) => 1,
        [hh, ww, c] if (hh, ww) == (h, w) => c,
        _ => {
            return Err(invalid_argument(format!(
                "features: expected shape ({h}, {w}, F) like the labels, got {shape:?}"
            )));
        }
    };
    Ok((v, c))
}

/// Statistics of the supercells of ``labels`` over ``features``.
///
/// Returns
/// -------
/// dict
///     ``size (L,)``, ``centroid (L, 2)`` as ``(x, y)`` in cell units, ``mean (L, F)``,
///     ``var (L, F)``, ``bbox (L, 4)`` as ``[ix_min, iy_min, ix_max, iy_max]``,
///     ``adjacency`` (list of lists).
#[pyfunction]
pub fn supercell_stats<'py>(
    py: Python<'py>,
    labels: &Bound<'py, PyAny>,
    features: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let (l, h, w) = labels_arg(labels)?;
    let (f, c) = features_arg(features, h, w)?;
    let s = py
        .detach(|| sogm_core::supercell::SupercellStats::compute(&l, h, w, &f, c))
        .map_err(supercell_error)?;
    let n = s.n_labels;
    let d = pyo3::types::PyDict::new(py);
    d.set_item(
        "size",
        PyArray1::from_vec(py, s.size.iter().map(|&v| v as i64).collect()),
    )?;
    d.set_item(
        "centroid",
        PyArray1::from_vec(py, s.centroid.iter().flatten().copied().collect()).reshape([n, 2])?,
    )?;
    d.set_item("mean", PyArray1::from_vec(py, s.mean).reshape([n, c])?)?;
    d.set_item("var", PyArray1::from_vec(py, s.var).reshape([n, c])?)?;
    d.set_item(
        "bbox",
        PyArray1::from_vec(py, s.bbox.iter().flatten().map(|&v| v as i64).collect())
            .reshape([n, 4])?,
    )?;
    d.set_item("adjacency", s.adjacency)?;
    Ok(d)
}

/// Index of the nearest of ``points`` ``(P, 2)`` for every query ``(Q, 2)``, ``(Q,)`` int64.
#[pyfunction]
pub fn nearest_points<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    queries: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let pts = convert::points(points, "points")?;
    let qs = convert::points(queries, "points")?;
    if pts.is_empty() {
        return Err(invalid_argument(
            "points: expected at least one supercell point, got none",
        ));
    }
    let idx = py.detach(|| {
        let n = pts.len();
        let cloud = sogm_core::supercell::PointCloud::new(pts, (0..n).collect());
        qs.iter()
            .map(|q| cloud.nearest(*q).map_or(-1, |i| i as i64))
            .collect::<Vec<i64>>()
    });
    Ok(PyArray1::from_vec(py, idx))
}

/// Variance-driven refinement; returns new labels ``(H, W)`` int64.
#[pyfunction]
#[pyo3(signature = (labels, features, split_variance = None, merge_difference = None, max_rounds = 8))]
pub fn refine<'py>(
    py: Python<'py>,
    labels: &Bound<'py, PyAny>,
    features: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = convert::optional_real)] split_variance: Option<f64>,
    #[pyo3(from_py_with = convert::optional_real)] merge_difference: Option<f64>,
    #[pyo3(from_py_with = convert::wide_integer)] max_rounds: i128,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let max_rounds = convert::count(max_rounds, "max_rounds")?;
    let (mut l, h, w) = labels_arg(labels)?;
    let (f, c) = features_arg(features, h, w)?;
    let p = sogm_core::supercell::refine::RefineParams {
        split_variance,
        merge_difference,
        max_rounds,
    };
    py.detach(|| sogm_core::supercell::refine::refine(&mut l, h, w, &f, c, &p))
        .map_err(supercell_error)?;
    PyArray1::from_vec(py, l.into_iter().map(|v| v as i64).collect()).reshape([h, w])
}

/// A segmentation quality metric against a ground-truth raster: ``"asa"``, ``"ue"``,
/// ``"boundary_recall"`` (with ``tol``), ``"compactness"`` or ``"explained_variation"``
/// (with ``features``).
#[pyfunction]
#[pyo3(signature = (name, labels, truth = None, features = None, tol = 2))]
pub fn segmentation_metric(
    py: Python<'_>,
    name: &str,
    labels: &Bound<'_, PyAny>,
    truth: Option<&Bound<'_, PyAny>>,
    features: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = convert::wide_integer)] tol: i128,
) -> PyResult<f64> {
    let tol = convert::count(tol, "tol")?;
    use sogm_core::supercell::metrics;
    let (l, h, w) = labels_arg(labels)?;
    let truth_arg = |t: Option<&Bound<'_, PyAny>>| -> PyResult<Vec<i32>> {
        let t = t.ok_or_else(|| {
            invalid_argument(format!("truth: {name} needs a ground-truth raster"))
        })?;
        let (v, shape) = convert::ints(t, "truth")?;
        if shape != [h, w] {
            return Err(invalid_argument(format!(
                "truth: expected shape ({h}, {w}) like the labels, got {shape:?}"
            )));
        }
        Ok(v.into_iter()
            .map(|x| x.clamp(i32::MIN as i64, i32::MAX as i64) as i32)
            .collect())
    };
    let r = match name {
        "asa" => {
            let t = truth_arg(truth)?;
            py.detach(|| metrics::achievable_segmentation_accuracy(&l, &t, h, w))
        }
        "ue" => {
            let t = truth_arg(truth)?;
            py.detach(|| metrics::undersegmentation_error(&l, &t, h, w))
        }
        "boundary_recall" => {
            let t = truth_arg(truth)?;
            py.detach(|| metrics::boundary_recall(&l, &t, h, w, tol))
        }
        "compactness" => py.detach(|| metrics::compactness(&l, h, w)),
        "explained_variation" => {
            let f = features.ok_or_else(|| {
                invalid_argument("features: explained_variation needs the features")
            })?;
            let (f, c) = features_arg(f, h, w)?;
            py.detach(|| metrics::explained_variation(&l, h, w, &f, c))
        }
        other => {
            return Err(invalid_argument(format!("name: unknown metric {other:?}")));
        }
    };
    r.map_err(supercell_error)
}
