//! The mugs' collider shape: parry's cylinder with an exact, closed-form ray cast.
//!
//! Parry casts rays on a cylinder with GJK on its support map. Against an analytic
//! tracer of the scene (`tests/rays_hit_what_the_scene_describes.rs`) that answer was
//! wrong for about 2 % of the sensor rays that reach a mug (parry3d 0.31): hits up to a
//! centimetre above the mug's top, hits inside it, and mugs hit by rays that pass beside
//! them. [`ExactCylinder`] is a custom parry [`Shape`] that keeps the cylinder for
//! everything else (bounding box, point queries, mass) and intersects rays with the
//! side and the caps in closed form, in `f64`; rapier's BVH finds it like any collider.

use rapier3d::parry::bounding_volume::{Aabb, BoundingSphere};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::parry::query::{PointProjection, PointQuery, Ray, RayCast, RayIntersection};
use rapier3d::parry::shape::{Cylinder, FeatureId, Shape, ShapeType, TypedShape};
use rapier3d::prelude::{Real, Vector};

/// A cylinder along the local `y` axis, like parry's [`Cylinder`], whose ray casts are
/// exact.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ExactCylinder(pub(crate) Cylinder);

/// Which face bounds the ray's stretch inside the cylinder.
#[derive(Clone, Copy)]
enum Face {
    Side,
    Cap,
}

/// Where a ray first meets a cylinder.
enum Touch {
    /// The origin is inside a solid cylinder: at once, on no face.
    Inside,
    /// Entering through `Face` at the point from outside (`true`: the normal points
    /// outward), or leaving through it from inside a hollow cylinder (`false`: inward).
    Face(Face, [f64; 3], bool),
}

impl ExactCylinder {
    /// A cylinder of `half_height` along `y` and `radius`.
    pub(crate) fn new(half_height: Real, radius: Real) -> Self {
        Self(Cylinder::new(half_height, radius))
    }

    /// The stretch `[t0, t1]` of the ray's line inside the cylinder, with the face that
    /// bounds each end, or `None` when the line misses it.
    fn chord(&self, o: [f64; 3], d: [f64; 3]) -> Option<((f64, Face), (f64, Face))> {
        let (h, r) = (f64::from(self.0.half_height), f64::from(self.0.radius));
        // Between the caps.
        let (mut t0, mut t1) = ((f64::NEG_INFINITY, Face::Cap), (f64::INFINITY, Face::Cap));
        if d[1] == 0.0 {
            if o[1].abs() > h {
                return None;
            }
        } else {
            let (a, b) = ((-h - o[1]) / d[1], (h - o[1]) / d[1]);
            (t0.0, t1.0) = (a.min(b), a.max(b));
        }
        // Within the radius: |(o + t d)_xz|^2 <= r^2, solved from the point of closest
        // approach so that grazing rays lose no precision.
        let a = d[0] * d[0] + d[2] * d[2];
        if a == 0.0 {
            if o[0] * o[0] + o[2] * o[2] > r * r {
                return None;
            }
        } else {
            let tc = -(o[0] * d[0] + o[2] * d[2]) / a;
            let (cx, cz) = (o[0] + tc * d[0], o[2] + tc * d[2]);
            let miss = cx * cx + cz * cz - r * r;
            if miss > 0.0 {
                return None;
            }
            let half = (-miss / a).sqrt();
            if tc - half > t0.0 {
                t0 = (tc - half, Face::Side);
            }
            if tc + half < t1.0 {
                t1 = (tc + half, Face::Side);
            }
        }
        (t0.0 <= t1.0).then_some((t0, t1))
    }

    /// The time at which `ray` first meets the surface (at once from inside a solid
    /// cylinder), and how, or `None` when it does not; no range limit.
    fn touch(&self, ray: &Ray, solid: bool) -> Option<(f64, Touch)> {
        let o = ray.origin.to_array().map(f64::from);
        let d = ray.dir.to_array().map(f64::from);
        if d == [0.0; 3] {
            return None; // no ray at all, as parry answers one of zero length
        }
        let ((t0, entry), (t1, exit)) = self.chord(o, d)?;
        let at = |t: f64| [0, 1, 2].map(|k| o[k] + t * d[k]);
        if t1 < 0.0 {
            None
        } else if t0 >= 0.0 {
            Some((t0, Touch::Face(entry, at(t0), true)))
        } else if solid {
            Some((0.0, Touch::Inside))
        } else {
            Some((t1, Touch::Face(exit, at(t1), false)))
        }
    }

    /// The outward normal of `face` at the point `p`.
    fn normal(face: Face, p: [f64; 3]) -> Vector {
        match face {
            Face::Cap => Vector::new(0.0, p[1].signum() as Real, 0.0),
            Face::Side => Vector::new(p[0] as Real, 0.0, p[2] as Real).normalize_or_zero(),
        }
    }
}

impl RayCast for ExactCylinder {
    fn cast_local_ray(&self, ray: &Ray, max_time_of_impact: Real, solid: bool) -> Option<Real> {
        // Without the normal: the world's casts need only the time of impact.
        let (t, _) = self.touch(ray, solid)?;
        Some(t as Real).filter(|&t| t <= max_time_of_impact)
    }

    fn cast_local_ray_and_get_normal(
        &self,
        ray: &Ray,
        max_time_of_impact: Real,
        solid: bool,
    ) -> Option<RayIntersection> {
        let (t, touch) = self.touch(ray, solid)?;
        let normal = match touch {
            Touch::Inside => Vector::ZERO,
            Touch::Face(face, p, outward) => {
                let n = Self::normal(face, p);
                if outward { n } else { -n }
            }
        };
        let t = t as Real;
        (t <= max_time_of_impact).then(|| RayIntersection::new(t, normal, FeatureId::Unknown))
    }
}

impl PointQuery for ExactCylinder {
    fn project_local_point(&self, pt: Vector, solid: bool) -> PointProjection {
        self.0.project_local_point(pt, solid)
    }

    fn project_local_point_and_get_feature(&self, pt: Vector) -> (PointProjection, FeatureId) {
        self.0.project_local_point_and_get_feature(pt)
    }
}

impl Shape for ExactCylinder {
    fn compute_local_aabb(&self) -> Aabb {
        self.0.compute_local_aabb()
    }

    fn compute_local_bounding_sphere(&self) -> BoundingSphere {
        self.0.compute_local_bounding_sphere()
    }

    fn clone_dyn(&self) -> Box<dyn Shape> {
        Box::new(*self)
    }

    fn scale_dyn(&self, scale: Vector, num_subdivisions: u32) -> Option<Box<dyn Shape>> {
        if scale.x == scale.z {
            let c = self.0.scaled(scale, num_subdivisions)?.left()?;
            Some(Box::new(Self(c)))
        } else {
            // Not a cylinder any more: parry's convex polyhedron.
            self.0.scale_dyn(scale, num_subdivisions)
        }
    }

    fn mass_properties(&self, density: Real) -> MassProperties {
        self.0.mass_properties(density)
    }

    fn shape_type(&self) -> ShapeType {
        ShapeType::Custom
    }

    fn as_typed_shape(&self) -> TypedShape<'_> {
        TypedShape::Custom(self)
    }

    fn ccd_thickness(&self) -> Real {
        self.0.ccd_thickness()
    }

    fn ccd_angular_thickness(&self) -> Real {
        self.0.ccd_angular_thickness()
    }

    fn is_convex(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cast(c: &ExactCylinder, o: [Real; 3], d: [Real; 3], solid: bool) -> Option<(Real, Vector)> {
        let ray = Ray::new(Vector::from_array(o), Vector::from_array(d));
        c.cast_local_ray_and_get_normal(&ray, 10.0, solid)
            .map(|i| (i.time_of_impact, i.normal))
    }

    #[test]
    fn rays_enter_through_the_side_and_the_caps_with_outward_normals() {
        let c = ExactCylinder::new(0.5, 0.25);
        let (t, n) = cast(&c, [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], true).expect("side");
        assert!((t - 0.75).abs() < 1e-6 && (n - Vector::new(-1.0, 0.0, 0.0)).length() < 1e-6);
        let (t, n) = cast(&c, [0.1, 2.0, 0.0], [0.0, -1.0, 0.0], true).expect("top cap");
        assert!((t - 1.5).abs() < 1e-6 && n == Vector::new(0.0, 1.0, 0.0));
        // Along the axis, beside the cylinder, and pointing away: misses.
        assert!(cast(&c, [0.3, 2.0, 0.0], [0.0, -1.0, 0.0], true).is_none());
        assert!(cast(&c, [-1.0, 0.6, 0.0], [1.0, 0.0, 0.0], true).is_none());
        assert!(cast(&c, [-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], true).is_none());
        // A slanted ray over the rim: through the top cap, not the side.
        let d = Vector::new(1.0, -1.0, 0.0).normalize();
        let (t, n) = cast(&c, [-0.5, 1.0, 0.0], d.to_array(), true).expect("cap");
        let p = Vector::new(-0.5, 1.0, 0.0) + d * t;
        assert!((p.y - 0.5).abs() < 1e-6 && p.x.abs() <= 0.25 && n.y == 1.0);
        // The direction need not be a unit vector: times are in its length.
        let (t, _) = cast(&c, [-1.0, 0.0, 0.0], [2.0, 0.0, 0.0], true).expect("side");
        assert!((t - 0.375).abs() < 1e-6);
        // No direction: no ray, from outside or inside.
        assert!(cast(&c, [-1.0, 0.0, 0.0], [0.0; 3], true).is_none());
        assert!(cast(&c, [0.0; 3], [0.0; 3], false).is_none());
        // Beyond the range.
        let far = Ray::new(Vector::new(-20.0, 0.0, 0.0), Vector::X);
        assert!(c.cast_local_ray(&far, 10.0, true).is_none());
    }

    #[test]
    fn the_time_of_impact_alone_is_the_one_with_the_normal() {
        let c = ExactCylinder::new(0.06, 0.045);
        for i in 0..500 {
            let a = i as Real * 0.0927;
            let o = Vector::new(0.2 * a.cos(), 0.1 * (3.0 * a).sin(), 0.2 * a.sin());
            let d = Vector::new(-a.cos() + 0.3 * (5.0 * a).sin(), -0.4 * a.sin(), -a.sin());
            for solid in [true, false] {
                for (ray, max) in [(Ray::new(o, d), 5.0), (Ray::new(o * 0.1, d), 0.05)] {
                    let with = c.cast_local_ray_and_get_normal(&ray, max, solid);
                    let alone = c.cast_local_ray(&ray, max, solid);
                    assert_eq!(
                        alone,
                        with.map(|i| i.time_of_impact),
                        "ray {i}, solid {solid}"
                    );
                }
            }
        }
    }

    #[test]
    fn from_inside_a_solid_cylinder_is_hit_at_once_a_hollow_one_where_the_ray_leaves() {
        let c = ExactCylinder::new(0.5, 0.25);
        let (t, _) = cast(&c, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], true).expect("solid");
        assert_eq!(t, 0.0);
        let (t, n) = cast(&c, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], false).expect("hollow");
        assert!((t - 0.25).abs() < 1e-6 && (n - Vector::new(0.0, 0.0, -1.0)).length() < 1e-6);
        let (t, n) = cast(&c, [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], false).expect("hollow cap");
        assert!((t - 0.5).abs() < 1e-6 && n == Vector::new(0.0, -1.0, 0.0));
    }

    #[test]
    fn the_exact_cast_agrees_with_parrys_where_gjk_converges() {
        // Head-on rays from afar, where parry's GJK cast is reliable: the same hits, up
        // to GJK's tolerance (its hits differ by up to 0.1 mm here).
        let c = ExactCylinder::new(0.06, 0.045);
        for i in 0..200 {
            let a = i as Real * 0.0314;
            let o = Vector::new(1.0 * a.cos(), 0.03 * a.sin(), 1.0 * a.sin());
            let d = (Vector::new(0.01 * a.sin(), 0.0, 0.0) - o).normalize();
            let ray = Ray::new(o, d);
            let ours = c.cast_local_ray(&ray, 5.0, true).expect("hit");
            let parrys = c.0.cast_local_ray(&ray, 5.0, true).expect("hit");
            assert!((ours - parrys).abs() < 5e-4, "{ours} against {parrys}");
        }
    }
}
