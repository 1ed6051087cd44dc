//! Table-top scenes: a floor, a rectangular table, and objects on it.
//!
//! Coordinates are metres in a right-handed world frame with `z` up; the floor is the
//! plane `z = 0`. Every collider carries its ground-truth class: [`CLASS_GROUND`] (the
//! floor), [`CLASS_TABLE`] (top and legs), [`CLASS_OBJECT`] (mugs, boxes, books).
//!
//! A scene is generated from a seed ([`Scene::random`]) or read from a JSON file
//! ([`Scene::from_json`]) with exactly these fields (unknown or missing fields are
//! refused):
//!
//! ```json
//! {"floor": [3.0, 3.0], "walls": false,
//!  "table": {"center": [0.0, 0.0], "size": [1.2, 0.8], "height": 0.72, "thickness": 0.03},
//!  "objects": [{"kind": "mug", "center": [0.1, 0.2], "radius": 0.04, "height": 0.1},
//!              {"kind": "box", "center": [-0.3, 0.1], "size": [0.12, 0.08, 0.06], "yaw": 0.5},
//!              {"kind": "book", "center": [0.3, -0.2], "size": [0.21, 0.15, 0.03], "yaw": 0.0}]}
//! ```
//!
//! `floor` is the side lengths (x, y) of the square of floor around the table centre,
//! `walls` puts walls 0.5 m high along its border;
//! `size` of a table or box is its full extent; `yaw` is in radians about `z`. Every
//! length and coordinate is at most [`MAX_EXTENT`] (100 m).

use crate::SimError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Class of the floor.
pub const CLASS_GROUND: u8 = 0;
/// Class of the table (top and legs).
pub const CLASS_TABLE: u8 = 1;
/// Class of the objects on the table.
pub const CLASS_OBJECT: u8 = 2;
/// Class names in index order.
pub const CLASS_NAMES: [&str; 3] = ["ground", "table", "object"];

/// The largest length or coordinate of a scene, in metres (floor and table sides, the
/// table's height and centre, object sizes). The world is a table top: the colliders are
/// computed in `f32`, and the robot's planner lays a 2 cm grid over the table, so larger
/// worlds would lose precision or take hours to plan; [`Scene::validate`] refuses them.
///
/// # Example
/// ```
/// use sogm_sim::scene::{Scene, Table, MAX_EXTENT};
/// let table = |side: f64| Table { center: [0.0, 0.0], size: [side, side], height: 0.7, thickness: 0.03 };
/// let scene = |side: f64| Scene { floor: [side, side], walls: false, table: table(side), objects: vec![] };
/// assert!(scene(MAX_EXTENT).validate().is_ok());
/// assert!(scene(2.0 * MAX_EXTENT).validate().is_err());
/// ```
pub const MAX_EXTENT: f64 = 100.0;

/// The table: a top of `thickness` whose upper face is at `height`, on four legs.
///
/// # Example
/// ```
/// use sogm_sim::scene::{Scene, Table};
/// let table = Table { center: [0.0, 0.0], size: [1.2, 0.8], height: 0.72, thickness: 0.03 };
/// let scene = Scene { floor: [2.4, 2.0], walls: true, table, objects: vec![] };
/// scene.validate()?;
/// assert!(scene.on_table(0.59, 0.0, 0.0) && !scene.on_table(0.61, 0.0, 0.0));
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Centre `(x, y)` in metres.
    pub center: [f64; 2],
    /// Full extent `(x, y)` of the top in metres.
    pub size: [f64; 2],
    /// Height of the upper face above the floor in metres.
    pub height: f64,
    /// Thickness of the top in metres.
    pub thickness: f64,
}

/// An object standing on the table.
///
/// # Example
/// ```
/// use sogm_sim::scene::Object;
/// let book = Object::Book { center: [0.1, 0.0], size: [0.2, 0.1, 0.03], yaw: std::f64::consts::FRAC_PI_2 };
/// // turned by 90 degrees: 0.1 m along x, 0.2 m along y
/// assert!(book.covers(0.1, 0.09) && !book.covers(0.19, 0.0));
/// assert_eq!(book.height(), 0.03);
/// assert_eq!(book.center(), [0.1, 0.0]);
/// let json = serde_json::to_string(&Object::Mug { center: [0.0, 0.0], radius: 0.04, height: 0.1 }).unwrap();
/// assert!(json.contains("\"kind\":\"mug\""));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Object {
    /// A mug: an upright cylinder.
    Mug {
        /// Centre `(x, y)` in metres.
        center: [f64; 2],
        /// Radius in metres.
        radius: f64,
        /// Height in metres.
        height: f64,
    },
    /// A box.
    Box {
        /// Centre `(x, y)` in metres.
        center: [f64; 2],
        /// Full extent `(x, y, z)` in metres.
        size: [f64; 3],
        /// Rotation about `z` in radians.
        yaw: f64,
    },
    /// A flat book (a low box).
    Book {
        /// Centre `(x, y)` in metres.
        center: [f64; 2],
        /// Full extent `(x, y, z)` in metres.
        size: [f64; 3],
        /// Rotation about `z` in radians.
        yaw: f64,
    },
}

impl Object {
    /// Centre `(x, y)`.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::Object;
    /// assert_eq!(Object::Box { center: [0.2, -0.1], size: [0.1; 3], yaw: 0.3 }.center(), [0.2, -0.1]);
    /// ```
    pub fn center(&self) -> [f64; 2] {
        match self {
            Object::Mug { center, .. }
            | Object::Box { center, .. }
            | Object::Book { center, .. } => *center,
        }
    }

    /// Radius of a circle around the footprint.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::Object;
    /// let b = Object::Box { center: [0.0, 0.0], size: [0.06, 0.08, 0.1], yaw: 0.0 };
    /// assert!((b.footprint_radius() - 0.05).abs() < 1e-12); // half the diagonal
    /// assert_eq!(Object::Mug { center: [0.0, 0.0], radius: 0.04, height: 0.1 }.footprint_radius(), 0.04);
    /// ```
    pub fn footprint_radius(&self) -> f64 {
        match self {
            Object::Mug { radius, .. } => *radius,
            Object::Box { size, .. } | Object::Book { size, .. } => {
                0.5 * (size[0] * size[0] + size[1] * size[1]).sqrt()
            }
        }
    }

    /// Height above the table top.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::Object;
    /// assert_eq!(Object::Mug { center: [0.0, 0.0], radius: 0.04, height: 0.1 }.height(), 0.1);
    /// assert_eq!(Object::Box { center: [0.0, 0.0], size: [0.1, 0.1, 0.2], yaw: 0.0 }.height(), 0.2);
    /// ```
    pub fn height(&self) -> f64 {
        match self {
            Object::Mug { height, .. } => *height,
            Object::Box { size, .. } | Object::Book { size, .. } => size[2],
        }
    }

    /// Whether the world point `(x, y)` lies on the object's footprint.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::Object;
    /// let mug = Object::Mug { center: [0.0, 0.0], radius: 0.04, height: 0.1 };
    /// assert!(mug.covers(0.03, 0.02) && !mug.covers(0.03, 0.03)); // 0.036 in, 0.042 out
    /// ```
    pub fn covers(&self, x: f64, y: f64) -> bool {
        Footprint::of(self).covers(x, y)
    }

    fn check(&self, i: usize) -> Result<(), SimError> {
        let ok = match self {
            Object::Mug {
                center,
                radius,
                height,
            } => {
                center.iter().all(|v| v.is_finite())
                    && *radius > 0.0
                    && *radius <= MAX_EXTENT
                    && *height > 0.0
                    && *height <= MAX_EXTENT
            }
            Object::Box { center, size, yaw } | Object::Book { center, size, yaw } => {
                center.iter().all(|v| v.is_finite())
                    && size.iter().all(|v| *v > 0.0 && *v <= MAX_EXTENT)
                    && yaw.is_finite()
            }
        };
        if !ok {
            return Err(SimError::InvalidScene(format!(
                "object {i}: sizes must be positive and at most {MAX_EXTENT} m, got {self:?}"
            )));
        }
        Ok(())
    }
}

/// An object's footprint prepared for testing many points: the rotation's cosine and
/// sine taken once, and a bounding square that skips the points far from it without
/// changing any answer.
#[derive(Debug, Clone, Copy)]
struct Footprint {
    center: [f64; 2],
    /// Half the side of a square around `center` outside which no point is covered: the
    /// footprint radius, with a margin far above rounding.
    reach: f64,
    shape: FootprintShape,
}

#[derive(Debug, Clone, Copy)]
enum FootprintShape {
    /// A mug: covered within the squared radius.
    Disc { radius_squared: f64 },
    /// A box or book: covered within half its sides along its own axes.
    Rectangle { cos: f64, sin: f64, half: [f64; 2] },
}

impl Footprint {
    fn of(o: &Object) -> Self {
        let shape = match o {
            Object::Mug { radius, .. } => FootprintShape::Disc {
                radius_squared: radius * radius,
            },
            Object::Box { size, yaw, .. } | Object::Book { size, yaw, .. } => {
                FootprintShape::Rectangle {
                    cos: yaw.cos(),
                    sin: yaw.sin(),
                    half: [0.5 * size[0], 0.5 * size[1]],
                }
            }
        };
        Self {
            center: o.center(),
            reach: o.footprint_radius() * (1.0 + 1e-9) + 1e-12,
            shape,
        }
    }

    fn covers(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.center[0], y - self.center[1]);
        if dx.abs() > self.reach || dy.abs() > self.reach {
            return false;
        }
        match self.shape {
            FootprintShape::Disc { radius_squared } => dx.powi(2) + dy.powi(2) <= radius_squared,
            FootprintShape::Rectangle { cos, sin, half } => {
                let (u, v) = (cos * dx + sin * dy, -sin * dx + cos * dy);
                u.abs() <= half[0] && v.abs() <= half[1]
            }
        }
    }
}

/// A scene's ground truth prepared for many points ([`Scene::classes_at`], the truth
/// raster): every object's footprint prepared once.
pub(crate) struct ClassLookup<'a> {
    scene: &'a Scene,
    footprints: Vec<Footprint>,
}

impl<'a> ClassLookup<'a> {
    pub(crate) fn new(scene: &'a Scene) -> Self {
        Self {
            scene,
            footprints: scene.objects.iter().map(Footprint::of).collect(),
        }
    }

    /// [`Scene::class_at`].
    pub(crate) fn class_at(&self, x: f64, y: f64) -> u8 {
        if self.footprints.iter().any(|f| f.covers(x, y)) {
            CLASS_OBJECT
        } else if self.scene.on_table(x, y, 0.0) {
            CLASS_TABLE
        } else {
            CLASS_GROUND
        }
    }
}

/// A table-top world.
///
/// # Example
/// ```
/// use sogm_sim::scene::{Object, Scene, Table, CLASS_OBJECT};
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let mug = Object::Mug { center: [0.2, 0.1], radius: 0.04, height: 0.1 };
/// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![mug] };
/// scene.validate()?;
/// assert_eq!(scene.class_at(0.2, 0.1), CLASS_OBJECT);
/// assert_eq!(Scene::from_json(&scene.to_json())?, scene);
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Side lengths `(x, y)` of the floor square around the table centre, in metres.
    pub floor: [f64; 2],
    /// Whether walls 0.5 m high (class ground) stand along the floor square's border.
    pub walls: bool,
    /// The table.
    pub table: Table,
    /// The objects on the table.
    pub objects: Vec<Object>,
}

/// Settings of [`Scene::random`] (metres).
///
/// # Example
/// ```
/// use sogm_sim::scene::{Scene, SceneParams};
/// let p = SceneParams { n_objects: 3, walls: true, ..Default::default() };
/// let scene = Scene::random(9, &p)?;
/// assert_eq!((scene.objects.len(), scene.walls), (3, true));
/// assert!(scene.table.size[0] >= p.table_size[0] && scene.table.size[1] <= p.table_size[1]);
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SceneParams {
    /// Number of objects.
    pub n_objects: usize,
    /// Range of the table's side lengths.
    pub table_size: [f64; 2],
    /// Table height.
    pub table_height: f64,
    /// Margin of floor around the table on every side.
    pub floor_margin: f64,
    /// Smallest gap between objects, and between an object and the table edge.
    pub clearance: f64,
    /// Walls along the border of the floor square.
    pub walls: bool,
}

impl SceneParams {
    /// The most objects a random scene holds.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, SceneParams};
    /// let p = SceneParams { n_objects: SceneParams::MAX_OBJECTS + 1, ..SceneParams::default() };
    /// assert!(Scene::random(0, &p).is_err());
    /// ```
    pub const MAX_OBJECTS: usize = 64;

    /// Checks the parameters one by one; the first out of range is named, with what it
    /// must be and what it was.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::SceneParams;
    /// assert!(SceneParams::default().check().is_ok());
    /// let p = SceneParams { table_height: f64::INFINITY, ..SceneParams::default() };
    /// assert_eq!(
    ///     p.check().unwrap_err().to_string(),
    ///     "invalid scene: table_height: expected a height in (0.05, 100] m, got inf"
    /// );
    /// ```
    pub fn check(&self) -> Result<(), SimError> {
        let refuse = |argument: &str, expected: &str, got: String| {
            Err(SimError::InvalidScene(format!(
                "{argument}: expected {expected}, got {got}"
            )))
        };
        let [least, most] = self.table_size;
        if !(least > 0.0 && least <= most && most <= MAX_EXTENT) {
            return refuse(
                "table_size",
                &format!("side lengths (min, max) with 0 < min <= max <= {MAX_EXTENT} m"),
                format!("({least:?}, {most:?})"),
            );
        }
        if !(self.table_height > 0.05 && self.table_height <= MAX_EXTENT) {
            return refuse(
                "table_height",
                &format!("a height in (0.05, {MAX_EXTENT}] m"),
                format!("{:?}", self.table_height),
            );
        }
        // The floor is the table and this margin on every side; checked against the
        // largest table the sizes allow, so that no seed can draw a floor too large.
        if !(self.floor_margin >= 0.0 && most + 2.0 * self.floor_margin <= MAX_EXTENT) {
            return refuse(
                "floor_margin",
                &format!(
                    "a margin >= 0 m that keeps the floor (the largest table side, {most} m, \
                     and twice the margin) within {MAX_EXTENT} m"
                ),
                format!("{:?}", self.floor_margin),
            );
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return refuse(
                "clearance",
                "a finite gap >= 0 m",
                format!("{:?}", self.clearance),
            );
        }
        if self.n_objects > Self::MAX_OBJECTS {
            return refuse(
                "n_objects",
                &format!("at most {} objects", Self::MAX_OBJECTS),
                self.n_objects.to_string(),
            );
        }
        Ok(())
    }
}

impl Default for SceneParams {
    fn default() -> Self {
        Self {
            n_objects: 6,
            table_size: [1.2, 1.8],
            table_height: 0.72,
            floor_margin: 0.4,
            clearance: 0.15,
            walls: false,
        }
    }
}

impl Scene {
    /// Checks the scene: positive sizes, objects on the table top with room to spare,
    /// objects not overlapping.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Object, Scene, Table};
    /// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
    /// let off = Object::Mug { center: [0.6, 0.0], radius: 0.04, height: 0.1 }; // past the edge
    /// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![off] };
    /// assert!(scene.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), SimError> {
        let t = &self.table;
        let within = t
            .center
            .iter()
            .chain(&t.size)
            .chain(&self.floor)
            .chain([&t.height, &t.thickness])
            .all(|v| v.abs() <= MAX_EXTENT);
        if !within
            || t.size.iter().any(|&v| v <= 0.0)
            || t.height <= 0.0
            || t.thickness <= 0.0
            || t.thickness >= t.height
        {
            return Err(SimError::InvalidScene(format!(
                "table: expected positive sizes and a floor of at most {MAX_EXTENT} m, with \
                 0 < thickness < height, got {t:?} on a floor of {:?}",
                self.floor
            )));
        }
        if self.floor[0] < t.size[0] || self.floor[1] < t.size[1] {
            return Err(SimError::InvalidScene(format!(
                "floor {:?} is smaller than the table {:?}",
                self.floor, t.size
            )));
        }
        for (i, o) in self.objects.iter().enumerate() {
            o.check(i)?;
            let c = o.center();
            let r = o.footprint_radius();
            if (c[0] - t.center[0]).abs() + r > 0.5 * t.size[0]
                || (c[1] - t.center[1]).abs() + r > 0.5 * t.size[1]
            {
                return Err(SimError::InvalidScene(format!(
                    "object {i} at {c:?} is not entirely on the table top"
                )));
            }
            for (j, other) in self.objects[..i].iter().enumerate() {
                let d = ((c[0] - other.center()[0]).powi(2) + (c[1] - other.center()[1]).powi(2))
                    .sqrt();
                if d < r + other.footprint_radius() {
                    return Err(SimError::InvalidScene(format!(
                        "objects {j} and {i} overlap"
                    )));
                }
            }
        }
        Ok(())
    }

    /// A random scene, the same for the same seed and parameters: a table of random
    /// size, objects of random kind, size and pose placed by rejection sampling with the
    /// given clearance.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, SceneParams};
    /// let a = Scene::random(3, &SceneParams::default())?;
    /// assert_eq!(a, Scene::random(3, &SceneParams::default())?);
    /// assert_ne!(a, Scene::random(4, &SceneParams::default())?);
    /// assert_eq!(a.objects.len(), 6);
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn random(seed: u64, p: &SceneParams) -> Result<Scene, SimError> {
        p.check()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let size = [
            rng.random_range(p.table_size[0]..=p.table_size[1]),
            rng.random_range(p.table_size[0]..=p.table_size[1]),
        ];
        let table = Table {
            center: [0.0, 0.0],
            size,
            height: p.table_height,
            thickness: 0.03,
        };
        let mut objects: Vec<Object> = Vec::new();
        let mut tries = 0;
        while objects.len() < p.n_objects {
            tries += 1;
            if tries > 20_000 {
                return Err(SimError::InvalidScene(format!(
                    "could not place {} objects with clearance {} on a {:.2} x {:.2} table",
                    p.n_objects, p.clearance, size[0], size[1]
                )));
            }
            let kind = rng.random_range(0..3u8);
            let yaw = rng.random_range(0.0..std::f64::consts::PI);
            let mut center = [0.0, 0.0];
            let object = match kind {
                0 => Object::Mug {
                    center,
                    radius: rng.random_range(0.035..0.05),
                    height: rng.random_range(0.08..0.12),
                },
                1 => Object::Box {
                    center,
                    size: [
                        rng.random_range(0.08..0.2),
                        rng.random_range(0.08..0.2),
                        rng.random_range(0.05..0.15),
                    ],
                    yaw,
                },
                _ => Object::Book {
                    center,
                    size: [
                        rng.random_range(0.15..0.25),
                        rng.random_range(0.12..0.18),
                        0.03,
                    ],
                    yaw,
                },
            };
            let r = object.footprint_radius();
            let (hx, hy) = (
                0.5 * size[0] - r - p.clearance,
                0.5 * size[1] - r - p.clearance,
            );
            if hx <= 0.0 || hy <= 0.0 {
                continue;
            }
            center = [rng.random_range(-hx..hx), rng.random_range(-hy..hy)];
            let free = objects.iter().all(|o| {
                let oc = o.center();
                ((center[0] - oc[0]).powi(2) + (center[1] - oc[1]).powi(2)).sqrt()
                    >= r + o.footprint_radius() + p.clearance
            });
            if !free {
                continue;
            }
            objects.push(match object {
                Object::Mug { radius, height, .. } => Object::Mug {
                    center,
                    radius,
                    height,
                },
                Object::Box { size, yaw, .. } => Object::Box { center, size, yaw },
                Object::Book { size, yaw, .. } => Object::Book { center, size, yaw },
            });
        }
        let floor = [
            size[0] + 2.0 * p.floor_margin,
            size[1] + 2.0 * p.floor_margin,
        ];
        let scene = Scene {
            floor,
            walls: p.walls,
            table,
            objects,
        };
        scene.validate()?;
        Ok(scene)
    }

    /// The scene as JSON text ([`from_json`](Self::from_json) reads it back).
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, SceneParams};
    /// let scene = Scene::random(3, &SceneParams::default())?;
    /// assert_eq!(Scene::from_json(&scene.to_json())?, scene);
    /// assert!(Scene::from_json("{\"floor\": [1, 1]}").is_err()); // incomplete
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads and validates a scene from JSON text.
    ///
    /// # Errors
    /// [`SimError::InvalidScene`] for malformed JSON, unknown fields, or a scene that
    /// does not hold together (objects off the table or overlapping, sizes that are not
    /// positive).
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::Scene;
    /// let text = r#"{"floor": [2, 2], "walls": false,
    ///   "table": {"center": [0, 0], "size": [1, 1], "height": 0.7, "thickness": 0.03},
    ///   "objects": [{"kind": "mug", "center": [0.1, 0.1], "radius": 0.04, "height": 0.1}]}"#;
    /// let scene = Scene::from_json(text)?;
    /// assert_eq!(scene.objects.len(), 1);
    /// // a mug larger than the table does not hold together
    /// assert!(Scene::from_json(&text.replace("\"radius\": 0.04", "\"radius\": 2")).is_err());
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn from_json(text: &str) -> Result<Scene, SimError> {
        let scene: Scene = serde_json::from_str(text)
            .map_err(|e| SimError::InvalidScene(format!("scene file: {e}")))?;
        scene.validate()?;
        Ok(scene)
    }

    /// The ground-truth class of a world point, top-down: object over table over ground.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, SceneParams, CLASS_GROUND, CLASS_OBJECT, CLASS_TABLE};
    /// let scene = Scene::random(3, &SceneParams::default())?;
    /// let [cx, cy] = scene.table.center;
    /// let beside = cx + scene.table.size[0]; // past the table's edge
    /// assert_eq!(scene.class_at(beside, cy), CLASS_GROUND);
    /// let mug = scene.objects[0].center();
    /// assert_eq!(scene.class_at(mug[0], mug[1]), CLASS_OBJECT);
    /// assert!(scene.class_at(cx, cy) == CLASS_TABLE || scene.class_at(cx, cy) == CLASS_OBJECT);
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn class_at(&self, x: f64, y: f64) -> u8 {
        ClassLookup::new(self).class_at(x, y)
    }

    /// [`class_at`](Self::class_at) of many points, with the objects' footprints prepared
    /// once.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, SceneParams};
    /// let scene = Scene::random(3, &SceneParams::default())?;
    /// let points = [[0.0, 0.0], [0.3, -0.2], [5.0, 5.0], scene.objects[1].center()];
    /// let one_by_one: Vec<u8> = points.iter().map(|p| scene.class_at(p[0], p[1])).collect();
    /// assert_eq!(scene.classes_at(&points), one_by_one);
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn classes_at(&self, points: &[[f64; 2]]) -> Vec<u8> {
        let lookup = ClassLookup::new(self);
        points.iter().map(|p| lookup.class_at(p[0], p[1])).collect()
    }

    /// Whether `(x, y)` lies on the table top at least `margin` from its edge.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::scene::{Scene, Table};
    /// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
    /// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![] };
    /// assert!(scene.on_table(0.45, 0.0, 0.0));
    /// assert!(!scene.on_table(0.45, 0.0, 0.1)); // not 10 cm from the edge
    /// ```
    pub fn on_table(&self, x: f64, y: f64, margin: f64) -> bool {
        let t = &self.table;
        (x - t.center[0]).abs() <= 0.5 * t.size[0] - margin
            && (y - t.center[1]).abs() <= 0.5 * t.size[1] - margin
    }
}
