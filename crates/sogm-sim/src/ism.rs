//! Classifiers and inverse sensor models of the three layers.
//!
//! The laser is tilted and the camera looks down, so a return measures the surface at its
//! end point only: the cells its ray flies over (at some height) are not measured. Every
//! classifier therefore updates the **end cells** of a scan, through `sogm-core`'s
//! cell-update API with OctoMap's rule (each cell at most once per scan, a hit winning
//! over a pass):
//!
//! | layer | classifier (hit) | end points that pass | log-odds pass / hit |
//! |---|---|---|---|
//! | obstacle | a laser return more than 1 cm above the table plane | every other return | −0.4 / +0.85 |
//! | corner | a laser discontinuity: the nearer of two neighbouring returns whose ranges differ by more than 5 cm (the table edge where beams drop to the floor, object contours) | every other return | −0.2 / +1.2 |
//! | anomaly | a camera ray where the anomaly detector fired | every other camera ray | −0.3 / +0.9 |
//!
//! Beams without a return carry no information here and are left out. Points are mapped
//! with the robot's *estimated* pose (odometry), so that odometry drift mis-registers the
//! map; the camera also has a fixed extrinsic calibration error, which mis-registers the
//! anomaly layer against the laser layers.

use crate::amiro::Pose;
use crate::sensors::{Beam, Detection};
use sogm_core::grid::{GridError, InverseSensorModel, SemanticGrid};

/// Log-odds of the three layers' inverse sensor models and the classifiers' thresholds.
///
/// # Example
/// ```
/// use sogm_sim::ism::IsmParams;
/// let p = IsmParams::default();
/// assert_eq!((p.obstacle, p.corner, p.anomaly), ((-0.4, 0.85), (-0.2, 1.2), (-0.3, 0.9)));
/// // the obstacle hit is OctoMap's 0.7 in log-odds
/// assert!((p.obstacle.1 as f64 - (0.7f64 / 0.3).ln()).abs() < 0.01);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct IsmParams {
    /// Obstacle layer (pass, hit).
    pub obstacle: (f32, f32),
    /// Corner layer (pass, hit).
    pub corner: (f32, f32),
    /// Anomaly layer (pass, hit).
    pub anomaly: (f32, f32),
    /// Height above the table plane from which a return is an obstacle (0.01 m).
    pub obstacle_height: f64,
    /// Range jump between neighbouring beams that marks a corner (0.05 m).
    pub corner_jump: f64,
}

impl Default for IsmParams {
    fn default() -> Self {
        Self {
            obstacle: (-0.4, 0.85),
            corner: (-0.2, 1.2),
            anomaly: (-0.3, 0.9),
            obstacle_height: 0.01,
            corner_jump: 0.05,
        }
    }
}

impl IsmParams {
    /// Checks the parameters: every (pass, hit) pair is a valid
    /// [`InverseSensorModel`] (finite log-odds), the obstacle height
    /// is finite and the corner jump finite and at least 0.
    ///
    /// # Errors
    /// [`SimError::Grid`](crate::SimError::Grid) for a sensor model the grid refuses,
    /// [`SimError::InvalidArgument`](crate::SimError::InvalidArgument) naming `ism` for
    /// the heights.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::ism::IsmParams;
    /// IsmParams::default().validate()?;
    /// assert!(IsmParams { obstacle: (f32::NAN, 0.85), ..Default::default() }.validate().is_err());
    /// assert!(IsmParams { corner_jump: -1.0, ..Default::default() }.validate().is_err());
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn validate(&self) -> Result<(), crate::SimError> {
        for (pass, hit) in [self.obstacle, self.corner, self.anomaly] {
            InverseSensorModel::new(pass, hit)?;
        }
        if !self.obstacle_height.is_finite() {
            return Err(crate::SimError::invalid(
                "ism.obstacle_height",
                "a finite height (m)",
                self.obstacle_height,
            ));
        }
        if !(self.corner_jump.is_finite() && self.corner_jump >= 0.0) {
            return Err(crate::SimError::invalid(
                "ism.corner_jump",
                "a finite range jump >= 0 m",
                self.corner_jump,
            ));
        }
        Ok(())
    }
}

/// Maps a world point seen from the true pose into the estimated pose's frame.
///
/// # Example
/// ```
/// use sogm_sim::amiro::Pose;
/// use sogm_sim::ism::to_estimate;
/// // the robot believes it is 5 cm further along x: what it sees moves with it
/// let truth = Pose { x: 0.0, y: 0.0, yaw: 0.0 };
/// let estimate = Pose { x: 0.05, y: 0.0, yaw: 0.0 };
/// let p = to_estimate([0.2, 0.1], truth, estimate);
/// assert!((p[0] - 0.25).abs() < 1e-12 && (p[1] - 0.1).abs() < 1e-12);
/// // a heading error rotates it about the robot
/// let turned = Pose { yaw: std::f64::consts::FRAC_PI_2, ..truth };
/// let q = to_estimate([0.2, 0.0], truth, turned);
/// assert!(q[0].abs() < 1e-12 && (q[1] - 0.2).abs() < 1e-12);
/// ```
pub fn to_estimate(p: [f64; 2], truth: Pose, estimate: Pose) -> [f64; 2] {
    let (dx, dy) = (p[0] - truth.x, p[1] - truth.y);
    let d = estimate.yaw - truth.yaw;
    let (c, s) = (d.cos(), d.sin());
    [estimate.x + c * dx - s * dy, estimate.y + s * dx + c * dy]
}

/// Updates the end cells of one scan in `layer`: `hit` log-odds where the classifier
/// fired, `pass` elsewhere; each cell once, a hit winning over a pass. Points outside
/// the map are dropped.
fn update_end_cells(
    grid: &mut SemanticGrid,
    layer: usize,
    points: &[[f64; 2]],
    fired: &[bool],
    (pass, hit): (f32, f32),
) -> Result<(), GridError> {
    InverseSensorModel::new(pass, hit)?;
    let g = *grid.geometry();
    let mut state: std::collections::BTreeMap<(usize, usize), bool> = Default::default();
    for (p, &f) in points.iter().zip(fired) {
        if let Some(cell) = g.world_to_cell(p[0], p[1]) {
            let e = state.entry((cell.1, cell.0)).or_insert(false);
            *e |= f;
        }
    }
    let (mut ix, mut iy, mut values) = (Vec::new(), Vec::new(), Vec::new());
    for (&(y, x), &f) in &state {
        ix.push(x);
        iy.push(y);
        values.push(if f { hit } else { pass });
    }
    grid.add_log_odds_many(&ix, &iy, layer, &values)
}

/// Integrates one laser scan into the obstacle and corner layers.
///
/// # Example
/// ```
/// use rand_chacha::{rand_core::SeedableRng, ChaCha8Rng};
/// use sogm_core::grid::SemanticGrid;
/// use sogm_sim::amiro::Pose;
/// use sogm_sim::ism::{integrate_laser, IsmParams};
/// use sogm_sim::run::scene_geometry;
/// use sogm_sim::scene::{Scene, SceneParams};
/// use sogm_sim::sensors::LaserParams;
/// use sogm_sim::texture::SurfaceTexture;
/// use sogm_sim::world::World;
/// let scene = Scene::random(3, &SceneParams::default())?;
/// let mut grid = SemanticGrid::with_layer_names(scene_geometry(&scene, 0.01)?, &sogm_sim::DEFAULT_LAYERS)?;
/// let pose = Pose { x: scene.table.center[0], y: scene.table.center[1], yaw: 0.0 };
/// let beams = LaserParams::default().scan(&World::new(&scene), pose, scene.table.height, &SurfaceTexture::default(), &mut ChaCha8Rng::seed_from_u64(0));
/// integrate_laser(&mut grid, (2, 1), &beams, scene.table.height, pose, pose, &IsmParams::default())?;
/// let observed = |layer| grid.counts().iter().skip(layer).step_by(3).filter(|&&c| c > 0).count();
/// assert!(observed(2) > 100 && observed(1) > 100 && observed(0) == 0); // the camera's layer untouched
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[allow(clippy::too_many_arguments)]
pub fn integrate_laser(
    grid: &mut SemanticGrid,
    layers: (usize, usize),
    beams: &[Beam],
    table_height: f64,
    truth: Pose,
    estimate: Pose,
    p: &IsmParams,
) -> Result<(), GridError> {
    let valid: Vec<&Beam> = beams.iter().filter(|b| b.hit.is_some()).collect();
    if valid.is_empty() {
        return Ok(());
    }
    let ends: Vec<[f64; 2]> = valid
        .iter()
        .filter_map(|b| {
            b.hit
                .map(|h| to_estimate([h.point[0], h.point[1]], truth, estimate))
        })
        .collect();
    let obstacle: Vec<bool> = valid
        .iter()
        .map(|b| {
            b.hit
                .is_some_and(|h| h.point[2] > table_height + p.obstacle_height)
        })
        .collect();
    update_end_cells(grid, layers.1, &ends, &obstacle, p.obstacle)?;
    // Corners: discontinuities between neighbouring beams of the scan.
    let ranges: Vec<Option<f64>> = beams.iter().map(|b| b.hit.map(|h| h.distance)).collect();
    let mut corner_of_beam = vec![false; beams.len()];
    for i in 0..beams.len().saturating_sub(1) {
        if let (Some(a), Some(b)) = (ranges[i], ranges[i + 1])
            && (a - b).abs() > p.corner_jump
        {
            corner_of_beam[if a < b { i } else { i + 1 }] = true;
        }
    }
    let corner: Vec<bool> = beams
        .iter()
        .zip(&corner_of_beam)
        .filter(|(b, _)| b.hit.is_some())
        .map(|(_, &c)| c)
        .collect();
    update_end_cells(grid, layers.0, &ends, &corner, p.corner)?;
    Ok(())
}

/// Integrates one camera frame into the anomaly layer.
///
/// # Example
/// ```
/// use rand_chacha::{rand_core::SeedableRng, ChaCha8Rng};
/// use sogm_core::grid::SemanticGrid;
/// use sogm_sim::amiro::Pose;
/// use sogm_sim::ism::{integrate_camera, IsmParams};
/// use sogm_sim::run::scene_geometry;
/// use sogm_sim::scene::{Scene, SceneParams};
/// use sogm_sim::sensors::CameraParams;
/// use sogm_sim::texture::SurfaceTexture;
/// use sogm_sim::world::World;
/// let scene = Scene::random(3, &SceneParams::default())?;
/// let mut grid = SemanticGrid::with_layer_names(scene_geometry(&scene, 0.01)?, &sogm_sim::DEFAULT_LAYERS)?;
/// let pose = Pose { x: scene.table.center[0], y: scene.table.center[1], yaw: 0.0 };
/// let seen = CameraParams::default().detect(&World::new(&scene), pose, scene.table.height, &SurfaceTexture::default(), &mut ChaCha8Rng::seed_from_u64(0));
/// integrate_camera(&mut grid, 0, &seen, pose, pose, [0.01, -0.01], &IsmParams::default())?;
/// assert!(grid.counts().iter().step_by(3).filter(|&&c| c > 0).count() > 10);
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn integrate_camera(
    grid: &mut SemanticGrid,
    layer: usize,
    detections: &[Detection],
    truth: Pose,
    estimate: Pose,
    calibration_error: [f64; 2],
    p: &IsmParams,
) -> Result<(), GridError> {
    if detections.is_empty() {
        return Ok(());
    }
    let shift = |q: [f64; 2]| {
        let e = to_estimate(q, truth, estimate);
        [e[0] + calibration_error[0], e[1] + calibration_error[1]]
    };
    let ends: Vec<[f64; 2]> = detections.iter().map(|d| shift(d.point)).collect();
    let hits: Vec<bool> = detections.iter().map(|d| d.anomalous).collect();
    update_end_cells(grid, layer, &ends, &hits, p.anomaly)?;
    Ok(())
}
