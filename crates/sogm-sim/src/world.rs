//! The scene as rapier colliders, for ray casting through rapier's BVH query pipeline.
//! The mugs are cylinders with an exact ray cast of our own (`exact_cylinder`); every
//! other solid is a parry cuboid.

use crate::SimError;
use crate::exact_cylinder::ExactCylinder;
use crate::scene::{CLASS_GROUND, CLASS_OBJECT, CLASS_TABLE, MAX_EXTENT, Object, Scene};
use rapier3d::prelude::*;

/// The first thing a ray hits.
///
/// # Example
/// ```
/// use sogm_sim::scene::{Scene, Table, CLASS_GROUND};
/// use sogm_sim::world::World;
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let world = World::new(&Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![] });
/// // straight down beside the table: the floor, 1 m below
/// let hit = world.cast([0.8, 0.0, 1.0], [0.0, 0.0, -1.0], 5.0).unwrap();
/// assert_eq!(hit.class, CLASS_GROUND);
/// assert!((hit.distance - 1.0).abs() < 1e-4 && hit.point[2].abs() < 1e-4);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance from the ray origin in metres.
    pub distance: f64,
    /// The hit point `(x, y, z)`.
    pub point: [f64; 3],
    /// Ground-truth class of the collider hit.
    pub class: u8,
}

/// Colliders of a scene: floor, table top, four legs, objects (class in `user_data`).
///
/// # Example
/// ```
/// use sogm_sim::scene::{Scene, SceneParams, CLASS_OBJECT};
/// use sogm_sim::world::World;
/// let scene = Scene::random(3, &SceneParams::default())?;
/// let world = World::new(&scene);
/// // from above, straight down onto the first object
/// let c = scene.objects[0].center();
/// let hit = world.cast([c[0], c[1], 2.0], [0.0, 0.0, -1.0], 5.0).unwrap();
/// assert_eq!(hit.class, CLASS_OBJECT);
/// assert!((hit.point[2] - (scene.table.height + scene.objects[0].height())).abs() < 1e-3);
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub struct World {
    physics: PhysicsWorld,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "World({} colliders)", self.physics.colliders.len())
    }
}

/// The largest coordinate of a ray's origin, and the longest ray, in metres
/// ([`World::cast_rays`]): ten times the scene limit, where the `f32` colliders still
/// place a point to 0.1 mm.
///
/// # Example
/// ```
/// use sogm_sim::scene::{Scene, Table};
/// use sogm_sim::world::{World, MAX_REACH};
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let world = World::new(&Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![] });
/// let down = [[0.0, 0.0, -1.0]];
/// assert!(world.cast_rays(&[[0.0, 0.0, 1.0]], &down, MAX_REACH).is_ok());
/// assert!(world.cast_rays(&[[0.0, 0.0, 2.0 * MAX_REACH]], &down, 1.0).is_err());
/// ```
pub const MAX_REACH: f64 = 10.0 * MAX_EXTENT;

fn v(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x as Real, y as Real, z as Real)
}

impl World {
    /// Builds the colliders of `scene` and their BVH.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, Table, CLASS_GROUND};
    /// use sogm_sim::world::World;
    /// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
    /// let scene = |walls| Scene { floor: [2.0, 2.0], walls, table: table.clone(), objects: vec![] };
    /// // a horizontal ray 30 cm above the floor, between the legs, out to the floor's border
    /// let ray = |w: &World| w.cast([0.0, 0.0, 0.3], [1.0, 0.0, 0.0], 5.0);
    /// let wall = ray(&World::new(&scene(true))).unwrap();
    /// assert_eq!(wall.class, CLASS_GROUND); // walls count as ground
    /// assert!((wall.distance - 1.0).abs() < 1e-4);
    /// assert!(ray(&World::new(&scene(false))).is_none());
    /// ```
    pub fn new(scene: &Scene) -> Self {
        let mut physics = PhysicsWorld::new();
        let t = &scene.table;
        let [cx, cy] = t.center;
        let mut add = |c: ColliderBuilder, class: u8| {
            physics.insert_collider(c.user_data(class as u128), None);
        };
        // Floor: a thin slab with its top at z = 0, a little larger than the floor square.
        add(
            ColliderBuilder::cuboid(
                (0.5 * scene.floor[0] + 5.0) as Real,
                (0.5 * scene.floor[1] + 5.0) as Real,
                0.01,
            )
            .translation(v(cx, cy, -0.01)),
            CLASS_GROUND,
        );
        if scene.walls {
            let (hx, hy) = (0.5 * scene.floor[0], 0.5 * scene.floor[1]);
            for (x, y, sx, sy) in [
                (cx - hx - 0.025, cy, 0.025, hy + 0.05),
                (cx + hx + 0.025, cy, 0.025, hy + 0.05),
                (cx, cy - hy - 0.025, hx + 0.05, 0.025),
                (cx, cy + hy + 0.025, hx + 0.05, 0.025),
            ] {
                add(
                    ColliderBuilder::cuboid(sx as Real, sy as Real, 0.25)
                        .translation(v(x, y, 0.25)),
                    CLASS_GROUND,
                );
            }
        }
        // Table top.
        add(
            ColliderBuilder::cuboid(
                (0.5 * t.size[0]) as Real,
                (0.5 * t.size[1]) as Real,
                (0.5 * t.thickness) as Real,
            )
            .translation(v(cx, cy, t.height - 0.5 * t.thickness)),
            CLASS_TABLE,
        );
        // Legs, 4 cm square, inset 5 cm.
        let leg_h = 0.5 * (t.height - t.thickness);
        for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let (lx, ly) = (
                cx + sx * (0.5 * t.size[0] - 0.07),
                cy + sy * (0.5 * t.size[1] - 0.07),
            );
            add(
                ColliderBuilder::cuboid(0.02, 0.02, leg_h as Real).translation(v(lx, ly, leg_h)),
                CLASS_TABLE,
            );
        }
        for o in &scene.objects {
            let builder = match o {
                Object::Mug {
                    center,
                    radius,
                    height,
                } => ColliderBuilder::new(SharedShape::new(ExactCylinder::new(
                    (0.5 * height) as Real,
                    *radius as Real,
                )))
                // Parry's cylinders stand along y; turn them upright along z.
                .rotation(v(std::f64::consts::FRAC_PI_2, 0.0, 0.0))
                .translation(v(center[0], center[1], t.height + 0.5 * height)),
                Object::Box { center, size, yaw } | Object::Book { center, size, yaw } => {
                    ColliderBuilder::cuboid(
                        (0.5 * size[0]) as Real,
                        (0.5 * size[1]) as Real,
                        (0.5 * size[2]) as Real,
                    )
                    // By the angle in (-pi, pi] that has the yaw's sine and cosine:
                    // the `f32` rounding of a large yaw is another angle (0.03 rad off
                    // at 1e6 rad), and so is a remainder by an `f64` 2 pi at 1e15.
                    .rotation(v(0.0, 0.0, yaw.sin().atan2(yaw.cos())))
                    .translation(v(
                        center[0],
                        center[1],
                        t.height + 0.5 * size[2],
                    ))
                }
            };
            add(builder, CLASS_OBJECT);
        }
        physics.detect_collisions(&(), &());
        Self { physics }
    }

    /// Casts a ray from `origin` along the unit vector `dir` up to `max_range` metres:
    /// the first collider hit, or `None`.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, SceneParams, CLASS_TABLE};
    /// use sogm_sim::world::World;
    /// let scene = Scene::random(3, &SceneParams::default())?;
    /// let world = World::new(&scene);
    /// // Straight down onto the table top from 10 cm above it, beside every object.
    /// let [cx, cy] = scene.table.center;
    /// let corner = [cx + 0.45 * scene.table.size[0], cy + 0.45 * scene.table.size[1]];
    /// let z = scene.table.height + 0.1;
    /// let hit = world.cast([corner[0], corner[1], z], [0.0, 0.0, -1.0], 1.0).unwrap();
    /// assert_eq!(hit.class, CLASS_TABLE);
    /// assert!((hit.distance - 0.1).abs() < 1e-4);
    /// assert!(world.cast([corner[0], corner[1], z], [0.0, 0.0, 1.0], 1.0).is_none()); // up
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn cast(&self, origin: [f64; 3], dir: [f64; 3], max_range: f64) -> Option<Hit> {
        let ray = Ray::new(
            v(origin[0], origin[1], origin[2]),
            v(dir[0], dir[1], dir[2]),
        );
        let (handle, toi) =
            self.physics
                .cast_ray(&ray, max_range as Real, true, QueryFilter::default())?;
        let class = self
            .physics
            .colliders
            .get(handle)
            .map_or(CLASS_GROUND, |c| c.user_data as u8);
        let d = toi as f64;
        Some(Hit {
            distance: d,
            point: [
                origin[0] + d * dir[0],
                origin[1] + d * dir[1],
                origin[2] + d * dir[2],
            ],
            class,
        })
    }

    /// Casts many rays, each as [`World::cast`] does: from `origins` (one for every ray,
    /// or one per ray) along `directions` (any length but zero; they are normalised) up
    /// to `max_range` metres. The answers are in the order of the directions.
    ///
    /// # Errors
    /// [`SimError::InvalidArgument`] when there are neither one origin nor one per
    /// direction, an origin has a coordinate that is not finite or beyond
    /// `±`[`MAX_REACH`], a direction is zero or not finite, or `max_range` is not in
    /// `(0, MAX_REACH]`.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, Table, CLASS_GROUND, CLASS_TABLE};
    /// use sogm_sim::world::World;
    /// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
    /// let world = World::new(&Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![] });
    /// // From 1 m up: straight down (a direction of any length) onto the top, and past its
    /// // edge onto the floor.
    /// let hits = world.cast_rays(&[[0.0, 0.0, 1.0]], &[[0.0, 0.0, -2.0], [2.0, 0.0, -1.0]], 3.0)?;
    /// assert_eq!(hits[0].map(|h| h.class), Some(CLASS_TABLE));
    /// assert!((hits[0].unwrap().distance - 0.3).abs() < 1e-4);
    /// assert_eq!(hits[1].map(|h| h.class), Some(CLASS_GROUND));
    /// assert!(world.cast_rays(&[[0.0, 0.0, 1.0]], &[[0.0; 3]], 3.0).is_err());
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn cast_rays(
        &self,
        origins: &[[f64; 3]],
        directions: &[[f64; 3]],
        max_range: f64,
    ) -> Result<Vec<Option<Hit>>, SimError> {
        let invalid = |argument: &'static str, expected: &str, got: String| {
            Err(SimError::InvalidArgument {
                argument,
                expected: expected.into(),
                got,
            })
        };
        if origins.len() != 1 && origins.len() != directions.len() {
            return invalid(
                "origins",
                &format!("one origin or one per direction ({})", directions.len()),
                format!("{} origins", origins.len()),
            );
        }
        if let Some((i, o)) = origins
            .iter()
            .enumerate()
            .find(|(_, o)| !o.iter().all(|c| c.abs() <= MAX_REACH))
        {
            return invalid(
                "origins",
                &format!("finite points with every coordinate within ±{MAX_REACH} m"),
                format!("{o:?} at row {i}"),
            );
        }
        if !(max_range > 0.0 && max_range <= MAX_REACH) {
            return invalid(
                "max_range",
                &format!("a range in (0, {MAX_REACH}] metres"),
                format!("{max_range}"),
            );
        }
        let mut units = Vec::with_capacity(directions.len());
        for (i, d) in directions.iter().enumerate() {
            // Scaled by the largest component first, so that no square overflows.
            let m = d.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
            if !(m > 0.0 && d.iter().all(|c| c.is_finite())) {
                return invalid(
                    "directions",
                    "finite directions that are not zero",
                    format!("{d:?} at row {i}"),
                );
            }
            let s = d.map(|c| c / m);
            let n = s.iter().map(|c| c * c).sum::<f64>().sqrt();
            units.push(s.map(|c| c / n));
        }
        Ok(units
            .iter()
            .enumerate()
            .map(|(i, &dir)| {
                self.cast(
                    origins[if origins.len() == 1 { 0 } else { i }],
                    dir,
                    max_range,
                )
            })
            .collect())
    }
}
