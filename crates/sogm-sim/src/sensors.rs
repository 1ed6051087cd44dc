//! Sensors after the real robot's Gazebo model: a tilted laser scanner and a front camera
//! with a simulated anomaly detector. Units: metres, radians, seconds.

use crate::amiro::Pose;
use crate::scene::{CLASS_OBJECT, CLASS_TABLE};
use crate::texture::SurfaceTexture;
use crate::world::{Hit, MAX_REACH, World};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// A Hokuyo URG-04LX-like laser scanner on the robot's lid, pitched down so that its scan
/// line sweeps the table ahead.
///
/// # Example
/// ```
/// use sogm_sim::sensors::LaserParams;
/// let laser = LaserParams::default();
/// assert_eq!(laser.beams, 683); // the URG-04LX
/// assert!((laser.fov.to_degrees() - 240.0).abs() < 1e-9);
/// laser.validate()?;
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LaserParams {
    /// Beams per scan (683).
    pub beams: usize,
    /// Field of view in radians (240 degrees).
    pub fov: f64,
    /// Shortest valid range (0.08 m).
    pub range_min: f64,
    /// Longest range (5 m); beams without a return read this.
    pub range_max: f64,
    /// Height of the scanner above the table top (0.15 m).
    pub height: f64,
    /// Downward pitch (45 degrees).
    pub pitch: f64,
    /// Forward offset from the robot centre (0.03 m).
    pub forward: f64,
    /// Standard deviation of the Gaussian range noise (0.01 m).
    pub noise: f64,
}

impl Default for LaserParams {
    fn default() -> Self {
        Self {
            beams: 683,
            fov: 240f64.to_radians(),
            range_min: 0.08,
            range_max: 5.0,
            height: 0.15,
            pitch: 45f64.to_radians(),
            forward: 0.03,
            noise: 0.01,
        }
    }
}

/// One beam of a scan: its origin, unit direction, and what it hit (after noise).
///
/// # Example
/// ```
/// use rand_chacha::{rand_core::SeedableRng, ChaCha8Rng};
/// use sogm_sim::amiro::Pose;
/// use sogm_sim::scene::{Scene, Table};
/// use sogm_sim::sensors::LaserParams;
/// use sogm_sim::texture::SurfaceTexture;
/// use sogm_sim::world::World;
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![] };
/// let laser = LaserParams { beams: 3, noise: 0.0, ..Default::default() };
/// let pose = Pose { x: 0.0, y: 0.0, yaw: 0.0 };
/// let beams = laser.scan(&World::new(&scene), pose, 0.7, &SurfaceTexture::default(), &mut ChaCha8Rng::seed_from_u64(0));
/// let ahead = beams[1].hit.expect("the middle beam meets the table top");
/// // pitched down by 45 degrees from 15 cm above the top: about 0.21 m away
/// assert!((ahead.distance - 0.15 * 2f64.sqrt()).abs() < 1e-3);
/// assert!((beams[1].dir.iter().map(|d| d * d).sum::<f64>() - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beam {
    /// Origin `(x, y, z)`.
    pub origin: [f64; 3],
    /// Unit direction.
    pub dir: [f64; 3],
    /// The return, `None` for no valid return within range.
    pub hit: Option<Hit>,
}

/// The cosine and sine of an angle, taken once where many beams share it (a scan's
/// heading and pitch, a camera row's elevation): the same values as at every beam, so the
/// same directions bit for bit, without a `sincos` call per beam and angle.
#[derive(Debug, Clone, Copy)]
struct Angle {
    cos: f64,
    sin: f64,
}

impl Angle {
    #[inline]
    fn of(radians: f64) -> Self {
        Self {
            cos: radians.cos(),
            sin: radians.sin(),
        }
    }
}

/// Rotates a sensor-frame direction (x forward, y left, z up) pitched down by `elevation`
/// into the world with heading `yaw`.
#[inline]
fn direction(azimuth: Angle, elevation: Angle, yaw: Angle) -> [f64; 3] {
    let (ca, sa) = (azimuth.cos, azimuth.sin);
    let (ce, se) = (elevation.cos, elevation.sin);
    // Beam in the sensor's scan plane, then the plane tilted down by `elevation`.
    let (x, y, z) = (ca * ce, sa, -ca * se);
    let (cy, sy) = (yaw.cos, yaw.sin);
    let d = [x * cy - y * sy, x * sy + y * cy, z];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    [d[0] / n, d[1] / n, d[2] / n]
}

impl LaserParams {
    /// Checks the parameters (a positive, bounded beam count and sensible ranges).
    ///
    /// # Example
    /// ```
    /// use sogm_sim::sensors::LaserParams;
    /// assert!(LaserParams { beams: 0, ..Default::default() }.validate().is_err());
    /// assert!(LaserParams { range_min: 6.0, ..Default::default() }.validate().is_err());
    /// assert!(LaserParams { noise: f64::INFINITY, ..Default::default() }.validate().is_err());
    /// assert!(LaserParams { pitch: f64::NAN, ..Default::default() }.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), crate::SimError> {
        use crate::SimError;
        if self.beams == 0 || self.beams > 100_000 {
            return Err(SimError::invalid(
                "laser.beams",
                "1 to 100000 beams per scan",
                self.beams,
            ));
        }
        let reach = format!("at most {MAX_REACH} m");
        let checks = [
            (
                "laser.fov",
                self.fov,
                self.fov > 0.0 && self.fov <= std::f64::consts::TAU,
                "an angle in (0, 2 pi] rad".to_string(),
            ),
            (
                "laser.range_min",
                self.range_min,
                self.range_min >= 0.0 && self.range_min < MAX_REACH,
                format!("a range >= 0 m and below {MAX_REACH} m"),
            ),
            (
                "laser.range_max",
                self.range_max,
                self.range_max > self.range_min && self.range_max <= MAX_REACH,
                format!("a range above range_min ({} m), {reach}", self.range_min),
            ),
            (
                "laser.height",
                self.height,
                self.height > 0.0 && self.height <= MAX_REACH,
                format!("a height above 0 m, {reach}"),
            ),
            (
                "laser.pitch",
                self.pitch,
                self.pitch.is_finite(),
                "a finite angle (rad)".to_string(),
            ),
            (
                "laser.forward",
                self.forward,
                self.forward.abs() <= MAX_REACH,
                format!("an offset of {reach} either way"),
            ),
            (
                "laser.noise",
                self.noise,
                self.noise >= 0.0 && self.noise.is_finite(),
                "a finite standard deviation >= 0 m".to_string(),
            ),
        ];
        for (argument, value, ok, expected) in checks {
            if !ok {
                return Err(SimError::invalid(argument, expected, value));
            }
        }
        Ok(())
    }

    /// Casts one scan from the robot at `pose` on a table top at `table_height`; returns
    /// off the `texture`'s patches read its range bias short.
    ///
    /// # Example
    /// ```
    /// use rand_chacha::{rand_core::SeedableRng, ChaCha8Rng};
    /// use sogm_sim::amiro::Pose;
    /// use sogm_sim::scene::{Scene, SceneParams};
    /// use sogm_sim::sensors::LaserParams;
    /// use sogm_sim::texture::SurfaceTexture;
    /// use sogm_sim::world::World;
    /// let scene = Scene::random(3, &SceneParams::default())?;
    /// let world = World::new(&scene);
    /// let pose = Pose { x: scene.table.center[0], y: scene.table.center[1], yaw: 1.0 };
    /// let scan = |seed| LaserParams::default().scan(&world, pose, scene.table.height, &SurfaceTexture::default(), &mut ChaCha8Rng::seed_from_u64(seed));
    /// assert_eq!(scan(4), scan(4)); // the noise comes from the seeded generator only
    /// assert_eq!(scan(4).len(), 683);
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn scan(
        &self,
        world: &World,
        pose: Pose,
        table_height: f64,
        texture: &SurfaceTexture,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Beam> {
        let (pitch, yaw) = (Angle::of(self.pitch), Angle::of(pose.yaw));
        let origin = [
            pose.x + self.forward * yaw.cos,
            pose.y + self.forward * yaw.sin,
            table_height + self.height,
        ];
        (0..self.beams)
            .map(|i| {
                let a = if self.beams == 1 {
                    0.0
                } else {
                    -0.5 * self.fov + self.fov * i as f64 / (self.beams - 1) as f64
                };
                let dir = direction(Angle::of(a), pitch, yaw);
                let hit = world.cast(origin, dir, self.range_max).and_then(|h| {
                    let noise: f64 = rng.sample::<f64, _>(StandardNormal) * self.noise;
                    let bias = if h.class == CLASS_TABLE && texture.is_patch(h.point[0], h.point[1])
                    {
                        texture.range_bias
                    } else {
                        0.0
                    };
                    let d = h.distance - bias + noise;
                    (d >= self.range_min && d <= self.range_max).then(|| Hit {
                        distance: d,
                        point: [
                            origin[0] + d * dir[0],
                            origin[1] + d * dir[1],
                            origin[2] + d * dir[2],
                        ],
                        class: h.class,
                    })
                });
                Beam { origin, dir, hit }
            })
            .collect()
    }
}

/// The front camera, cast as a coarse grid of rays, with a simulated anomaly detector:
/// objects look anomalous, the table and the floor do not.
///
/// # Example
/// ```
/// use sogm_sim::sensors::CameraParams;
/// let cam = CameraParams::default();
/// assert_eq!((cam.rays, cam.hit_rate, cam.false_positive_rate), ([24, 8], 0.85, 0.03));
/// cam.validate()?;
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CameraParams {
    /// Horizontal field of view (80 degrees).
    pub hfov: f64,
    /// Vertical field of view (40 degrees).
    pub vfov: f64,
    /// Downward tilt of the optical axis (25 degrees).
    pub tilt: f64,
    /// Rays across (24) and down (8).
    pub rays: [usize; 2],
    /// Height above the table top (0.07 m).
    pub height: f64,
    /// Longest distance the detector is trusted (1.5 m).
    pub range: f64,
    /// Probability that a ray on an object is detected (0.85).
    pub hit_rate: f64,
    /// Probability of a detection on the table or floor (0.03).
    pub false_positive_rate: f64,
    /// Standard deviation of the detection's position error, a blur (0.01 m).
    pub blur: f64,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            hfov: 80f64.to_radians(),
            vfov: 40f64.to_radians(),
            tilt: 25f64.to_radians(),
            rays: [24, 8],
            height: 0.07,
            range: 1.5,
            hit_rate: 0.85,
            false_positive_rate: 0.03,
            blur: 0.01,
        }
    }
}

/// A camera ray: origin, where it hit, and whether the detector fired there.
///
/// # Example
/// ```
/// use rand_chacha::{rand_core::SeedableRng, ChaCha8Rng};
/// use sogm_sim::amiro::Pose;
/// use sogm_sim::scene::{Scene, Table};
/// use sogm_sim::sensors::CameraParams;
/// use sogm_sim::texture::SurfaceTexture;
/// use sogm_sim::world::World;
/// // an empty table and no false positives: the detector never fires
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![] };
/// let cam = CameraParams { false_positive_rate: 0.0, ..Default::default() };
/// let seen = cam.detect(&World::new(&scene), Pose { x: 0.0, y: 0.0, yaw: 0.0 }, 0.7, &SurfaceTexture::default(), &mut ChaCha8Rng::seed_from_u64(0));
/// assert!(!seen.is_empty() && seen.iter().all(|d| !d.anomalous));
/// assert!(seen.iter().all(|d| d.point[0] > 0.0)); // all ahead of the robot
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Camera position `(x, y, z)`.
    pub origin: [f64; 3],
    /// The (blurred) hit point `(x, y)`.
    pub point: [f64; 2],
    /// Whether the anomaly detector fired.
    pub anomalous: bool,
}

impl CameraParams {
    /// Checks the parameters.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::sensors::CameraParams;
    /// assert!(CameraParams { hit_rate: 1.5, ..Default::default() }.validate().is_err());
    /// assert!(CameraParams { rays: [0, 8], ..Default::default() }.validate().is_err());
    /// assert!(CameraParams { rays: [usize::MAX, 2], ..Default::default() }.validate().is_err());
    /// assert!(CameraParams { blur: f64::INFINITY, ..Default::default() }.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), crate::SimError> {
        use crate::SimError;
        let [across, down] = self.rays;
        if across == 0 || down == 0 || across.saturating_mul(down) > 100_000 {
            return Err(SimError::invalid(
                "camera.rays",
                "[across, down], each >= 1, at most 100000 rays in all",
                self.rays,
            ));
        }
        let reach = format!("at most {MAX_REACH} m");
        let probability = |v: f64| (0.0..=1.0).contains(&v);
        let checks = [
            (
                "camera.hfov",
                self.hfov,
                self.hfov > 0.0 && self.hfov <= std::f64::consts::TAU,
                "an angle in (0, 2 pi] rad".to_string(),
            ),
            (
                "camera.vfov",
                self.vfov,
                self.vfov > 0.0 && self.vfov <= std::f64::consts::PI,
                "an angle in (0, pi] rad".to_string(),
            ),
            (
                "camera.tilt",
                self.tilt,
                self.tilt.is_finite(),
                "a finite angle (rad)".to_string(),
            ),
            (
                "camera.height",
                self.height,
                self.height > 0.0 && self.height <= MAX_REACH,
                format!("a height above 0 m, {reach}"),
            ),
            (
                "camera.range",
                self.range,
                self.range > 0.0 && self.range <= MAX_REACH,
                format!("a range above 0 m, {reach}"),
            ),
            (
                "camera.hit_rate",
                self.hit_rate,
                probability(self.hit_rate),
                "a probability in [0, 1]".to_string(),
            ),
            (
                "camera.false_positive_rate",
                self.false_positive_rate,
                probability(self.false_positive_rate),
                "a probability in [0, 1]".to_string(),
            ),
            (
                "camera.blur",
                self.blur,
                self.blur >= 0.0 && self.blur.is_finite(),
                "a finite standard deviation >= 0 m".to_string(),
            ),
        ];
        for (argument, value, ok, expected) in checks {
            if !ok {
                return Err(SimError::invalid(argument, expected, value));
            }
        }
        Ok(())
    }

    /// Casts the camera's rays from the robot at `pose` and runs the detector, which
    /// fires on the `texture`'s patches with the texture's anomaly rate.
    ///
    /// # Example
    /// ```
    /// use rand_chacha::{rand_core::SeedableRng, ChaCha8Rng};
    /// use sogm_sim::amiro::Pose;
    /// use sogm_sim::scene::{Object, Scene, Table};
    /// use sogm_sim::sensors::CameraParams;
    /// use sogm_sim::texture::SurfaceTexture;
    /// use sogm_sim::world::World;
    /// // a box right ahead of the camera, a detector that never misses
    /// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
    /// let block = Object::Box { center: [0.25, 0.0], size: [0.1, 0.3, 0.1], yaw: 0.0 };
    /// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![block] };
    /// let cam = CameraParams { hit_rate: 1.0, false_positive_rate: 0.0, blur: 0.0, ..Default::default() };
    /// let seen = cam.detect(&World::new(&scene), Pose { x: 0.0, y: 0.0, yaw: 0.0 }, 0.7, &SurfaceTexture::default(), &mut ChaCha8Rng::seed_from_u64(0));
    /// assert!(seen.iter().any(|d| d.anomalous));
    /// // only on the box: its front face at x = 0.2 or its top, |y| <= 0.15
    /// let on_box = |d: &&sogm_sim::sensors::Detection| (0.199..=0.301).contains(&d.point[0]) && d.point[1].abs() <= 0.151;
    /// assert!(seen.iter().filter(|d| d.anomalous).all(|d| on_box(&d)));
    /// ```
    pub fn detect(
        &self,
        world: &World,
        pose: Pose,
        table_height: f64,
        texture: &SurfaceTexture,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Detection> {
        let origin = [pose.x, pose.y, table_height + self.height];
        let mut out = Vec::with_capacity(self.rays[0] * self.rays[1]);
        let yaw = Angle::of(pose.yaw);
        let azimuths: Vec<Angle> = (0..self.rays[0])
            .map(|i| {
                Angle::of(-0.5 * self.hfov + self.hfov * (i as f64 + 0.5) / self.rays[0] as f64)
            })
            .collect();
        for j in 0..self.rays[1] {
            let el = Angle::of(
                self.tilt - 0.5 * self.vfov + self.vfov * (j as f64 + 0.5) / self.rays[1] as f64,
            );
            for &az in &azimuths {
                let dir = direction(az, el, yaw);
                let Some(h) = world.cast(origin, dir, self.range) else {
                    continue;
                };
                let p = if h.class == CLASS_OBJECT {
                    self.hit_rate
                } else if h.class == CLASS_TABLE && texture.is_patch(h.point[0], h.point[1]) {
                    texture.anomaly_rate
                } else {
                    self.false_positive_rate
                };
                let anomalous = rng.random::<f64>() < p;
                let bx: f64 = rng.sample::<f64, _>(StandardNormal) * self.blur;
                let by: f64 = rng.sample::<f64, _>(StandardNormal) * self.blur;
                out.push(Detection {
                    origin,
                    point: [h.point[0] + bx, h.point[1] + by],
                    anomalous,
                });
            }
        }
        out
    }
}
