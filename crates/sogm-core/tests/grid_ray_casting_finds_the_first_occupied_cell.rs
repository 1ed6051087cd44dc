//! Ray casting against a slab-intersection reference on random maps.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::grid::raycast::{RayCast, RayCastParams};
use sogm_core::grid::{GridError, GridGeometry, SemanticGrid};

const RES: f64 = 0.1;

/// A 40 x 30 map whose layer 1 is occupied (log-odds 2), free (-1) or never observed.
fn random_map(rng: &mut ChaCha8Rng) -> SemanticGrid {
    let geometry = GridGeometry::new(40, 30, RES, [-1.0, 0.5]).expect("geometry");
    let mut grid = SemanticGrid::with_layer_names(geometry, &["a", "b"]).expect("grid");
    for iy in 0..30 {
        for ix in 0..40 {
            match rng.random_range(0..20) {
                0 => grid.add_log_odds(ix, iy, 1, 2.0).expect("update"),
                1 => {} // never observed
                _ => grid.add_log_odds(ix, iy, 1, -1.0).expect("update"),
            }
        }
    }
    grid
}

/// The first stopping cell along the ray, from the interval of the ray inside every
/// cell of the map (slab intersection; random rays touch no corner exactly), and the
/// distance at which the ray enters it.
fn reference(
    grid: &SemanticGrid,
    o: [f64; 2],
    d: [f64; 2],
    p: &RayCastParams,
) -> Option<((usize, usize), f64, bool)> {
    let g = grid.geometry();
    let norm = d[0].hypot(d[1]);
    let (x0, y0) = ((o[0] - g.origin[0]) / RES, (o[1] - g.origin[1]) / RES);
    let (dx, dy) = (
        d[0] / norm * p.max_range / RES,
        d[1] / norm * p.max_range / RES,
    );
    let slab = |p0: f64, d: f64, i: usize| -> (f64, f64) {
        let (a, b) = ((i as f64 - p0) / d, (i as f64 + 1.0 - p0) / d);
        (a.min(b), a.max(b))
    };
    let mut crossed: Vec<(f64, (usize, usize))> = Vec::new();
    for iy in 0..g.height {
        for ix in 0..g.width {
            let (ax, bx) = slab(x0, dx, ix);
            let (ay, by) = slab(y0, dy, iy);
            let (t0, t1) = (ax.max(ay).max(0.0), bx.min(by).min(1.0));
            if t0 < t1 {
                crossed.push((t0, (ix, iy)));
            }
        }
    }
    crossed.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (t, (ix, iy)) in crossed {
        if grid.count_at(ix, iy, p.layer).expect("count") == 0 {
            if !p.ignore_unknown {
                return Some(((ix, iy), t * p.max_range, false));
            }
        } else if grid.probability(ix, iy, p.layer).expect("p") >= p.threshold {
            return Some(((ix, iy), t * p.max_range, true));
        }
    }
    None
}

#[test]
fn random_rays_stop_where_the_reference_stops() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut hits, mut unknown, mut free) = (0, 0, 0);
    for _ in 0..20 {
        let grid = random_map(&mut rng);
        for ignore_unknown in [false, true] {
            let p = RayCastParams {
                layer: 1,
                threshold: 0.7,
                max_range: rng.random_range(0.2..6.0),
                ignore_unknown,
            };
            let origins: Vec<[f64; 2]> = (0..25)
                .map(|_| [rng.random_range(-1.5..3.5), rng.random_range(0.0..4.0)])
                .collect();
            let directions: Vec<[f64; 2]> = (0..25)
                .map(|_| {
                    let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                    [a.cos(), a.sin()]
                })
                .collect();
            let found = grid.cast_rays(&origins, &directions, &p).expect("cast");
            for ((o, d), got) in origins.iter().zip(&directions).zip(found) {
                let want = reference(&grid, *o, *d, &p);
                match (got, want) {
                    (RayCast::Hit { cell, distance }, Some((c, r, true))) => {
                        hits += 1;
                        assert_eq!(cell, c);
                        assert!(
                            distance <= r + 1e-9 && r - distance < 1e-4,
                            "{distance} {r}"
                        );
                    }
                    (RayCast::Unknown { cell, distance }, Some((c, r, false))) => {
                        unknown += 1;
                        assert_eq!(cell, c);
                        assert!((distance - r).abs() < 1e-9, "{distance} {r}");
                    }
                    (RayCast::Free { distance }, None) => {
                        free += 1;
                        assert!((0.0..=p.max_range + 1e-12).contains(&distance));
                    }
                    (got, want) => panic!("{o:?} {d:?}: {got:?} vs {want:?}"),
                }
            }
        }
    }
    // Every outcome occurs, so each branch was compared.
    assert!(
        hits > 50 && unknown > 20 && free > 20,
        "{hits} {unknown} {free}"
    );
}

#[test]
fn a_free_ray_reports_how_far_it_was_checked() {
    let geometry = GridGeometry::new(10, 10, 1.0, [0.0, 0.0]).expect("geometry");
    let mut grid = SemanticGrid::with_layer_names(geometry, &["obstacle"]).expect("grid");
    for iy in 0..10 {
        for ix in 0..10 {
            grid.add_log_odds(ix, iy, 0, -1.0).expect("update");
        }
    }
    let p = RayCastParams {
        layer: 0,
        threshold: 0.5,
        max_range: 3.0,
        ignore_unknown: false,
    };
    let cast = |grid: &SemanticGrid, o: [f64; 2], d: [f64; 2], p: &RayCastParams| {
        grid.cast_rays(&[o], &[d], p).expect("cast")[0]
    };
    assert_eq!(
        cast(&grid, [2.5, 2.5], [1.0, 1.0], &p),
        RayCast::Free { distance: 3.0 }
    );
    let to_border = RayCastParams {
        max_range: 30.0,
        ..p
    };
    match cast(&grid, [2.5, 2.5], [0.0, 1.0], &to_border) {
        RayCast::Free { distance } => assert!((distance - 7.5).abs() < 1e-12),
        other => panic!("{other:?}"),
    }
    // A ray that never meets the map.
    assert_eq!(
        cast(&grid, [-5.0, -5.0], [-1.0, 0.0], &to_border),
        RayCast::Free { distance: 0.0 }
    );
    // From outside into the map: the first cell is entered 2.5 m away.
    grid.add_log_odds(0, 5, 0, 3.0).expect("update");
    assert_eq!(
        cast(&grid, [-2.5, 5.5], [1.0, 0.0], &to_border),
        RayCast::Hit {
            cell: (0, 5),
            distance: 2.5
        }
    );
}

#[test]
fn bad_rays_are_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let grid = random_map(&mut rng);
    let p = RayCastParams {
        layer: 1,
        threshold: 0.5,
        max_range: 1.0,
        ignore_unknown: false,
    };
    let o = [[0.0, 1.0]];
    let arg = |r: Result<Vec<RayCast>, GridError>| match r {
        Err(
            GridError::InvalidArgument { argument, .. } | GridError::NonFinite { argument, .. },
        ) => argument,
        Err(GridError::LayerIndexOutOfRange { .. }) => "layer",
        other => panic!("{other:?}"),
    };
    assert_eq!(arg(grid.cast_rays(&o, &[[0.0, 0.0]], &p)), "directions");
    assert_eq!(
        arg(grid.cast_rays(&o, &[[f64::NAN, 1.0]], &p)),
        "directions"
    );
    assert_eq!(
        arg(grid.cast_rays(&[[f64::INFINITY, 0.0]], &[[1.0, 0.0]], &p)),
        "origins"
    );
    assert_eq!(
        arg(grid.cast_rays(&[[0.0; 2]; 2], &[[1.0, 0.0]; 3], &p)),
        "origins"
    );
    for (bad, name) in [
        (
            RayCastParams {
                threshold: 1.0,
                ..p
            },
            "threshold",
        ),
        (
            RayCastParams {
                threshold: f64::NAN,
                ..p
            },
            "threshold",
        ),
        (
            RayCastParams {
                max_range: 0.0,
                ..p
            },
            "max_range",
        ),
        (RayCastParams { layer: 2, ..p }, "layer"),
    ] {
        assert_eq!(arg(grid.cast_rays(&o, &[[1.0, 0.0]], &bad)), name);
    }
}
