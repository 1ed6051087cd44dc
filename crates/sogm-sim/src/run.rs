//! Mapping runs, the ground-truth raster and evaluation paths.
//!
//! A mapping run drives the robot along the coverage path at 10 Hz; every step the laser
//! scans and the camera detects, and both are integrated into a fresh
//! [`SemanticGrid`] (layers anomaly, corner, obstacle) through the inverse sensor models
//! of [`ism`](crate::ism). The grid covers the floor square at the chosen resolution.
//! With odometry noise, the pose used for mapping drifts from the true pose as a random
//! walk (standard deviation per metre driven and per radian turned), which mis-registers
//! the map as in real mapping. The same seed and parameters give bit-identical grids.

use crate::SimError;
use crate::amiro::{AmiroParams, Pose, coverage_path, follow_for};
use crate::ism::{IsmParams, integrate_camera, integrate_laser};
use crate::scene::{ClassLookup, Scene};
use crate::sensors::{CameraParams, LaserParams};
use crate::texture::SurfaceTexture;
use crate::world::World;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use sogm_core::grid::{GridError, GridGeometry, SemanticGrid};
use std::ops::ControlFlow;

/// The highest control and sensor rate a run accepts, in Hz.
pub const MAX_RATE: f64 = 1000.0;

/// Settings of a mapping run.
///
/// # Example
/// ```
/// use sogm_sim::run::{simulate_mapping, MappingParams};
/// use sogm_sim::scene::{Scene, SceneParams};
/// let scene = Scene::random(2, &SceneParams { n_objects: 1, ..Default::default() })?;
/// let p = MappingParams { resolution: 0.02, max_duration: 3.0, seed: 11, ..Default::default() };
/// let a = simulate_mapping(&scene, &p, &mut |_, _| {})?;
/// let b = simulate_mapping(&scene, &p, &mut |_, _| {})?;
/// assert_eq!(a.grid, b.grid); // the same seed, the same map
/// assert!(simulate_mapping(&scene, &MappingParams { rate: 0.0, ..p }, &mut |_, _| {}).is_err());
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MappingParams {
    /// Grid resolution in metres per cell (0.01).
    pub resolution: f64,
    /// Distance between coverage rows in metres (0.12).
    pub row_spacing: f64,
    /// Control and sensor rate in Hz (10; at most [`MAX_RATE`]).
    pub rate: f64,
    /// Odometry noise: standard deviation of position error per metre driven (0.005).
    pub odometry_noise: f64,
    /// Odometry noise: standard deviation of heading error per radian turned (0.002).
    pub heading_noise: f64,
    /// Fixed error of the camera's extrinsic calibration `(x, y)` in metres.
    pub camera_calibration_error: [f64; 2],
    /// Longest run in simulated seconds (the coverage path is cut there).
    pub max_duration: f64,
    /// Seed of every random draw (sensor noise, detector, odometry).
    pub seed: u64,
    /// The robot.
    pub robot: AmiroParams,
    /// The laser scanner.
    pub laser: LaserParams,
    /// The camera and anomaly detector.
    pub camera: CameraParams,
    /// Inverse sensor models.
    pub ism: IsmParams,
    /// Table-top patches the detectors misread (off by default).
    pub texture: SurfaceTexture,
}

impl Default for MappingParams {
    fn default() -> Self {
        Self {
            resolution: 0.01,
            row_spacing: 0.12,
            rate: 10.0,
            odometry_noise: 0.005,
            heading_noise: 0.002,
            camera_calibration_error: [0.01, -0.01],
            max_duration: 600.0,
            seed: 0,
            robot: AmiroParams::default(),
            laser: LaserParams::default(),
            camera: CameraParams::default(),
            ism: IsmParams::default(),
            texture: SurfaceTexture::default(),
        }
    }
}

/// What a mapping run produced.
///
/// # Example
/// ```
/// use sogm_sim::run::{simulate_mapping, MappingParams};
/// use sogm_sim::scene::{Scene, SceneParams};
/// let scene = Scene::random(2, &SceneParams { n_objects: 1, ..Default::default() })?;
/// let p = MappingParams { resolution: 0.02, max_duration: 3.0, ..Default::default() };
/// let m = simulate_mapping(&scene, &p, &mut |_, _| {})?;
/// let [h, w, _] = m.grid.shape();
/// assert_eq!(m.truth.len(), h * w); // one class per cell
/// assert!(m.duration <= 3.0 + 1e-9 && !m.poses.is_empty());
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Mapping {
    /// The semantic grid (anomaly, corner, obstacle).
    pub grid: SemanticGrid,
    /// Ground-truth classes `(H, W)` row-major of the same geometry.
    pub truth: Vec<u8>,
    /// True poses of the robot at every step.
    pub poses: Vec<Pose>,
    /// Simulated seconds.
    pub duration: f64,
    /// Laser beams cast.
    pub rays: u64,
}

/// The grid geometry covering a scene's floor at `resolution`.
///
/// # Example
/// ```
/// use sogm_sim::run::scene_geometry;
/// use sogm_sim::scene::{Scene, Table};
/// let table = Table { center: [1.0, 0.5], size: [1.0, 0.8], height: 0.7, thickness: 0.03 };
/// let scene = Scene { floor: [2.0, 1.6], walls: false, table, objects: vec![] };
/// let g = scene_geometry(&scene, 0.01)?;
/// assert_eq!((g.width, g.height), (200, 160));
/// assert!((g.origin[0] - 0.0).abs() < 1e-9 && (g.origin[1] + 0.3).abs() < 1e-9); // centred on the table
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn scene_geometry(scene: &Scene, resolution: f64) -> Result<GridGeometry, SimError> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(SimError::InvalidArgument {
            argument: "resolution",
            expected: "metres per cell > 0".into(),
            got: format!("{resolution}"),
        });
    }
    let c = scene.table.center;
    let w = (scene.floor[0] / resolution).ceil() as usize;
    let h = (scene.floor[1] / resolution).ceil() as usize;
    GridGeometry::new(
        w,
        h,
        resolution,
        [
            c[0] - 0.5 * w as f64 * resolution,
            c[1] - 0.5 * h as f64 * resolution,
        ],
    )
    .map_err(|e| too_fine(resolution, e))
}

/// A grid too large for the floor is a resolution too fine: say which setting it is.
fn too_fine(resolution: f64, e: GridError) -> SimError {
    match e {
        GridError::TooLarge { .. } => SimError::InvalidArgument {
            argument: "resolution",
            expected: "metres per cell coarse enough for the floor's grid".into(),
            got: format!("{resolution} ({e})"),
        },
        other => other.into(),
    }
}

/// Ground-truth classes of every cell centre, top-down (object over table over ground).
///
/// # Example
/// ```
/// use sogm_sim::run::{scene_geometry, truth_raster};
/// use sogm_sim::scene::{Object, Scene, Table, CLASS_GROUND, CLASS_OBJECT, CLASS_TABLE};
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let mug = Object::Mug { center: [0.0, 0.0], radius: 0.05, height: 0.1 };
/// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![mug] };
/// let g = scene_geometry(&scene, 0.02)?;
/// let truth = truth_raster(&scene, &g); // the class at each cell's centre
/// let at = |x: f64, y: f64| g.world_to_cell(x, y).map(|(ix, iy)| truth[iy * g.width + ix]);
/// assert_eq!((at(0.01, 0.01), at(0.3, 0.3), at(0.8, 0.0)), (Some(CLASS_OBJECT), Some(CLASS_TABLE), Some(CLASS_GROUND)));
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn truth_raster(scene: &Scene, g: &GridGeometry) -> Vec<u8> {
    let lookup = ClassLookup::new(scene);
    let mut out = Vec::with_capacity(g.n_cells());
    for iy in 0..g.height {
        for ix in 0..g.width {
            let c = g.cell_center(ix as i64, iy as i64);
            out.push(lookup.class_at(c[0], c[1]));
        }
    }
    out
}

/// Runs a mapping run; `progress(step, steps)` is called after every step.
///
/// To stop a run part way (a user's interrupt, a deadline), use
/// [`simulate_mapping_cancellable`].
///
/// # Errors
/// [`SimError::InvalidArgument`], [`SimError::InvalidScene`] or [`SimError::UnsafePath`]
/// for settings or scenes the run cannot honour, checked before it starts.
///
/// # Example
/// ```
/// use sogm_sim::run::{simulate_mapping, MappingParams};
/// use sogm_sim::scene::{Scene, SceneParams};
/// let scene = Scene::random(1, &SceneParams { n_objects: 2, ..Default::default() })?;
/// let params = MappingParams { resolution: 0.02, max_duration: 5.0, ..Default::default() };
/// let m = simulate_mapping(&scene, &params, &mut |_, _| {})?;
/// assert_eq!(m.grid.layer_names(), ["anomaly", "corner", "obstacle"]);
/// assert!(m.rays > 0);
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn simulate_mapping(
    scene: &Scene,
    p: &MappingParams,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Mapping, SimError> {
    simulate_mapping_cancellable(scene, p, &mut |step, steps| {
        progress(step, steps);
        ControlFlow::Continue(())
    })
}

/// Runs a mapping run that its caller may stop: `progress(step, steps)` is called after
/// every step, and a [`ControlFlow::Break`] ends the run there with
/// [`SimError::Stopped`]. A run that is never stopped gives the same [`Mapping`] as
/// [`simulate_mapping`], to the bit.
///
/// # Errors
/// As [`simulate_mapping`], and [`SimError::Stopped`] when `progress` breaks.
///
/// # Example
/// ```
/// use std::ops::ControlFlow;
/// use sogm_sim::run::{simulate_mapping_cancellable, MappingParams};
/// use sogm_sim::scene::{Scene, SceneParams};
/// use sogm_sim::SimError;
/// let scene = Scene::random(1, &SceneParams { n_objects: 2, ..Default::default() })?;
/// let params = MappingParams { resolution: 0.02, max_duration: 60.0, ..Default::default() };
/// // Stop after 10 of the run's steps, as a deadline or a user's interrupt would.
/// let stopped = simulate_mapping_cancellable(&scene, &params, &mut |step, _| {
///     if step == 10 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
/// });
/// assert!(matches!(stopped, Err(SimError::Stopped { step: 10, .. })));
/// # Ok::<(), SimError>(())
/// ```
pub fn simulate_mapping_cancellable(
    scene: &Scene,
    p: &MappingParams,
    progress: &mut dyn FnMut(usize, usize) -> ControlFlow<()>,
) -> Result<Mapping, SimError> {
    scene.validate()?;
    p.robot.validate()?;
    p.laser.validate()?;
    p.camera.validate()?;
    p.ism.validate()?;
    p.texture.validate()?;
    if !p
        .camera_calibration_error
        .iter()
        .all(|e| e.abs() <= crate::world::MAX_REACH)
    {
        return Err(SimError::InvalidArgument {
            argument: "camera_calibration_error",
            expected: format!(
                "finite offsets (x, y) within ±{} m",
                crate::world::MAX_REACH
            ),
            got: format!("{:?}", p.camera_calibration_error),
        });
    }
    let checks: [(&'static str, f64, bool, String); 4] = [
        (
            "rate",
            p.rate,
            p.rate > 0.0 && p.rate <= MAX_RATE,
            format!("a rate in (0, {MAX_RATE}] Hz"),
        ),
        (
            "max_duration",
            p.max_duration,
            p.max_duration >= 0.0,
            "a duration >= 0 s (infinity for the whole coverage path)".into(),
        ),
        (
            "odometry_noise",
            p.odometry_noise,
            p.odometry_noise >= 0.0 && p.odometry_noise.is_finite(),
            "a finite noise level >= 0 (m per m)".into(),
        ),
        (
            "heading_noise",
            p.heading_noise,
            p.heading_noise >= 0.0 && p.heading_noise.is_finite(),
            "a finite noise level >= 0 (rad per rad)".into(),
        ),
    ];
    if let Some((argument, value, _, expected)) = checks.into_iter().find(|c| !c.2) {
        return Err(SimError::InvalidArgument {
            argument,
            expected,
            got: format!("{value}"),
        });
    }
    let geometry = scene_geometry(scene, p.resolution)?;
    let mut grid = SemanticGrid::with_layer_names(geometry, &crate::DEFAULT_LAYERS)
        .map_err(|e| too_fine(p.resolution, e))?;
    let (anomaly, corner, obstacle) = (0, 1, 2);
    let world = World::new(scene);
    let dt = 1.0 / p.rate;
    let waypoints = coverage_path(scene, &p.robot, p.row_spacing)?;
    // At most `max_duration` of driving (the float-to-int cast saturates for infinity).
    let max_steps = ((p.max_duration * p.rate).floor() as usize).saturating_add(1);
    let poses = follow_for(&p.robot, &waypoints, dt, max_steps)?;
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let h = scene.table.height;
    let mut estimate = poses.first().copied().unwrap_or(Pose {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    });
    let mut rays = 0u64;
    let n = poses.len();
    for (i, &pose) in poses.iter().enumerate() {
        if i > 0 {
            let prev = poses[i - 1];
            let dist = ((pose.x - prev.x).powi(2) + (pose.y - prev.y).powi(2)).sqrt();
            let turn = (pose.yaw - prev.yaw).abs();
            let (nx, ny, nyaw): (f64, f64, f64) = (
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
            );
            // The estimate moves by the true motion plus noise, in its own heading.
            let d = estimate.yaw - prev.yaw;
            let (c, s) = (d.cos(), d.sin());
            let (mx, my) = (pose.x - prev.x, pose.y - prev.y);
            estimate.x += c * mx - s * my + nx * p.odometry_noise * dist;
            estimate.y += s * mx + c * my + ny * p.odometry_noise * dist;
            estimate.yaw += pose.yaw - prev.yaw + nyaw * p.heading_noise * turn;
        }
        let beams = p.laser.scan(&world, pose, h, &p.texture, &mut rng);
        rays += beams.len() as u64;
        integrate_laser(
            &mut grid,
            (corner, obstacle),
            &beams,
            h,
            pose,
            estimate,
            &p.ism,
        )?;
        let detections = p.camera.detect(&world, pose, h, &p.texture, &mut rng);
        rays += detections.len() as u64;
        integrate_camera(
            &mut grid,
            anomaly,
            &detections,
            pose,
            estimate,
            p.camera_calibration_error,
            &p.ism,
        )?;
        if progress(i + 1, n).is_break() {
            return Err(SimError::Stopped {
                step: i + 1,
                steps: n,
            });
        }
    }
    let truth = truth_raster(scene, &geometry);
    Ok(Mapping {
        grid,
        truth,
        duration: n.saturating_sub(1) as f64 * dt,
        poses,
        rays,
    })
}

/// `n` random evaluation paths: straight lines from a random point on the table in a
/// random direction, 0.3 to 0.9 m long, kept inside the floor square, so that they cross
/// class boundaries (onto objects, over the table edge).
///
/// # Errors
/// [`SimError::InvalidArgument`] (argument `n`) when `n` paths cannot be allocated.
///
/// # Example
/// ```
/// use sogm_sim::run::random_paths;
/// use sogm_sim::scene::{Scene, SceneParams};
/// let scene = Scene::random(3, &SceneParams::default())?;
/// let paths = random_paths(&scene, 20, 7)?;
/// assert_eq!(paths, random_paths(&scene, 20, 7)?); // seeded
/// for [a, b] in &paths {
///     let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
///     assert!(length > 0.0 && length <= 0.9); // 0.3 to 0.9 m, less where the floor ends
///     assert!(scene.on_table(a[0], a[1], 0.0)); // starts on the table
/// }
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn random_paths(scene: &Scene, n: usize, seed: u64) -> Result<Vec<[[f64; 2]; 2]>, SimError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = &scene.table;
    let (fx, fy) = (0.5 * scene.floor[0] - 0.01, 0.5 * scene.floor[1] - 0.01);
    let mut paths = Vec::new();
    paths
        .try_reserve_exact(n)
        .map_err(|_| SimError::InvalidArgument {
            argument: "n",
            expected: "a number of paths that fits in memory".into(),
            got: n.to_string(),
        })?;
    for _ in 0..n {
        let a = [
            t.center[0] + rng.random_range(-0.45..0.45) * t.size[0],
            t.center[1] + rng.random_range(-0.45..0.45) * t.size[1],
        ];
        let yaw = rng.random_range(0.0..std::f64::consts::TAU);
        let len = rng.random_range(0.3..0.9);
        let b = [
            (a[0] + len * yaw.cos()).clamp(t.center[0] - fx, t.center[0] + fx),
            (a[1] + len * yaw.sin()).clamp(t.center[1] - fy, t.center[1] + fy),
        ];
        paths.push([a, b]);
    }
    Ok(paths)
}
