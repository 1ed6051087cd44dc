//! Reframing a map (any window of its cell lattice) and growing it to cover new ground
//! keep every cell's values and world position, leave new cells unknown, and let mapping
//! go on exactly as in a map that was large enough from the start.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::grid::{GridError, GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};

fn random_grid(rng: &mut ChaCha8Rng, w: usize, h: usize) -> SemanticGrid {
    let geometry = GridGeometry::new(w, h, 0.05, [-0.37, 1.21]).expect("geometry");
    let mut g = SemanticGrid::with_layer_names(geometry, &["a", "b", "c"]).expect("grid");
    for _ in 0..3 * w * h {
        let (ix, iy, layer) = (
            rng.random_range(0..w),
            rng.random_range(0..h),
            rng.random_range(0..3),
        );
        g.add_log_odds(ix, iy, layer, rng.random_range(-1.0..1.0))
            .expect("update");
    }
    g
}

/// Every cell of `window`, which is `g` reframed at `(ix0, iy0)`, holds the values of
/// the cell of `g` it lies on, or nothing where `g` has no cell; and its centre lies in
/// that cell of `g`.
fn assert_cells_in_place(g: &SemanticGrid, window: &SemanticGrid, ix0: i64, iy0: i64) {
    let (gw, w) = (g.geometry(), window.geometry());
    for jy in 0..w.height {
        for jx in 0..w.width {
            let (ix, iy) = (ix0 + jx as i64, iy0 + jy as i64);
            let centre = w.cell_center(jx as i64, jy as i64);
            assert_eq!(
                gw.world_to_cell_unbounded(centre[0], centre[1]),
                (ix, iy),
                "cell ({jx}, {jy}) of the window at ({ix0}, {iy0})"
            );
            for layer in 0..3 {
                let (l, c) = if gw.contains_cell(ix, iy) {
                    let (ix, iy) = (ix as usize, iy as usize);
                    (
                        g.log_odds_at(ix, iy, layer).expect("read"),
                        g.count_at(ix, iy, layer).expect("read"),
                    )
                } else {
                    (0.0, 0)
                };
                assert_eq!(window.log_odds_at(jx, jy, layer).expect("read"), l);
                assert_eq!(window.count_at(jx, jy, layer).expect("read"), c);
            }
        }
    }
}

#[test]
fn a_window_inside_overlapping_or_outside_the_map_holds_the_cells_it_lies_on() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let g = random_grid(&mut rng, 13, 9);
    for _ in 0..300 {
        let (ix0, iy0) = (rng.random_range(-20..20), rng.random_range(-15..15));
        let (w, h) = (rng.random_range(1..30), rng.random_range(1..25));
        let window = g.reframe(ix0, iy0, w, h).expect("reframe");
        assert_eq!((window.geometry().width, window.geometry().height), (w, h));
        assert_eq!(window.layers(), g.layers());
        assert_cells_in_place(&g, &window, ix0, iy0);
    }
}

#[test]
fn inside_the_map_reframing_is_cropping() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let g = random_grid(&mut rng, 13, 9);
    for (ix0, iy0, w, h) in [(0, 0, 13, 9), (3, 2, 5, 4), (12, 8, 1, 1)] {
        let cropped = g.crop(ix0, iy0, w, h).expect("crop");
        let reframed = g.reframe(ix0 as i64, iy0 as i64, w, h).expect("reframe");
        assert!(cropped == reframed, "window ({ix0}, {iy0}, {w}, {h})");
    }
    // The whole map reframed onto itself is an equal copy.
    assert!(g.reframe(0, 0, 13, 9).expect("reframe") == g);
}

#[test]
fn growing_and_cropping_back_gives_the_map_again() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let g = random_grid(&mut rng, 13, 9);
    let grown = g.reframe(-7, -4, 30, 20).expect("grow");
    let back = grown.crop(7, 4, 13, 9).expect("crop back");
    assert_eq!(back.log_odds(), g.log_odds());
    assert_eq!(back.counts(), g.counts());
    for k in 0..2 {
        assert!((back.geometry().origin[k] - g.geometry().origin[k]).abs() < 1e-12);
    }
}

#[test]
fn mapping_into_a_grown_map_goes_on_as_in_a_large_map_from_the_start() {
    let models = [
        LayerModel::new(0, InverseSensorModel::new(-0.4, 0.85).expect("model")),
        LayerModel::new(2, InverseSensorModel::new(-0.2, 0.6).expect("model")),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let small_geometry = GridGeometry::new(40, 30, 0.05, [0.0, 0.0]).expect("geometry");
    let mut small = SemanticGrid::with_layer_names(small_geometry, &["a", "b", "c"]).expect("grid");
    // The large map from the start, on the same lattice: the small one grown first.
    let mut large = small.reframe(-25, -10, 100, 60).expect("grow");
    let scan = |rng: &mut ChaCha8Rng, reach: f64| {
        let origin = [rng.random_range(0.3..1.7), rng.random_range(0.3..1.2)];
        let ends: Vec<[f64; 2]> = (0..50)
            .map(|_| {
                let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let r = rng.random_range(0.05..reach);
                [origin[0] + r * a.cos(), origin[1] + r * a.sin()]
            })
            .collect();
        let hits: Vec<bool> = (0..50).map(|_| rng.random_bool(0.7)).collect();
        (origin, ends, hits)
    };
    // Scans that stay inside the small map, into both.
    for _ in 0..20 {
        let (origin, ends, hits) = scan(&mut rng, 0.28);
        small
            .integrate_scan(origin, &ends, &hits, &models)
            .expect("scan");
        large
            .integrate_scan(origin, &ends, &hits, &models)
            .expect("scan");
    }
    // The small map grows, then scans reach far beyond where it was.
    let mut grown = small.reframe(-25, -10, 100, 60).expect("grow");
    for _ in 0..20 {
        let (origin, ends, hits) = scan(&mut rng, 1.5);
        grown
            .integrate_scan(origin, &ends, &hits, &models)
            .expect("scan");
        large
            .integrate_scan(origin, &ends, &hits, &models)
            .expect("scan");
    }
    assert!(grown == large);
    assert!(grown.counts().iter().filter(|&&c| c > 0).count() > small.counts().len() / 3);
}

#[test]
fn growing_to_cover_keeps_the_map_and_covers_the_points_and_no_more() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let g = random_grid(&mut rng, 13, 9);
    let gg = *g.geometry();
    for _ in 0..200 {
        let points: Vec<[f64; 2]> = (0..rng.random_range(0..4))
            .map(|_| [rng.random_range(-2.0..2.0), rng.random_range(-1.0..3.0)])
            .collect();
        let margin = rng.random_range(0.0..0.3);
        let grown = g.grown_to_cover(&points, margin).expect("grow");
        let w = *grown.geometry();
        // Where the old map's first cell went: the grown map is a reframe of it.
        let (ox, oy) = w.world_to_cell_unbounded(gg.cell_center(0, 0)[0], gg.cell_center(0, 0)[1]);
        assert!(ox >= 0 && oy >= 0);
        assert_cells_in_place(&g, &grown, -ox, -oy);
        // Every point with its margin is covered.
        let mut lo = [ox, oy];
        let mut hi = [ox + gg.width as i64 - 1, oy + gg.height as i64 - 1];
        for p in &points {
            for c in [
                [p[0] - margin, p[1] - margin],
                [p[0] + margin, p[1] + margin],
            ] {
                let (ix, iy) = w.world_to_cell_unbounded(c[0], c[1]);
                assert!(w.contains_cell(ix, iy), "{c:?} outside {w}");
                lo = [lo[0].min(ix), lo[1].min(iy)];
                hi = [hi[0].max(ix), hi[1].max(iy)];
            }
        }
        // And nothing more: the grown map's edges are those of the map or a point.
        assert_eq!(lo, [0, 0]);
        assert_eq!(hi, [w.width as i64 - 1, w.height as i64 - 1]);
    }
    // Points already on the map: an equal copy.
    assert!(g.grown_to_cover(&[[0.0, 1.5]], 0.01).expect("grow") == g);
}

#[test]
fn points_on_cell_borders_are_covered_in_the_grown_maps_own_arithmetic() {
    // The grown map finds cells from its own origin, the old map's cell corner up to
    // rounding: a point on a border there must still be in the grown map. (Found by the
    // `grid_reframe` fuzz target: (-0.35, 1.15) fell one cell past the top edge.)
    let geometry = GridGeometry::new(7, 5, 0.05, [-1.3, 0.45]).expect("geometry");
    let g = SemanticGrid::with_layer_names(geometry, &["a", "b"]).expect("grid");
    let mut missed = 0;
    for kx in -80..80 {
        for ky in -80..80 {
            let p = [-1.3 + 0.0125 * kx as f64, 0.45 + 0.0125 * ky as f64];
            for margin in [0.0, 0.0125, 0.05] {
                let grown = g.grown_to_cover(&[p], margin).expect("grow");
                let w = grown.geometry();
                for c in [
                    [p[0] - margin, p[1] - margin],
                    [p[0] + margin, p[1] + margin],
                ] {
                    missed += usize::from(w.world_to_cell(c[0], c[1]).is_none());
                }
            }
        }
    }
    assert_eq!(missed, 0);
}

#[test]
fn windows_and_covers_that_cannot_be_made_are_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let g = random_grid(&mut rng, 13, 9);
    let named = |r: Result<SemanticGrid, GridError>| match r {
        Err(GridError::InvalidArgument { argument, .. }) => argument.to_string(),
        Err(GridError::NonFinite { argument, .. }) => format!("non-finite {argument}"),
        Err(GridError::TooLarge { .. }) => "too large".to_string(),
        Err(e) => panic!("refused as {e}"),
        Ok(_) => panic!("accepted"),
    };
    assert_eq!(named(g.reframe(0, 0, 0, 5)), "window");
    assert_eq!(named(g.reframe(i64::MAX, 0, 2, 1)), "window");
    assert_eq!(named(g.reframe(0, 0, 1 << 20, 1 << 20)), "too large");
    assert_eq!(named(g.grown_to_cover(&[[0.0, 0.0]], f64::NAN)), "margin");
    assert_eq!(named(g.grown_to_cover(&[[0.0, 0.0]], -1.0)), "margin");
    assert_eq!(
        named(g.grown_to_cover(&[[0.0, 0.0], [f64::INFINITY, 0.0]], 0.0)),
        "non-finite points"
    );
    assert_eq!(named(g.grown_to_cover(&[[1e9, 1e9]], 0.0)), "points/margin");
    assert_eq!(
        named(g.grown_to_cover(&[[1e300, -1e300]], 0.0)),
        "points/margin"
    );
    assert_eq!(
        named(g.grown_to_cover(&[[0.0, 0.0]], 1e300)),
        "points/margin"
    );
}
