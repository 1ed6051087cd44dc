//! An independent ray tracer of a scene as its documentation describes it, to check the
//! rapier world against: every solid (floor slab, walls, table top, legs, objects) as an
//! analytic shape, intersected with a ray in `f64`.
//!
//! The world's colliders are `f32` and parry's cylinders are support-mapped, so a hit
//! cannot be compared to the exact one bit for bit, and a ray that grazes an edge may or
//! may not touch it. [`check_cast`] therefore brackets: it grows and shrinks every solid
//! by a tolerance, and a cast is right when it hits no earlier than the first grown solid,
//! no later than the first shrunk one, on a solid of the class it reports.
use sogm_sim::scene::{CLASS_GROUND, CLASS_OBJECT, CLASS_TABLE, Object, Scene};
use sogm_sim::world::Hit;

/// One solid of the scene.
#[derive(Debug, Clone, Copy)]
pub enum Solid {
    /// A box turned by `yaw` about `z`.
    Cuboid {
        /// Centre `(x, y, z)`.
        center: [f64; 3],
        /// Half extents along the box's own axes.
        half: [f64; 3],
        /// Rotation about `z` in radians.
        yaw: f64,
        /// Ground-truth class.
        class: u8,
    },
    /// An upright cylinder from `z[0]` to `z[1]`.
    Cylinder {
        /// Axis `(x, y)`.
        axis: [f64; 2],
        /// Radius.
        radius: f64,
        /// Bottom and top heights.
        z: [f64; 2],
        /// Ground-truth class.
        class: u8,
    },
}

/// The interval `[t0, t1]` of `t` where `o + t d` lies in `[lo, hi]`, along one axis.
fn slab(o: f64, d: f64, lo: f64, hi: f64) -> (f64, f64) {
    if d == 0.0 {
        if (lo..=hi).contains(&o) {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (f64::INFINITY, f64::NEG_INFINITY)
        }
    } else {
        let (a, b) = ((lo - o) / d, (hi - o) / d);
        (a.min(b), a.max(b))
    }
}

impl Solid {
    /// Its ground-truth class.
    pub fn class(&self) -> u8 {
        match *self {
            Solid::Cuboid { class, .. } | Solid::Cylinder { class, .. } => class,
        }
    }

    /// The stretch `[t0, t1]` of the ray `o + t d`, `t >= 0`, inside the solid grown by
    /// `grow` metres on every side (shrunk when negative), or `None` when the ray misses.
    pub fn inside(&self, o: [f64; 3], d: [f64; 3], grow: f64) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
        let mut clip = |(a, b): (f64, f64)| {
            t0 = t0.max(a);
            t1 = t1.min(b);
        };
        match *self {
            Solid::Cuboid {
                center, half, yaw, ..
            } => {
                let (s, c) = yaw.sin_cos();
                let (px, py) = (o[0] - center[0], o[1] - center[1]);
                // The ray in the box's own frame.
                let local_o = [c * px + s * py, -s * px + c * py, o[2] - center[2]];
                let local_d = [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]];
                for k in 0..3 {
                    let h = half[k] + grow;
                    if h <= 0.0 {
                        return None;
                    }
                    clip(slab(local_o[k], local_d[k], -h, h));
                }
            }
            Solid::Cylinder {
                axis, radius, z, ..
            } => {
                let r = radius + grow;
                if r <= 0.0 || z[1] - z[0] + 2.0 * grow <= 0.0 {
                    return None;
                }
                clip(slab(o[2], d[2], z[0] - grow, z[1] + grow));
                let (px, py) = (o[0] - axis[0], o[1] - axis[1]);
                let a = d[0] * d[0] + d[1] * d[1];
                let b = 2.0 * (px * d[0] + py * d[1]);
                let c = px * px + py * py - r * r;
                if a == 0.0 {
                    if c > 0.0 {
                        return None;
                    }
                } else {
                    let disc = b * b - 4.0 * a * c;
                    if disc < 0.0 {
                        return None;
                    }
                    // The roots without cancellation.
                    let q = -0.5 * (b + b.signum() * disc.sqrt());
                    let (r0, r1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
                    clip((r0.min(r1), r0.max(r1)));
                }
            }
        }
        (t0 <= t1).then_some((t0, t1))
    }

    /// A point on an edge of a box or the rim of a cylinder, chosen by `u` in `[0, 1)^3`:
    /// where rounding decides whether a ray touches the solid.
    pub fn edge_point(&self, u: [f64; 3]) -> [f64; 3] {
        match *self {
            Solid::Cuboid {
                center, half, yaw, ..
            } => {
                // Two coordinates at a face, the third anywhere along the edge.
                let free = ((u[0] * 3.0) as usize).min(2);
                let corner = (u[2] * 4.0) as usize;
                let mut sides = [corner & 1 == 1, corner & 2 == 2].into_iter();
                let local = [0, 1, 2].map(|k| {
                    if k == free {
                        (2.0 * u[1] - 1.0) * half[k]
                    } else if sides.next().unwrap_or(false) {
                        half[k]
                    } else {
                        -half[k]
                    }
                });
                let (s, c) = yaw.sin_cos();
                [
                    center[0] + c * local[0] - s * local[1],
                    center[1] + s * local[0] + c * local[1],
                    center[2] + local[2],
                ]
            }
            Solid::Cylinder {
                axis, radius, z, ..
            } => {
                let a = u[0] * std::f64::consts::TAU;
                let h = if u[1] < 0.5 { z[0] } else { z[1] };
                [axis[0] + radius * a.cos(), axis[1] + radius * a.sin(), h]
            }
        }
    }
}

/// Every solid of `scene`, from what its documentation and the world's say: a floor slab
/// 2 cm thick with its top at `z = 0`, 5 m wider than the floor square on every side;
/// walls 0.5 m high and 5 cm thick just outside the floor square's border (5 cm longer at
/// each end), class ground; the table top, of `thickness` below `height`; four legs 4 cm
/// square from the floor to the top, their outer faces 5 cm in from the top's edges,
/// class table; the objects standing on the top, class object.
pub fn solids(scene: &Scene) -> Vec<Solid> {
    let t = &scene.table;
    let [cx, cy] = t.center;
    let cuboid = |center: [f64; 3], half: [f64; 3], yaw: f64, class: u8| Solid::Cuboid {
        center,
        half,
        yaw,
        class,
    };
    let (fx, fy) = (0.5 * scene.floor[0], 0.5 * scene.floor[1]);
    let mut out = vec![cuboid(
        [cx, cy, -0.01],
        [fx + 5.0, fy + 5.0, 0.01],
        0.0,
        CLASS_GROUND,
    )];
    if scene.walls {
        for (x, y, hx, hy) in [
            (cx - fx - 0.025, cy, 0.025, fy + 0.05),
            (cx + fx + 0.025, cy, 0.025, fy + 0.05),
            (cx, cy - fy - 0.025, fx + 0.05, 0.025),
            (cx, cy + fy + 0.025, fx + 0.05, 0.025),
        ] {
            out.push(cuboid([x, y, 0.25], [hx, hy, 0.25], 0.0, CLASS_GROUND));
        }
    }
    let (tx, ty) = (0.5 * t.size[0], 0.5 * t.size[1]);
    out.push(cuboid(
        [cx, cy, t.height - 0.5 * t.thickness],
        [tx, ty, 0.5 * t.thickness],
        0.0,
        CLASS_TABLE,
    ));
    let under = t.height - t.thickness;
    for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
        out.push(cuboid(
            [cx + sx * (tx - 0.07), cy + sy * (ty - 0.07), 0.5 * under],
            [0.02, 0.02, 0.5 * under],
            0.0,
            CLASS_TABLE,
        ));
    }
    for o in &scene.objects {
        out.push(match *o {
            Object::Mug {
                center,
                radius,
                height,
            } => Solid::Cylinder {
                axis: center,
                radius,
                z: [t.height, t.height + height],
                class: CLASS_OBJECT,
            },
            Object::Box { center, size, yaw } | Object::Book { center, size, yaw } => cuboid(
                [center[0], center[1], t.height + 0.5 * size[2]],
                [0.5 * size[0], 0.5 * size[1], 0.5 * size[2]],
                yaw,
                CLASS_OBJECT,
            ),
        });
    }
    out
}

/// Checks a world's answer `hit` to the ray from `origin` along the unit vector `dir` up
/// to `max_range` against the `solids`, grown and shrunk by `tolerance` metres: no hit
/// before the first grown solid, none after the first shrunk one, a miss only when no
/// shrunk solid lies within range, and the reported class that of a grown solid
/// containing the hit point. The message says what is wrong.
pub fn check_cast(
    solids: &[Solid],
    hit: Option<Hit>,
    origin: [f64; 3],
    dir: [f64; 3],
    max_range: f64,
    tolerance: f64,
) -> Result<(), String> {
    let first = |grow: f64| {
        solids
            .iter()
            .filter_map(|s| s.inside(origin, dir, grow))
            .map(|(t0, _)| t0)
            .fold(f64::INFINITY, f64::min)
    };
    let (earliest, surely) = (first(tolerance), first(-tolerance));
    let Some(hit) = hit else {
        return if surely <= max_range - tolerance {
            Err(format!(
                "missed: a solid is surely hit at {surely} m, within the range {max_range}"
            ))
        } else {
            Ok(())
        };
    };
    let d = hit.distance;
    if !(d >= earliest - tolerance && d <= surely + tolerance && d <= max_range + tolerance) {
        return Err(format!(
            "hit at {d} m: expected between {earliest} and {surely} m, and at most {max_range}"
        ));
    }
    let on_its_class = solids.iter().any(|s| {
        s.class() == hit.class
            && s.inside(origin, dir, tolerance)
                .is_some_and(|(t0, t1)| t0 <= d + tolerance && d <= t1 + tolerance)
    });
    if !on_its_class {
        return Err(format!(
            "hit at {d} m reports class {}, which no solid there has",
            hit.class
        ));
    }
    let expected = [0, 1, 2].map(|k| origin[k] + d * dir[k]);
    if expected
        .iter()
        .zip(&hit.point)
        .any(|(a, b)| (a - b).abs() > tolerance)
    {
        return Err(format!(
            "hit point {:?}, expected {expected:?} at {d} m",
            hit.point
        ));
    }
    Ok(())
}
