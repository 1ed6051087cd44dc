//! Scans on hostile geometry: rays whose origin and end points lie in the map, just
//! outside it, up to a million cells away, or anywhere at all (NaN, infinities, 1e300).
//! Where the points are within a million cells of the map, the scan must update exactly
//! the cells a plain reference gives: the exact traversal of every ray walked to its end
//! without clipping, each cell once per scan, a hit winning over a pass, hits outside the
//! map dropped. For any other input the scan is refused with the grid unchanged, or it
//! updates each cell at most once and keeps every value finite. Never a panic or a hang.
#![no_main]

use std::collections::BTreeSet;

use libfuzzer_sys::fuzz_target;
use sogm_core::grid::{CellTraversal, GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
use sogm_fuzz::{byte, numbers, size};

/// A coordinate along an axis of `size` cells, chosen by `selector` from `raw`, and
/// whether the reference can walk to it (within 2^20 cells of the map).
fn coordinate(selector: u8, raw: f64, size: f64) -> (f64, bool) {
    let unit = if raw.is_finite() {
        raw.abs().fract()
    } else {
        0.5
    };
    match selector % 4 {
        0 => (unit * size, true),
        1 => (unit * (size + 40.0) - 20.0, true),
        2 => {
            let sign = if raw.is_sign_negative() { -1.0 } else { 1.0 };
            let far = f64::from(1u32 << ((selector >> 2) % 21)) * (1.0 + unit);
            (if sign < 0.0 { -far } else { size + far }, true)
        }
        _ => (raw, false),
    }
}

fuzz_target!(|data: &[u8]| {
    let (w, h) = (size(data, 0, 70), size(data, 1, 40));
    let n_rays = size(data, 2, 6);
    let flags = byte(data, 3);
    let mut next = numbers(data, 18, 0.25);
    // A metric map with an offset origin, or one whose grid and world coordinates agree.
    let (resolution, world_origin) = if flags & 1 != 0 {
        (0.01, [-0.37, 0.2])
    } else {
        (1.0, [0.0, 0.0])
    };
    let geometry = GridGeometry::new(w, h, resolution, world_origin).expect("geometry");
    let mut exact = true;
    let mut point = |k: usize| {
        let (gx, ex) = coordinate(byte(data, 4 + 2 * k), next(), w as f64);
        let (gy, ey) = coordinate(byte(data, 5 + 2 * k), next(), h as f64);
        exact &= ex && ey;
        // World coordinates of grid coordinates (gx, gy).
        [
            world_origin[0] + gx * resolution,
            world_origin[1] + gy * resolution,
        ]
    };
    let origin = point(0);
    let ends: Vec<[f64; 2]> = (1..=n_rays).map(&mut point).collect();
    let hits: Vec<bool> = (0..n_rays).map(|i| flags >> (2 + i) & 1 != 0).collect();

    let model = InverseSensorModel::new(-0.4, 0.85).expect("model");
    let models = [LayerModel::new(1, model)];
    let mut grid =
        SemanticGrid::with_layer_names(geometry, &["anomaly", "obstacle"]).expect("grid");
    // Some evidence already there, so that a refused scan has something to keep.
    grid.integrate_ray(
        [
            world_origin[0] + 0.5 * resolution,
            world_origin[1] + 0.5 * resolution,
        ],
        [
            world_origin[0] + (w as f64 - 0.5) * resolution,
            world_origin[1] + 0.5 * resolution,
        ],
        true,
        &models,
    )
    .expect("the first ray");
    let before = grid.clone();

    let update = match grid.integrate_scan(origin, &ends, &hits, &models) {
        Ok(update) => update,
        Err(_) => {
            assert_eq!(grid, before, "a refused scan changed the grid");
            return;
        }
    };
    let n = grid.n_layers();
    let changed: Vec<usize> = (0..w * h)
        .filter(|&c| grid.counts()[c * n + 1] != before.counts()[c * n + 1])
        .collect();
    for &c in &changed {
        assert_eq!(
            grid.counts()[c * n + 1],
            before.counts()[c * n + 1] + 1,
            "cell {c}: twice"
        );
    }
    assert_eq!(changed.len(), update.passed_cells + update.hit_cells);
    assert!(grid.log_odds().iter().all(|v| v.is_finite()));
    assert!(
        (0..w * h).all(|c| grid.counts()[c * n] == 0),
        "the anomaly layer was touched"
    );

    if !exact {
        return;
    }
    // The reference: every ray walked to its end, cells outside the map skipped.
    let inside = |c: (i64, i64)| geometry.contains_cell(c.0, c.1);
    let grid_point = |p: [f64; 2]| geometry.to_grid_coords(p[0], p[1]);
    let cell_of = |p: [f64; 2]| geometry.world_to_cell_unbounded(p[0], p[1]);
    let hit_ends: Vec<(i64, i64)> = ends
        .iter()
        .zip(&hits)
        .filter(|(_, hit)| **hit)
        .map(|(e, _)| cell_of(*e))
        .collect();
    let hit_cells: BTreeSet<(i64, i64)> = hit_ends.iter().copied().filter(|&c| inside(c)).collect();
    let dropped = hit_ends.iter().filter(|&&c| !inside(c)).count();
    let mut passed = BTreeSet::new();
    for e in &ends {
        let end = cell_of(*e);
        for c in CellTraversal::new(grid_point(origin), grid_point(*e)) {
            if inside(c) && c != end && !hit_cells.contains(&c) {
                passed.insert(c);
            }
        }
    }
    let what = format!("{w} x {h}, origin {origin:?}, ends {ends:?}, hits {hits:?}");
    assert_eq!(update.dropped_hits, dropped, "{what}");
    assert_eq!(update.hit_cells, hit_cells.len(), "{what}");
    assert_eq!(update.passed_cells, passed.len(), "{what}");
    for (cells, value) in [(&hit_cells, model.hit), (&passed, model.pass)] {
        for &(ix, iy) in cells {
            let (ix, iy) = (ix as usize, iy as usize);
            let want = (before.log_odds_at(ix, iy, 1).expect("cell") + value).clamp(-2.0, 3.5);
            assert_eq!(
                grid.log_odds_at(ix, iy, 1).expect("cell"),
                want,
                "({ix}, {iy}): {what}"
            );
        }
    }
});
