//! `sogm._core.Scene`, `simulate_mapping` and `random_paths`: the AMiRo simulator.

use crate::convert;
use crate::errors::{invalid_argument, os_error, sim_error};
use crate::grid::PySemanticGrid;
use crate::watch::Watch;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sogm_sim::run::{
    MappingParams, random_paths as core_paths, simulate_mapping_cancellable as core_map,
};
use sogm_sim::scene::{Object, Scene, SceneParams};
use sogm_sim::texture::SurfaceTexture;
use sogm_sim::world::World;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

/// A table-top scene: floor, table, objects (see ``sogm.sim``).
#[pyclass(name = "Scene", module = "sogm._core", eq)]
#[derive(Clone, PartialEq)]
pub struct PyScene {
    inner: Scene,
    world: WorldCache,
}

/// The scene's colliders, built by the first ray cast and kept for the next ones (a
/// `Scene` never changes once made); copies of a scene share them.
#[derive(Clone, Default)]
struct WorldCache(Arc<OnceLock<World>>);

impl PartialEq for WorldCache {
    /// A cache is not part of a scene's value: scenes are equal when their contents are.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl PyScene {
    fn new(inner: Scene) -> Self {
        Self {
            inner,
            world: WorldCache::default(),
        }
    }
}

#[pymethods]
impl PyScene {
    /// A random scene from a seed: a table of random size and objects (mugs, boxes,
    /// books) of random kind, size and pose placed by rejection sampling.
    ///
    /// Parameters
    /// ----------
    /// seed : int
    ///     The same seed and parameters give the same scene.
    /// n_objects : int, default 6
    /// table_size : (float, float), default (1.2, 1.8)
    ///     Range of the table's side lengths, metres.
    /// table_height : float, default 0.72
    /// floor_margin : float, default 0.4
    ///     Floor around the table on every side, metres.
    /// clearance : float, default 0.15
    ///     Smallest gap between objects, and between an object and the table edge.
    /// walls : bool, default False
    ///     Walls along the border of the floor square.
    ///
    /// Returns
    /// -------
    /// Scene
    ///
    /// Raises
    /// ------
    /// InvalidArgumentError
    ///     Parameters that are not finite, more than 64 objects, a floor or table larger
    ///     than 100 m (the simulator is a table top), or objects that do not fit.
    #[staticmethod]
    #[pyo3(
        signature = (seed, n_objects = 6, table_size = (1.2, 1.8), table_height = 0.72, floor_margin = 0.4, clearance = 0.15, walls = false),
        text_signature = "(seed, n_objects=6, table_size=(1.2, 1.8), table_height=0.72, floor_margin=0.4, clearance=0.15, walls=False)"
    )]
    fn random(
        #[pyo3(from_py_with = convert::wide_integer)] seed: i128,
        #[pyo3(from_py_with = convert::integer)] n_objects: i64,
        #[pyo3(from_py_with = convert::real_pair)] table_size: (f64, f64),
        #[pyo3(from_py_with = convert::real)] table_height: f64,
        #[pyo3(from_py_with = convert::real)] floor_margin: f64,
        #[pyo3(from_py_with = convert::real)] clearance: f64,
        #[pyo3(from_py_with = convert::flag)] walls: bool,
    ) -> PyResult<Self> {
        if n_objects < 0 {
            return Err(invalid_argument(format!(
                "n_objects: expected a number >= 0, got {n_objects}"
            )));
        }
        let p = SceneParams {
            n_objects: n_objects as usize,
            table_size: [table_size.0, table_size.1],
            table_height,
            floor_margin,
            clearance,
            walls,
        };
        let seed = convert::seed(seed, "seed")?;
        Ok(Self::new(Scene::random(seed, &p).map_err(sim_error)?))
    }

    /// A scene from JSON text (see the format in ``sogm.sim``).
    ///
    /// Parameters
    /// ----------
    /// text : str
    ///     What ``to_json`` writes; text that is not JSON, unknown fields, objects off
    ///     the table or overlapping raise ``InvalidArgumentError``.
    ///
    /// Returns
    /// -------
    /// Scene
    #[staticmethod]
    fn from_json(#[pyo3(from_py_with = convert::text)] text: String) -> PyResult<Self> {
        let scene = Scene::from_json(&text).map_err(|e| invalid_argument(format!("text: {e}")))?;
        Ok(Self::new(scene))
    }

    /// The scene as JSON text.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Reads a scene file.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     A JSON scene file, as ``to_file`` writes it. A file that is no scene raises
    ///     ``FileFormatError`` naming it; one that cannot be read, the ``OSError`` that
    ///     ``open`` would (``FileNotFoundError``, ...).
    ///
    /// Returns
    /// -------
    /// Scene
    #[staticmethod]
    fn from_file(#[pyo3(from_py_with = convert::path)] path: PathBuf) -> PyResult<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| os_error(&name, &e))?;
        let scene = Scene::from_json(&text)
            .map_err(|e| crate::errors::file_format(format!("scene file {name:?}: {e}")))?;
        Ok(Self::new(scene))
    }

    /// Writes the scene file.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     Where to write the scene's JSON (``from_file`` reads it back equal).
    fn to_file(&self, #[pyo3(from_py_with = convert::path)] path: PathBuf) -> PyResult<()> {
        std::fs::write(&path, self.inner.to_json())
            .map_err(|e| os_error(&path.display().to_string(), &e))
    }

    /// Pickles as the scene's JSON text (``from_json`` reads it back equal, to the bit),
    /// so scenes travel to worker processes.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = slf.py().get_type::<Self>().getattr("from_json")?;
        Ok((from_json, (slf.borrow().inner.to_json(),)))
    }

    /// A copy (a scene never changes, so the copy shares the colliders already built).
    fn __copy__(&self) -> Self {
        self.clone()
    }

    /// A copy (the scene holds no Python objects).
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// Number of objects.
    #[getter]
    fn n_objects(&self) -> usize {
        self.inner.objects.len()
    }

    /// The table's centre, size and height, as a dict.
    #[getter]
    fn table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = &self.inner.table;
        let d = PyDict::new(py);
        d.set_item("center", (t.center[0], t.center[1]))?;
        d.set_item("size", (t.size[0], t.size[1]))?;
        d.set_item("height", t.height)?;
        d.set_item("thickness", t.thickness)?;
        Ok(d)
    }

    /// Side lengths ``(x, y)`` in metres of the floor around the table's centre.
    #[getter]
    fn floor(&self) -> (f64, f64) {
        (self.inner.floor[0], self.inner.floor[1])
    }

    /// Whether walls stand along the border of the floor.
    #[getter]
    fn walls(&self) -> bool {
        self.inner.walls
    }

    /// The objects on the table, as dicts with the scene file's keys: ``kind`` (``"mug"``,
    /// ``"box"`` or ``"book"``) and ``center`` ``(x, y)``; a mug's ``radius`` and
    /// ``height``, a box's or book's ``size`` ``(x, y, z)`` and ``yaw`` (metres, radians).
    #[getter]
    fn objects<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .objects
            .iter()
            .map(|o| {
                let d = PyDict::new(py);
                let c = o.center();
                match o {
                    Object::Mug { radius, height, .. } => {
                        d.set_item("kind", "mug")?;
                        d.set_item("center", (c[0], c[1]))?;
                        d.set_item("radius", radius)?;
                        d.set_item("height", height)?;
                    }
                    Object::Box { size, yaw, .. } | Object::Book { size, yaw, .. } => {
                        let kind = if matches!(o, Object::Box { .. }) {
                            "box"
                        } else {
                            "book"
                        };
                        d.set_item("kind", kind)?;
                        d.set_item("center", (c[0], c[1]))?;
                        d.set_item("size", (size[0], size[1], size[2]))?;
                        d.set_item("yaw", yaw)?;
                    }
                }
                Ok(d)
            })
            .collect()
    }

    /// Ground-truth class of world points, top-down: object over table over ground.
    ///
    /// Parameters
    /// ----------
    /// points : array_like of float, shape (n, 2)
    ///     World coordinates ``(x, y)`` in metres.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     ``(n,)`` int64: 0 ground, 1 table, 2 object.
    fn class_at<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let pts = convert::points(points, "points")?;
        let scene = &self.inner;
        let classes = py.detach(|| scene.classes_at(&pts));
        Ok(PyArray1::from_vec(
            py,
            classes.into_iter().map(i64::from).collect(),
        ))
    }

    /// Casts rays through the scene's solids (floor, walls, table top and legs, objects)
    /// as the simulator's sensors do: the first solid along each ray. The first call
    /// builds the scene's colliders (some 35 µs for 20 objects) and the scene keeps
    /// them for the next calls.
    ///
    /// Parameters
    /// ----------
    /// origins : array_like of float, shape (3,) or (n, 3)
    ///     World start ``(x, y, z)`` of every ray in metres (one origin for all of them,
    ///     or one each), every coordinate within ±1 km.
    /// directions : array_like of float, shape (n, 3)
    ///     Non-zero directions (any length).
    /// max_range : float, default 5.0
    ///     Longest ray, metres, at most 1 km.
    ///
    /// Returns
    /// -------
    /// dict of numpy.ndarray
    ///     ``hit`` ``(n,)`` bool, ``distance`` ``(n,)`` metres to the hit (``max_range``
    ///     for a miss), ``point`` ``(n, 3)`` the world point at that distance, ``class``
    ///     ``(n,)`` int64 class of the solid hit (0 ground, 1 table, 2 object; -1 for a
    ///     miss).
    #[pyo3(signature = (origins, directions, max_range = 5.0))]
    fn cast_rays<'py>(
        &self,
        py: Python<'py>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] max_range: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let origins = convert::rows3(origins, "origins", true)?;
        let directions = convert::rows3(directions, "directions", false)?;
        let (scene, world) = (&self.inner, &self.world.0);
        let found = py
            .detach(|| {
                world
                    .get_or_init(|| World::new(scene))
                    .cast_rays(&origins, &directions, max_range)
            })
            .map_err(sim_error)?;
        let n = found.len();
        let (mut hit, mut distance) = (vec![false; n], vec![max_range; n]);
        let (mut point, mut class) = (vec![0.0; 3 * n], vec![-1i64; n]);
        for (i, (f, d)) in found.iter().zip(&directions).enumerate() {
            let o = origins[if origins.len() == 1 { 0 } else { i }];
            let p = match f {
                Some(h) => {
                    hit[i] = true;
                    distance[i] = h.distance;
                    class[i] = i64::from(h.class);
                    h.point
                }
                None => {
                    let norm = d[0].hypot(d[1]).hypot(d[2]);
                    [0, 1, 2].map(|k| o[k] + d[k] / norm * max_range)
                }
            };
            point[3 * i..3 * i + 3].copy_from_slice(&p);
        }
        let out = PyDict::new(py);
        out.set_item("hit", PyArray1::from_vec(py, hit))?;
        out.set_item("distance", PyArray1::from_vec(py, distance))?;
        out.set_item("point", PyArray1::from_vec(py, point).reshape([n, 3])?)?;
        out.set_item("class", PyArray1::from_vec(py, class))?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        let t = &self.inner.table;
        format!(
            "Scene(table {:.2} x {:.2} m at height {:.2} m, {} objects)",
            t.size[0],
            t.size[1],
            t.height,
            self.inner.objects.len()
        )
    }
}

/// Runs a mapping run of the AMiRo over a scene.
///
/// Returns ``(grid, truth, info)``: the SemanticGrid, the ``(H, W)`` uint8 class raster,
/// and a dict with ``poses (T, 3)``, ``duration`` (simulated s) and ``rays``.
#[pyfunction]
#[pyo3(
    signature = (scene, resolution = 0.01, seed = 0, max_duration = 600.0, row_spacing = 0.12, odometry_noise = 0.005, heading_noise = 0.002, camera_calibration_error = (0.01, -0.01), beams = 683, laser_noise = 0.01, hit_rate = 0.85, false_positive_rate = 0.03, texture = None, progress = None),
    text_signature = "(scene, resolution=0.01, seed=0, max_duration=600.0, row_spacing=0.12, odometry_noise=0.005, heading_noise=0.002, camera_calibration_error=(0.01, -0.01), beams=683, laser_noise=0.01, hit_rate=0.85, false_positive_rate=0.03, texture=None, progress=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn simulate_mapping<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = convert::instance::<PyScene>)] scene: PyRef<'py, PyScene>,
    #[pyo3(from_py_with = convert::real)] resolution: f64,
    #[pyo3(from_py_with = convert::wide_integer)] seed: i128,
    #[pyo3(from_py_with = convert::real)] max_duration: f64,
    #[pyo3(from_py_with = convert::real)] row_spacing: f64,
    #[pyo3(from_py_with = convert::real)] odometry_noise: f64,
    #[pyo3(from_py_with = convert::real)] heading_noise: f64,
    #[pyo3(from_py_with = convert::real_pair)] camera_calibration_error: (f64, f64),
    #[pyo3(from_py_with = convert::integer)] beams: i64,
    #[pyo3(from_py_with = convert::real)] laser_noise: f64,
    #[pyo3(from_py_with = convert::real)] hit_rate: f64,
    #[pyo3(from_py_with = convert::real)] false_positive_rate: f64,
    texture: Option<Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(PySemanticGrid, Bound<'py, PyArray2<u8>>, Bound<'py, PyDict>)> {
    let seed = convert::seed(seed, "seed")?;
    if beams <= 0 || beams > 100_000 {
        return Err(invalid_argument(format!(
            "beams: expected 1 to 100000 beams per scan, got {beams}"
        )));
    }
    let mut p = MappingParams {
        resolution,
        seed,
        max_duration,
        row_spacing,
        odometry_noise,
        heading_noise,
        camera_calibration_error: [camera_calibration_error.0, camera_calibration_error.1],
        ..MappingParams::default()
    };
    p.laser.beams = beams as usize;
    // The laser's own check speaks of `noise` among its fields; name the keyword here.
    if !(laser_noise.is_finite() && laser_noise >= 0.0) {
        return Err(invalid_argument(format!(
            "laser_noise: expected a finite range noise >= 0 m, got {laser_noise}"
        )));
    }
    p.laser.noise = laser_noise;
    p.camera.hit_rate = hit_rate;
    p.camera.false_positive_rate = false_positive_rate;
    p.texture = surface_texture(texture.as_ref(), seed)?;
    let scene_inner = scene.inner.clone();
    // Every 50 steps the run looks at Python: a pending signal (Ctrl-C) or an exception
    // of the progress callback stops it, and that exception is raised.
    let mut watch = Watch::new(py, progress.as_ref(), "progress")?;
    let result = py.detach(|| {
        let mut report = |step: usize, steps: usize| {
            if !(step.is_multiple_of(50) || step == steps) {
                return ControlFlow::Continue(());
            }
            watch.look((step, steps))
        };
        core_map(&scene_inner, &p, &mut report)
    });
    watch.finish()?;
    let m = result.map_err(sim_error)?;
    let g = *m.grid.geometry();
    let truth = PyArray1::from_vec(py, m.truth).reshape([g.height, g.width])?;
    let info = PyDict::new(py);
    let poses: Vec<f64> = m.poses.iter().flat_map(|q| [q.x, q.y, q.yaw]).collect();
    info.set_item(
        "poses",
        PyArray1::from_vec(py, poses).reshape([m.poses.len(), 3])?,
    )?;
    info.set_item("duration", m.duration)?;
    info.set_item("rays", m.rays)?;
    Ok((PySemanticGrid::from_core(m.grid), truth, info))
}

/// The table-top texture from a dict of ``fraction``, ``patch_size``, ``anomaly_rate``,
/// ``range_bias`` and ``seed`` (each optional; the seed defaults to the run's).
fn surface_texture(d: Option<&Bound<'_, PyAny>>, run_seed: u64) -> PyResult<SurfaceTexture> {
    let mut t = SurfaceTexture {
        seed: run_seed,
        ..SurfaceTexture::default()
    };
    let Some(d) = d else {
        return Ok(t);
    };
    let d = d.cast::<PyDict>().map_err(|_| {
        crate::errors::argument_type(format!(
            "texture: expected a dict of fraction, patch_size, anomaly_rate, range_bias \
             and seed, got {}",
            convert::type_name(d)
        ))
    })?;
    for (key, value) in d.iter() {
        let key: String = key.extract().map_err(|_| {
            invalid_argument("texture: expected a dict with string keys".to_string())
        })?;
        let number = |v: &Bound<'_, PyAny>| -> PyResult<f64> {
            convert::real(v)
                .map_err(|_| invalid_argument(format!("texture: {key} must be a number, got {v}")))
        };
        match key.as_str() {
            "fraction" => t.fraction = number(&value)?,
            "patch_size" => t.patch_size = number(&value)?,
            "anomaly_rate" => t.anomaly_rate = number(&value)?,
            "range_bias" => t.range_bias = number(&value)?,
            "seed" => {
                t.seed = convert::number::<u64>(&value).map_err(|_| {
                    invalid_argument(format!(
                        "texture: seed must be an integer >= 0, got {value}"
                    ))
                })?
            }
            other => {
                return Err(invalid_argument(format!(
                    "texture: unknown key {other:?}; known keys: fraction, patch_size, \
                     anomaly_rate, range_bias, seed"
                )));
            }
        }
    }
    t.validate().map_err(sim_error)?;
    Ok(t)
}

/// ``n`` random evaluation paths, ``(n, 2, 2)``: start and end point of each.
#[pyfunction]
pub fn random_paths<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = convert::instance::<PyScene>)] scene: PyRef<'py, PyScene>,
    #[pyo3(from_py_with = convert::wide_integer)] n: i128,
    #[pyo3(from_py_with = convert::wide_integer)] seed: i128,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let (n, seed) = (convert::count(n, "n")?, convert::seed(seed, "seed")?);
    let paths = core_paths(&scene.inner, n, seed).map_err(sim_error)?;
    let flat: Vec<f64> = paths
        .iter()
        .flat_map(|p| [p[0][0], p[0][1], p[1][0], p[1][1]])
        .collect();
    PyArray1::from_vec(py, flat).reshape([n, 2, 2])
}
