//! `sogm._core.SemanticGrid` and `sogm._core.InverseSensorModel`.

use crate::convert;
use crate::errors::{IntoPy, argument_type, invalid_argument};
use numpy::ndarray::{ArrayView3, ShapeBuilder};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use sogm_core::grid::raycast::{RayCast, RayCastParams};
use sogm_core::grid::ros::{self, MapMode};
use sogm_core::grid::{GridGeometry, InverseSensorModel, Layer, LayerModel, SemanticGrid};
use std::path::PathBuf;

/// An inverse sensor model: the log-odds a ray adds to the cells it passes and to the
/// cell where it hit something.
///
/// Parameters
/// ----------
/// pass_log_odds : float
///     Log-odds added to every cell a ray passes (usually negative).
/// hit_log_odds : float
///     Log-odds added to the end cell of a ray that hit something (usually positive).
#[pyclass(
    name = "InverseSensorModel",
    module = "sogm._core",
    frozen,
    eq,
    from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PyInverseSensorModel {
    inner: InverseSensorModel,
}

#[pymethods]
impl PyInverseSensorModel {
    #[new]
    fn new(
        #[pyo3(from_py_with = convert::real)] pass_log_odds: f64,
        #[pyo3(from_py_with = convert::real)] hit_log_odds: f64,
    ) -> PyResult<Self> {
        for (name, value) in [
            ("pass_log_odds", pass_log_odds),
            ("hit_log_odds", hit_log_odds),
        ] {
            if !(value as f32).is_finite() {
                return Err(invalid_argument(format!(
                    "{name}: expected a finite log-odds within the range of a 32-bit float, \
                     got {value:?}"
                )));
            }
        }
        Ok(Self {
            inner: InverseSensorModel::new(pass_log_odds as f32, hit_log_odds as f32).py()?,
        })
    }

    /// A model from the probabilities ``p(occupied | pass)`` and ``p(occupied | hit)``.
    ///
    /// Parameters
    /// ----------
    /// p_pass, p_hit : float
    ///     Probabilities strictly between 0 and 1 (OctoMap's defaults: 0.4 and 0.7).
    #[staticmethod]
    fn from_probabilities(
        #[pyo3(from_py_with = convert::real)] p_pass: f64,
        #[pyo3(from_py_with = convert::real)] p_hit: f64,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: InverseSensorModel::from_probabilities(p_pass, p_hit).py()?,
        })
    }

    /// Log-odds added to a passed cell.
    #[getter]
    fn pass_log_odds(&self) -> f32 {
        self.inner.pass
    }

    /// Log-odds added to a hit cell.
    #[getter]
    fn hit_log_odds(&self) -> f32 {
        self.inner.hit
    }

    fn __repr__(&self) -> String {
        format!(
            "InverseSensorModel(pass_log_odds={}, hit_log_odds={})",
            self.inner.pass, self.inner.hit
        )
    }

    /// Pickles as the constructor call with the two log-odds.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> (Bound<'py, PyAny>, (f32, f32)) {
        let m = slf.get().inner;
        (slf.get_type().into_any(), (m.pass, m.hit))
    }
}

/// ``nav_msgs/OccupancyGrid`` values for every cell of `grid`: `(H * W,)` or `(H, W)`
/// integers in `-1..=100`.
fn occupancy_arg(grid: &SemanticGrid, data: &Bound<'_, PyAny>) -> PyResult<Vec<i8>> {
    let (v, shape) = convert::ints(data, "data")?;
    let g = grid.geometry();
    if shape != [g.width * g.height] && shape != [g.height, g.width] {
        return Err(invalid_argument(format!(
            "data: expected ({},) or ({}, {}) values, row-major from the origin cell, got shape {}",
            g.width * g.height,
            g.height,
            g.width,
            convert::shape_text(&shape)
        )));
    }
    if let Some(i) = v.iter().position(|x| !(-1..=100).contains(x)) {
        return Err(invalid_argument(format!(
            "data: expected -1 (unknown) or 0..100, got {} at index {i}",
            v[i]
        )));
    }
    Ok(v.into_iter().map(|x| x as i8).collect())
}

/// A semantic occupancy grid map: one log-odds layer per classifier over a regular grid.
///
/// Arrays are row-major ``(H, W, N)``, channel-last; cell ``(0, 0)`` lies at ``origin``
/// and ``ix = floor((x - origin_x) / resolution)``.
///
/// Parameters
/// ----------
/// width, height : int
///     Number of cells along x and y (both >= 1).
/// resolution : float
///     Cell edge length in metres (> 0).
/// origin : (float, float), default (0.0, 0.0)
///     World coordinates of the lower-left corner of cell ``(0, 0)``.
/// layers : sequence of str, default ("anomaly", "corner", "obstacle")
///     Unique layer names.
/// clamp : (float, float) or sequence of (float, float), default (-2.0, 3.5)
///     Log-odds clamping bounds, one pair for every layer or one pair per layer
///     (``min < 0 < max``). The defaults are OctoMap's.
#[pyclass(name = "SemanticGrid", module = "sogm._core", eq)]
#[derive(PartialEq)]
pub struct PySemanticGrid {
    inner: SemanticGrid,
}

/// A layer given by name or index.
fn layer_arg(grid: &SemanticGrid, layer: &Bound<'_, PyAny>) -> PyResult<usize> {
    if let Ok(name) = layer.extract::<String>() {
        return grid.layer_index(&name).py();
    }
    if let Ok(index) = convert::integer(layer) {
        let n = grid.n_layers() as i64;
        if (0..n).contains(&index) {
            return Ok(index as usize);
        }
        return Err(crate::errors::grid_error(
            sogm_core::grid::GridError::LayerIndexOutOfRange {
                index: index.max(0) as usize,
                n_layers: n as usize,
            },
        ));
    }
    Err(argument_type(format!(
        "layer: expected a layer name (str) or index (int), got {}",
        layer.get_type().name()?
    )))
}

fn layers_arg(layers: &Bound<'_, PyAny>, clamp: &Bound<'_, PyAny>) -> PyResult<Vec<Layer>> {
    if layers.is_instance_of::<pyo3::types::PyString>() {
        return Err(argument_type(
            "layers: expected a sequence of layer names, got a single str",
        ));
    }
    let names: Vec<String> = layers
        .extract()
        .map_err(|_| argument_type("layers: expected a sequence of layer names (str)"))?;
    let (bounds, shape) = convert::floats(clamp, "clamp")?;
    // Checked here, as given, because a bound beyond a 32-bit float's range becomes
    // infinite and one below its smallest subnormal becomes zero.
    let pair = |lo: f64, hi: f64, layer: &str| -> PyResult<(f32, f32)> {
        let (lo32, hi32) = (lo as f32, hi as f32);
        if lo32.is_finite() && hi32.is_finite() && lo32 < 0.0 && 0.0 < hi32 {
            return Ok((lo32, hi32));
        }
        Err(invalid_argument(format!(
            "clamp: expected finite bounds with min < 0 < max as 32-bit floats \
             (|bound| <= {:e}, and not so small that it rounds to 0), got [{lo:?}, {hi:?}] \
             for layer {layer:?}",
            f32::MAX
        )))
    };
    let pairs: Vec<(f32, f32)> = match shape[..] {
        [2] => {
            let layer = names.first().map_or("", String::as_str);
            vec![pair(bounds[0], bounds[1], layer)?; names.len()]
        }
        [n, 2] if n == names.len() => bounds
            .chunks_exact(2)
            .zip(&names)
            .map(|(c, layer)| pair(c[0], c[1], layer))
            .collect::<PyResult<_>>()?,
        _ => {
            return Err(invalid_argument(format!(
                "clamp: expected (min, max) or an array of shape ({}, 2), got shape {:?}",
                names.len(),
                shape
            )));
        }
    };
    Ok(names
        .into_iter()
        .zip(pairs)
        .map(|(name, (lo, hi))| Layer::with_clamp(name, lo, hi))
        .collect())
}

/// `{layer: InverseSensorModel or (pass, hit)}` into layer models.
fn models_arg(grid: &SemanticGrid, models: &Bound<'_, PyAny>) -> PyResult<Vec<LayerModel>> {
    let dict = models.cast::<PyDict>().map_err(|_| {
        argument_type(
            "models: expected a dict {layer: InverseSensorModel or (pass_log_odds, hit_log_odds)}",
        )
    })?;
    let mut out = Vec::with_capacity(dict.len());
    for (key, value) in dict.iter() {
        let layer = layer_arg(grid, &key)?;
        let key = key.repr()?;
        let model = if let Ok(m) = value.extract::<PyInverseSensorModel>() {
            m.inner
        } else {
            // The same pair as everywhere else: a tuple, list or array of two real
            // numbers, never a bool.
            let (pass, hit) = convert::real_pair(&value).map_err(|_| {
                argument_type(format!(
                    "models[{}]: expected an InverseSensorModel or a (pass_log_odds, \
                     hit_log_odds) pair of real numbers, got {}",
                    key,
                    convert::short_repr(&value)
                ))
            })?;
            InverseSensorModel::new(pass as f32, hit as f32).map_err(|_| {
                invalid_argument(format!(
                    "models[{}]: expected finite pass and hit log-odds (within the range of \
                     a 32-bit float), got ({pass:?}, {hit:?})",
                    key
                ))
            })?
        };
        out.push(LayerModel::new(layer, model));
    }
    Ok(out)
}

fn mode_arg(mode: &str) -> PyResult<MapMode> {
    match MapMode::parse(mode).py()? {
        MapMode::Raw => Err(invalid_argument(
            "mode: expected 'trinary' or 'scale' for export, got 'raw'",
        )),
        m => Ok(m),
    }
}

impl PySemanticGrid {
    /// Wraps a core grid (for the simulator's bindings).
    pub(crate) fn from_core(inner: SemanticGrid) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PySemanticGrid {
    #[new]
    #[pyo3(
        signature = (width, height, resolution, origin = (0.0, 0.0), layers = None, clamp = None),
        text_signature = "(width, height, resolution, origin=(0.0, 0.0), layers=None, clamp=None)"
    )]
    fn new(
        py: Python<'_>,
        #[pyo3(from_py_with = convert::integer)] width: i64,
        #[pyo3(from_py_with = convert::integer)] height: i64,
        #[pyo3(from_py_with = convert::real)] resolution: f64,
        #[pyo3(from_py_with = convert::real_pair)] origin: (f64, f64),
        layers: Option<&Bound<'_, PyAny>>,
        clamp: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        if width < 1 || height < 1 {
            return Err(invalid_argument(format!(
                "width/height: expected at least 1 cell in each direction, got width={width}, height={height}"
            )));
        }
        let default_layers = PyTuple::new(py, sogm_sim::DEFAULT_LAYERS)?;
        let default_clamp = PyTuple::new(
            py,
            [
                sogm_core::grid::DEFAULT_CLAMP_MIN,
                sogm_core::grid::DEFAULT_CLAMP_MAX,
            ],
        )?;
        let layers = layers_arg(
            layers.unwrap_or(default_layers.as_any()),
            clamp.unwrap_or(default_clamp.as_any()),
        )?;
        let geometry = GridGeometry::new(
            width as usize,
            height as usize,
            resolution,
            [origin.0, origin.1],
        )
        .py()?;
        let inner = py.detach(|| SemanticGrid::new(geometry, layers)).py()?;
        Ok(Self { inner })
    }

    /// Number of cells along x.
    #[getter]
    fn width(&self) -> usize {
        self.inner.geometry().width
    }

    /// Number of cells along y.
    #[getter]
    fn height(&self) -> usize {
        self.inner.geometry().height
    }

    /// Cell edge length in metres.
    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.geometry().resolution
    }

    /// World coordinates ``(x, y)`` of the lower-left corner of cell ``(0, 0)``.
    #[getter]
    fn origin(&self) -> (f64, f64) {
        let o = self.inner.geometry().origin;
        (o[0], o[1])
    }

    /// Layer names, in storage order.
    #[getter]
    fn layers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.inner.layer_names())
    }

    /// The array shape ``(H, W, N)``.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        let [h, w, n] = self.inner.shape();
        (h, w, n)
    }

    /// Clamping bounds, ``(N, 2)`` float32: ``[min, max]`` log-odds per layer.
    #[getter]
    fn clamp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let v: Vec<f32> = self
            .inner
            .layers()
            .iter()
            .flat_map(|l| [l.clamp_min, l.clamp_max])
            .collect();
        PyArray1::from_vec(py, v).reshape([self.inner.n_layers(), 2])
    }

    /// The log-odds, ``(H, W, N)`` float32: a zero-copy, read-only view of the grid's
    /// memory. It shows later updates of the grid; copy it to keep a snapshot.
    #[getter]
    fn log_odds(slf: Bound<'_, Self>) -> PyResult<Bound<'_, PyArray3<f32>>> {
        let array = {
            let this = slf.borrow();
            let [h, w, n] = this.inner.shape();
            let view =
                ArrayView3::from_shape((h, w, n).strides((w * n, n, 1)), this.inner.log_odds())
                    .map_err(|e| invalid_argument(e.to_string()))?;
            // SAFETY: the view borrows the grid's log-odds buffer, which lives as long as
            // `slf` (the array's base object) and is never reallocated: no method replaces
            // or resizes it after construction.
            #[allow(unsafe_code)]
            unsafe {
                PyArray3::borrow_from_array(&view, slf.clone().into_any())
            }
        };
        let kwargs = PyDict::new(slf.py());
        kwargs.set_item("write", false)?;
        array.call_method("setflags", (), Some(&kwargs))?;
        Ok(array)
    }

    /// Observation counts, ``(H, W, N)`` uint32 (a copy): updates per cell and layer.
    #[getter]
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u32>>> {
        let [h, w, n] = self.inner.shape();
        PyArray1::from_vec(py, self.inner.counts().to_vec()).reshape([h, w, n])
    }

    /// Whether each cell was observed in any layer, ``(H, W)`` bool.
    #[getter]
    fn observed<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let [h, w, n] = self.inner.shape();
        let v: Vec<bool> = self
            .inner
            .counts()
            .chunks_exact(n)
            .map(|c| c.iter().any(|&x| x > 0))
            .collect();
        PyArray1::from_vec(py, v).reshape([h, w])
    }

    /// Probabilities ``1 / (1 + exp(-L))``.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(H, W, N)`` float64 (a new array).
    fn probabilities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let [h, w, n] = self.inner.shape();
        let inner = &self.inner;
        let v = py.detach(|| inner.probabilities());
        PyArray1::from_vec(py, v).reshape([h, w, n])
    }

    /// Index of the layer called ``name``.
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     A layer name, for example ``"obstacle"``.
    ///
    /// Returns
    /// -------
    /// int
    ///     Its position in ``layers`` (and along the last axis of the arrays); an unknown
    ///     name raises ``UnknownLayerError`` listing the grid's layers.
    fn layer_index(&self, name: &Bound<'_, PyAny>) -> PyResult<usize> {
        let name: String = name.extract().map_err(|_| {
            argument_type(format!(
                "name: expected a layer name (str), got {}",
                convert::type_name(name)
            ))
        })?;
        self.inner.layer_index(&name).py()
    }

    /// Adds log-odds to cells of one layer, clamping and counting each update.
    ///
    /// Parameters
    /// ----------
    /// ix, iy : int or array_like of int, shape (n,)
    ///     Cell columns and rows.
    /// layer : str or int
    ///     Layer name or index.
    /// value : float or array_like of float, shape (n,)
    ///     Log-odds to add (one for all cells, or one per cell). A cell listed twice is
    ///     updated twice, in order.
    fn add_log_odds(
        &mut self,
        py: Python<'_>,
        ix: &Bound<'_, PyAny>,
        iy: &Bound<'_, PyAny>,
        layer: &Bound<'_, PyAny>,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let layer = layer_arg(&self.inner, layer)?;
        let ix = convert::vector(convert::ints(ix, "ix")?, "ix", None)?;
        let iy = convert::vector(convert::ints(iy, "iy")?, "iy", Some(ix.len()))?;
        let values = convert::vector(convert::floats(value, "value")?, "value", None)?;
        let values = convert::broadcast(values, ix.len(), "value")?;
        let values = convert::finite_f32(&values, "value")?;
        let g = self.inner.geometry();
        let (ix, iy) = convert::cells(&ix, &iy, g.width, g.height)?;
        let inner = &mut self.inner;
        py.detach(|| inner.add_log_odds_many(&ix, &iy, layer, &values))
            .py()
    }

    /// Integrates one ray from ``start`` to ``end`` (world coordinates).
    ///
    /// The cells the ray passes get each model's pass log-odds; if ``hit``, the end cell
    /// gets its hit log-odds (a max-range ray leaves its end cell alone). Cells outside
    /// the map are skipped; a hit outside the map is dropped.
    ///
    /// Parameters
    /// ----------
    /// start, end : (float, float)
    ///     World points.
    /// hit : bool
    ///     Whether the ray hit something at ``end``.
    /// models : dict
    ///     ``{layer: InverseSensorModel or (pass_log_odds, hit_log_odds)}``.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``{"passed_cells": int, "hit_cells": int, "dropped_hits": int}``.
    fn integrate_ray<'py>(
        &mut self,
        py: Python<'py>,
        start: &Bound<'py, PyAny>,
        end: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::flag)] hit: bool,
        models: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let start = convert::point(start, "start")?;
        let end = convert::point(end, "end")?;
        let models = models_arg(&self.inner, models)?;
        let inner = &mut self.inner;
        let u = py
            .detach(|| inner.integrate_ray(start, end, hit, &models))
            .py()?;
        update_dict(py, u)
    }

    /// Integrates a scan: rays from ``origin`` to every end point, each cell updated at
    /// most once per scan and a hit winning over a pass (OctoMap's rule).
    ///
    /// Parameters
    /// ----------
    /// origin : (float, float)
    ///     Sensor position in world coordinates.
    /// endpoints : array_like of float, shape (n, 2)
    ///     Measured points in world coordinates.
    /// hits : array_like of bool, shape (n,)
    ///     Whether each ray hit something (False: max-range reading).
    /// models : dict
    ///     ``{layer: InverseSensorModel or (pass_log_odds, hit_log_odds)}``.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``{"passed_cells": int, "hit_cells": int, "dropped_hits": int}``.
    fn integrate_scan<'py>(
        &mut self,
        py: Python<'py>,
        origin: &Bound<'py, PyAny>,
        endpoints: &Bound<'py, PyAny>,
        hits: &Bound<'py, PyAny>,
        models: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let origin = convert::point(origin, "origin")?;
        let ends = convert::points(endpoints, "endpoints")?;
        let hits = convert::vector(convert::bools(hits, "hits")?, "hits", Some(ends.len()))?;
        let models = models_arg(&self.inner, models)?;
        let inner = &mut self.inner;
        let u = py
            .detach(|| inner.integrate_scan(origin, &ends, &hits, &models))
            .py()?;
        update_dict(py, u)
    }

    /// Cells ``(ix, iy)`` of world points: ``floor((p - origin) / resolution)``, not
    /// checked against the map (see ``contains``).
    ///
    /// Parameters
    /// ----------
    /// points : array_like of float, shape (n, 2)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(n, 2)`` int64.
    fn world_to_cell<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let pts = convert::points(points, "points")?;
        let g = *self.inner.geometry();
        let v: Vec<i64> = pts
            .iter()
            .flat_map(|p| {
                let (ix, iy) = g.world_to_cell_unbounded(p[0], p[1]);
                [ix, iy]
            })
            .collect();
        PyArray1::from_vec(py, v).reshape([pts.len(), 2])
    }

    /// World coordinates of cell centres.
    ///
    /// Parameters
    /// ----------
    /// cells : array_like of int, shape (n, 2)
    ///     ``(ix, iy)`` pairs (not checked against the map).
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(n, 2)`` float64.
    fn cell_to_world<'py>(
        &self,
        py: Python<'py>,
        cells: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let v = convert::cell_pairs(cells, "cells")?;
        let g = self.inner.geometry();
        let out: Vec<f64> = v
            .chunks_exact(2)
            .flat_map(|c| g.cell_center(c[0], c[1]))
            .collect();
        PyArray1::from_vec(py, out).reshape([v.len() / 2, 2])
    }

    /// Whether world points lie in the map.
    ///
    /// Parameters
    /// ----------
    /// points : array_like of float, shape (n, 2)
    ///     World coordinates ``(x, y)`` in metres.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(n,)`` bool; cells are half-open, so the right and top edges are outside.
    fn contains<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let pts = convert::points(points, "points")?;
        let g = self.inner.geometry();
        let v: Vec<bool> = pts
            .iter()
            .map(|p| g.world_to_cell(p[0], p[1]).is_some())
            .collect();
        Ok(PyArray1::from_vec(py, v))
    }

    /// Probabilities of every layer at world points.
    ///
    /// Parameters
    /// ----------
    /// points : array_like of float, shape (n, 2)
    ///     World points inside the map.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(n, N)`` float64.
    fn probabilities_at<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = convert::points(points, "points")?;
        let inner = &self.inner;
        let v = py.detach(|| inner.probabilities_at(&pts)).py()?;
        PyArray1::from_vec(py, v).reshape([pts.len(), self.inner.n_layers()])
    }

    /// Probabilities of every layer at many cells (the same values as ``probabilities()``
    /// there, without converting the whole map).
    ///
    /// Parameters
    /// ----------
    /// cells : array_like of int, shape (n, 2)
    ///     ``(ix, iy)`` of each cell (as ``traverse`` returns them).
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(n, N)`` float64.
    fn probabilities_of_cells<'py>(
        &self,
        py: Python<'py>,
        cells: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let v = convert::cell_pairs(cells, "cells")?;
        let (ix, iy): (Vec<i64>, Vec<i64>) = v.chunks_exact(2).map(|c| (c[0], c[1])).unzip();
        let g = self.inner.geometry();
        let (ix, iy) = convert::cells(&ix, &iy, g.width, g.height)?;
        let inner = &self.inner;
        let p = py.detach(|| inner.probabilities_of_cells(&ix, &iy)).py()?;
        PyArray1::from_vec(py, p).reshape([ix.len(), self.inner.n_layers()])
    }

    /// The first occupied cell along each ray, as OctoMap's ``castRay``.
    ///
    /// Parameters
    /// ----------
    /// origins : array_like of float, shape (2,) or (n, 2)
    ///     World start of every ray (one origin for all of them, or one each).
    /// directions : array_like of float, shape (n, 2)
    ///     Non-zero directions (any length).
    /// max_range : float
    ///     Longest ray, metres.
    /// layer : str or int, default "obstacle"
    ///     The layer whose occupancy stops a ray.
    /// threshold : float, default 0.5
    ///     Probability from which a cell is occupied (log-odds at least its logit).
    /// ignore_unknown : bool, default False
    ///     Walk through never-observed cells instead of stopping there.
    ///
    /// Returns
    /// -------
    /// dict of numpy.ndarray
    ///     ``hit`` and ``unknown`` ``(n,)`` bool (a ray stopped at an occupied or an
    ///     unknown cell; neither: free), ``cell`` ``(n, 2)`` int64 ``(ix, iy)`` of that
    ///     cell (-1 when free), ``distance`` ``(n,)`` metres from the origin to where the
    ///     ray enters it (free rays: how far they were checked), ``point`` ``(n, 2)``
    ///     the world point at that distance.
    #[pyo3(signature = (origins, directions, max_range, layer = None, threshold = 0.5, ignore_unknown = false))]
    #[allow(clippy::too_many_arguments)]
    fn cast_rays<'py>(
        &self,
        py: Python<'py>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] max_range: f64,
        layer: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = convert::real)] threshold: f64,
        #[pyo3(from_py_with = convert::flag)] ignore_unknown: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let origins = match convert::floats(origins, "origins")?.1.len() {
            1 => vec![convert::point(origins, "origins")?],
            _ => convert::points(origins, "origins")?,
        };
        let directions = convert::points(directions, "directions")?;
        let layer = match layer {
            Some(l) => layer_arg(&self.inner, l)?,
            None => self.inner.layer_index("obstacle").py()?,
        };
        let params = RayCastParams {
            layer,
            threshold,
            max_range,
            ignore_unknown,
        };
        let inner = &self.inner;
        let found = py
            .detach(|| inner.cast_rays(&origins, &directions, &params))
            .py()?;
        let n = found.len();
        let (mut hit, mut unknown) = (vec![false; n], vec![false; n]);
        let (mut cell, mut distance, mut point) =
            (vec![-1i64; 2 * n], vec![0.0; n], vec![0.0; 2 * n]);
        for (i, f) in found.iter().enumerate() {
            let (c, d) = match *f {
                RayCast::Hit { cell, distance } => {
                    hit[i] = true;
                    (Some(cell), distance)
                }
                RayCast::Unknown { cell, distance } => {
                    unknown[i] = true;
                    (Some(cell), distance)
                }
                RayCast::Free { distance } => (None, distance),
            };
            if let Some((ix, iy)) = c {
                cell[2 * i] = ix as i64;
                cell[2 * i + 1] = iy as i64;
            }
            distance[i] = d;
            let (o, dir) = (
                origins[if origins.len() == 1 { 0 } else { i }],
                directions[i],
            );
            let norm = dir[0].hypot(dir[1]);
            point[2 * i] = o[0] + dir[0] / norm * d;
            point[2 * i + 1] = o[1] + dir[1] / norm * d;
        }
        let out = PyDict::new(py);
        out.set_item("hit", PyArray1::from_vec(py, hit))?;
        out.set_item("unknown", PyArray1::from_vec(py, unknown))?;
        out.set_item("cell", PyArray1::from_vec(py, cell).reshape([n, 2])?)?;
        out.set_item("distance", PyArray1::from_vec(py, distance))?;
        out.set_item("point", PyArray1::from_vec(py, point).reshape([n, 2])?)?;
        Ok(out)
    }

    /// Fuses another grid's evidence into this one (log-odds add, clamped; counts add),
    /// for example the maps of two robots or two runs.
    ///
    /// Parameters
    /// ----------
    /// other : SemanticGrid
    ///     A grid of the same geometry and layers (``GeometryMismatchError`` otherwise,
    ///     and this grid stays as it was). The grid itself counts as a copy of itself:
    ///     ``g.fuse(g)`` doubles its evidence, as ``g.fuse(g.copy())`` does.
    fn fuse(slf: &Bound<'_, Self>, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<()> {
        if other.is(slf) {
            let copy = slf.borrow().inner.clone();
            let inner = &mut slf.borrow_mut().inner;
            return py.detach(|| inner.fuse(&copy)).py();
        }
        let other = other
            .cast::<PySemanticGrid>()
            .map_err(|_| {
                argument_type(format!(
                    "other: expected a SemanticGrid, got {}",
                    convert::type_name(other)
                ))
            })?
            .try_borrow()?;
        let inner = &mut slf.try_borrow_mut()?.inner;
        let other = &other.inner;
        py.detach(|| inner.fuse(other)).py()
    }

    /// A deep copy.
    fn copy(&self) -> Self {
        Self {
            inner: self.inner.clone(),
        }
    }

    /// A copy of a window of cells.
    ///
    /// Parameters
    /// ----------
    /// ix, iy : int
    ///     Lower-left cell of the window.
    /// width, height : int
    ///     Window size in cells; the window must lie inside the map.
    fn crop(
        &self,
        #[pyo3(from_py_with = convert::integer)] ix: i64,
        #[pyo3(from_py_with = convert::integer)] iy: i64,
        #[pyo3(from_py_with = convert::integer)] width: i64,
        #[pyo3(from_py_with = convert::integer)] height: i64,
    ) -> PyResult<Self> {
        if ix < 0 || iy < 0 || width < 1 || height < 1 {
            return Err(invalid_argument(format!(
                "window: expected a non-empty window inside the map, got ix={ix}, iy={iy}, width={width}, height={height}"
            )));
        }
        Ok(Self {
            inner: self
                .inner
                .crop(ix as usize, iy as usize, width as usize, height as usize)
                .py()?,
        })
    }

    /// A copy of any window of this map's cell lattice, which may reach beyond the map
    /// or lie outside it: the window's cells the map does not have are unknown (log-odds
    /// 0, no updates). Every cell keeps its values and its world position, so mapping
    /// into the new grid goes on as in a map that had been that large from the start.
    ///
    /// Parameters
    /// ----------
    /// ix, iy : int
    ///     This map's cell (possibly negative, or beyond its edge) that becomes the new
    ///     grid's cell ``(0, 0)``.
    /// width, height : int
    ///     Window size in cells (both >= 1).
    ///
    /// Returns
    /// -------
    /// SemanticGrid
    ///     The window, with the same resolution, layers and clamps; its origin is the
    ///     corner of cell ``(ix, iy)``. Inside the map it equals ``crop``.
    fn reframe(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = convert::integer)] ix: i64,
        #[pyo3(from_py_with = convert::integer)] iy: i64,
        #[pyo3(from_py_with = convert::integer)] width: i64,
        #[pyo3(from_py_with = convert::integer)] height: i64,
    ) -> PyResult<Self> {
        if width < 1 || height < 1 {
            return Err(invalid_argument(format!(
                "window: expected a window of at least one cell, got width={width}, \
                 height={height}"
            )));
        }
        let inner = &self.inner;
        let grid = py
            .detach(|| inner.reframe(ix, iy, width as usize, height as usize))
            .py()?;
        Ok(Self { inner: grid })
    }

    /// The smallest ``reframe`` of this map that keeps all of it and covers every point
    /// with ``margin`` metres around it: grow the map before a robot drives off it.
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (n, 2)
    ///     World points ``(x, y)`` in metres (for example the robot's position).
    /// margin : float, default 0.0
    ///     Metres around every point (a square), for example the sensor's reach.
    ///
    /// Returns
    /// -------
    /// SemanticGrid
    ///     The grown map; an equal copy if the map already covers them.
    #[pyo3(signature = (points, margin = 0.0))]
    fn grown_to_cover(
        &self,
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = convert::real)] margin: f64,
    ) -> PyResult<Self> {
        let pts = convert::points(points, "points")?;
        let inner = &self.inner;
        let grid = py.detach(|| inner.grown_to_cover(&pts, margin)).py()?;
        Ok(Self { inner: grid })
    }

    /// Saves the grid as a self-describing ``.npz`` file (readable with
    /// ``numpy.load(path, allow_pickle=False)``).
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The file to write: log-odds, counts, geometry, layer names and clamping
    ///     bounds, with a format version; ``load`` reads it back to the same bits.
    fn save(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = convert::path)] path: PathBuf,
    ) -> PyResult<()> {
        let inner = &self.inner;
        py.detach(|| inner.save_npz(&path)).py()
    }

    /// Loads a grid saved by ``save``; refuses truncated, foreign or newer files.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     An ``.npz`` file written by ``save`` (or by ``sogm_core``'s ``save_npz``).
    ///
    /// Returns
    /// -------
    /// SemanticGrid
    #[staticmethod]
    fn load(py: Python<'_>, #[pyo3(from_py_with = convert::path)] path: PathBuf) -> PyResult<Self> {
        let inner = py.detach(|| SemanticGrid::load_npz(&path)).py()?;
        Ok(Self { inner })
    }

    /// The bytes of the ``.npz`` file ``save`` writes (for a database, a socket, or
    /// ``numpy.load(io.BytesIO(data))``).
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let inner = &self.inner;
        let bytes = py
            .detach(|| {
                let mut buffer = std::io::Cursor::new(Vec::new());
                inner.write_npz(&mut buffer).map(|()| buffer.into_inner())
            })
            .py()?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// A grid from the bytes of an ``.npz`` file (see ``to_bytes``); refuses truncated,
    /// foreign or newer data.
    ///
    /// Parameters
    /// ----------
    /// data : bytes
    ///     What ``to_bytes`` returned.
    ///
    /// Returns
    /// -------
    /// SemanticGrid
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<Self> {
        let bytes = data.cast::<PyBytes>().map_err(|_| {
            argument_type(format!(
                "data: expected bytes, got {}",
                data.get_type()
                    .name()
                    .map_or_else(|_| "?".into(), |n| n.to_string())
            ))
        })?;
        let data = bytes.as_bytes();
        let inner = py
            .detach(|| SemanticGrid::read_npz(std::io::Cursor::new(data)))
            .py()?;
        Ok(Self { inner })
    }

    /// Pickling goes through ``to_bytes`` / ``from_bytes`` (never pickled internals).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let from_bytes = py.get_type::<Self>().getattr("from_bytes")?;
        Ok((from_bytes, (slf.borrow().to_bytes(py)?,)))
    }

    /// An independent copy.
    fn __copy__(&self) -> Self {
        Self {
            inner: self.inner.clone(),
        }
    }

    /// An independent copy (the grid holds no Python objects).
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.__copy__()
    }

    /// One layer as ``nav_msgs/OccupancyGrid``.
    ///
    /// Parameters
    /// ----------
    /// layer : str or int
    ///     The layer's name or index.
    ///
    /// Returns
    /// -------
    /// data : numpy.ndarray
    ///     ``(H * W,)`` int8, row-major from the origin cell: -1 unknown, else 0..100.
    /// info : dict
    ///     ``width``, ``height``, ``resolution``, ``origin`` (x, y, yaw).
    fn to_occupancy_grid<'py>(
        &self,
        py: Python<'py>,
        layer: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<i8>>, Bound<'py, PyDict>)> {
        let layer = layer_arg(&self.inner, layer)?;
        let data = self.inner.occupancy_grid_data(layer).py()?;
        let g = self.inner.geometry();
        let info = PyDict::new(py);
        info.set_item("width", g.width)?;
        info.set_item("height", g.height)?;
        info.set_item("resolution", g.resolution)?;
        info.set_item("origin", (g.origin[0], g.origin[1], 0.0))?;
        Ok((PyArray1::from_vec(py, data), info))
    }

    /// Writes one layer as a ROS ``map_server`` pair: the YAML at ``yaml_path`` and a PGM
    /// with the same stem beside it.
    ///
    /// Parameters
    /// ----------
    /// layer : str or int
    /// yaml_path : str or os.PathLike
    /// mode : {"trinary", "scale"}, default "trinary"
    /// occupied_thresh, free_thresh : float, default 0.65, 0.196
    ///     ``map_saver``'s thresholds, ``0 <= free_thresh < occupied_thresh <= 1``.
    #[pyo3(
        signature = (layer, yaml_path, mode = "trinary".to_string(), occupied_thresh = 0.65, free_thresh = 0.196),
        text_signature = "($self, /, layer, yaml_path, mode='trinary', occupied_thresh=0.65, free_thresh=0.196)"
    )]
    fn save_map_server(
        &self,
        py: Python<'_>,
        layer: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = convert::path)] yaml_path: PathBuf,
        #[pyo3(from_py_with = convert::text)] mode: String,
        #[pyo3(from_py_with = convert::real)] occupied_thresh: f64,
        #[pyo3(from_py_with = convert::real)] free_thresh: f64,
    ) -> PyResult<()> {
        let layer = layer_arg(&self.inner, layer)?;
        let mode = mode_arg(&mode)?;
        let inner = &self.inner;
        py.detach(|| inner.save_map_server(layer, &yaml_path, mode, occupied_thresh, free_thresh))
            .py()
    }

    /// Makes a ROS ``map_server`` map (YAML + PGM) the prior of one layer: known cells get
    /// ``logit(occupancy / 100)`` (clipped to ``[eps, 1 - eps]`` and the layer's bounds)
    /// and count as observed once; unknown cells are reset. The map must have this grid's
    /// geometry.
    ///
    /// Parameters
    /// ----------
    /// layer : str or int
    ///     The layer's name or index.
    /// yaml_path : str or os.PathLike
    ///     The map's YAML file; its image is read from beside it.
    /// eps : float, default 1e-6
    ///     Occupancies are clipped to ``[eps, 1 - eps]`` before the logit.
    #[pyo3(
        signature = (layer, yaml_path, eps = sogm_core::logodds::DEFAULT_EPS),
        text_signature = "($self, /, layer, yaml_path, eps=1e-06)"
    )]
    fn set_prior_from_map_server(
        &mut self,
        py: Python<'_>,
        layer: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = convert::path)] yaml_path: PathBuf,
        #[pyo3(from_py_with = convert::real)] eps: f64,
    ) -> PyResult<()> {
        let layer = layer_arg(&self.inner, layer)?;
        let map = py.detach(|| ros::load_map_server(&yaml_path)).py()?;
        self.inner.set_map_server_prior(layer, &map, eps).py()
    }

    /// Makes ``nav_msgs/OccupancyGrid`` data the prior of ``layer``: known cells get the
    /// log-odds of ``value / 100`` (clipped to ``[eps, 1 - eps]`` and the layer's bounds)
    /// and count as observed once; unknown cells (-1) are reset to never observed.
    ///
    /// Parameters
    /// ----------
    /// layer : str or int
    /// data : array_like of int, shape (H * W,) or (H, W)
    ///     Row-major from the origin cell, as ``to_occupancy_grid`` gives it.
    /// eps : float, default 1e-6
    #[pyo3(
        signature = (layer, data, eps = sogm_core::logodds::DEFAULT_EPS),
        text_signature = "($self, /, layer, data, eps=1e-06)"
    )]
    fn set_prior_from_occupancy_grid(
        &mut self,
        layer: &Bound<'_, PyAny>,
        data: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = convert::real)] eps: f64,
    ) -> PyResult<()> {
        let layer = layer_arg(&self.inner, layer)?;
        let occupancy = occupancy_arg(&self.inner, data)?;
        self.inner.set_occupancy_prior(layer, &occupancy, eps).py()
    }

    /// A new grid with the geometry of a ``nav_msgs/OccupancyGrid`` and its data as the
    /// prior of ``layer``.
    ///
    /// Parameters
    /// ----------
    /// data : array_like of int, shape (H * W,) or (H, W)
    /// info : mapping
    ///     ``width``, ``height``, ``resolution`` and ``origin`` ``(x, y)`` or ``(x, y,
    ///     yaw)`` with yaw 0, as ``to_occupancy_grid`` gives it (from a ROS message:
    ///     ``msg.info.width``, ..., ``(msg.info.origin.position.x,
    ///     msg.info.origin.position.y)``).
    /// layer, layers, clamp, eps
    ///     As in ``from_map_server``.
    ///
    /// Returns
    /// -------
    /// SemanticGrid
    #[staticmethod]
    #[pyo3(
        signature = (data, info, layer = "obstacle".to_string(), layers = None, clamp = None, eps = sogm_core::logodds::DEFAULT_EPS),
        text_signature = "(data, info, layer='obstacle', layers=None, clamp=None, eps=1e-06)"
    )]
    fn from_occupancy_grid(
        py: Python<'_>,
        data: &Bound<'_, PyAny>,
        info: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = convert::text)] layer: String,
        layers: Option<&Bound<'_, PyAny>>,
        clamp: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = convert::real)] eps: f64,
    ) -> PyResult<Self> {
        let field = |name: &str| {
            info.get_item(name).map_err(|_| {
                invalid_argument(format!(
                    "info: expected a mapping with width, height, resolution and origin, missing {name:?}"
                ))
            })
        };
        // A field's refusal names the field, as info['width'], and keeps its class.
        let named = |name: &str, e: PyErr| {
            Python::attach(|py| {
                let msg = format!("info[{name:?}]: {}", e.value(py));
                if e.is_instance_of::<pyo3::exceptions::PyTypeError>(py) {
                    argument_type(msg)
                } else {
                    invalid_argument(msg)
                }
            })
        };
        let width = convert::integer(&field("width")?).map_err(|e| named("width", e))?;
        let height = convert::integer(&field("height")?).map_err(|e| named("height", e))?;
        let resolution =
            convert::real(&field("resolution")?).map_err(|e| named("resolution", e))?;
        let origin = convert::vector(
            convert::floats(&field("origin")?, "info['origin']")?,
            "info['origin']",
            None,
        )?;
        let (x, y) = match origin[..] {
            [x, y] | [x, y, 0.0] => (x, y),
            _ => {
                return Err(invalid_argument(format!(
                    "info: expected origin (x, y) or (x, y, 0.0) (sogm grids are axis-aligned), got {origin:?}"
                )));
            }
        };
        let mut grid = Self::new(py, width, height, resolution, (x, y), layers, clamp)?;
        let k = grid.inner.layer_index(&layer).py()?;
        let occupancy = occupancy_arg(&grid.inner, data)?;
        grid.inner.set_occupancy_prior(k, &occupancy, eps).py()?;
        Ok(grid)
    }

    /// A new grid with the geometry of a ROS ``map_server`` map and that map as the prior
    /// of ``layer``.
    ///
    /// Parameters
    /// ----------
    /// yaml_path : str or os.PathLike
    ///     The map's YAML file; its image is read from beside it (an origin with a yaw
    ///     other than 0 is refused).
    /// layer : str, default "obstacle"
    ///     The layer that gets the map as its prior; the others start unobserved.
    /// layers : sequence of str, optional
    ///     The grid's layers (default: anomaly, corner, obstacle); must include ``layer``.
    /// clamp : (float, float) or sequence of them, optional
    ///     Clamping bounds, for all layers or per layer (default OctoMap's).
    /// eps : float, default 1e-6
    ///     Occupancies are clipped to ``[eps, 1 - eps]`` before the logit.
    ///
    /// Returns
    /// -------
    /// SemanticGrid
    #[staticmethod]
    #[pyo3(
        signature = (yaml_path, layer = "obstacle".to_string(), layers = None, clamp = None, eps = sogm_core::logodds::DEFAULT_EPS),
        text_signature = "(yaml_path, layer='obstacle', layers=None, clamp=None, eps=1e-06)"
    )]
    fn from_map_server(
        py: Python<'_>,
        #[pyo3(from_py_with = convert::path)] yaml_path: PathBuf,
        #[pyo3(from_py_with = convert::text)] layer: String,
        layers: Option<&Bound<'_, PyAny>>,
        clamp: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = convert::real)] eps: f64,
    ) -> PyResult<Self> {
        let map = py.detach(|| ros::load_map_server(&yaml_path)).py()?;
        let g = map.geometry;
        let mut grid = Self::new(
            py,
            g.width as i64,
            g.height as i64,
            g.resolution,
            (g.origin[0], g.origin[1]),
            layers,
            clamp,
        )?;
        let k = grid.inner.layer_index(&layer).py()?;
        grid.inner.set_map_server_prior(k, &map, eps).py()?;
        Ok(grid)
    }

    /// The cells a path (polyline of world points) passes, in order, with their distance
    /// along the path.
    ///
    /// Parameters
    /// ----------
    /// path : array_like of float, shape (P, 2)
    ///     World points, all inside the map.
    ///
    /// Returns
    /// -------
    /// cells : numpy.ndarray
    ///     ``(T, 2)`` int64, ``(ix, iy)`` of each step.
    /// distance : numpy.ndarray
    ///     ``(T,)`` float64, metres along the path.
    fn traverse<'py>(
        &self,
        py: Python<'py>,
        path: &Bound<'py, PyAny>,
    ) -> PyResult<PathArrays<'py>> {
        let pts = convert::points(path, "path")?;
        let g = *self.inner.geometry();
        let steps = py
            .detach(|| sogm_core::path::traverse_path(&g, &pts))
            .py()?;
        let t = steps.cells.len();
        let cells: Vec<i64> = steps
            .cells
            .iter()
            .flat_map(|&(x, y)| [x as i64, y as i64])
            .collect();
        Ok((
            PyArray1::from_vec(py, cells).reshape([t, 2])?,
            PyArray1::from_vec(py, steps.distance),
        ))
    }

    fn __repr__(&self) -> String {
        let g = self.inner.geometry();
        format!(
            "SemanticGrid(width={}, height={}, resolution={:?}, origin=({:?}, {:?}), layers={:?})",
            g.width,
            g.height,
            g.resolution,
            g.origin[0],
            g.origin[1],
            self.inner.layer_names()
        )
    }
}

/// Cells `(T, 2)` and distances `(T,)` of a path.
type PathArrays<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray1<f64>>);

fn update_dict(py: Python<'_>, u: sogm_core::grid::ScanUpdate) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("passed_cells", u.passed_cells)?;
    d.set_item("hit_cells", u.hit_cells)?;
    d.set_item("dropped_hits", u.dropped_hits)?;
    Ok(d)
}
