//! Path traversal on hostile polylines: points in the map, on cell borders and corners,
//! repeated, along a border, at the map's edge, and not in the map at all (NaN,
//! infinities, 1e300). A path outside the map or not finite is refused; an accepted
//! one lists cells of the map, each step a neighbour of the one before (never the same
//! cell twice in a row), from the first point's cell to the last point's, with finite
//! distances that never decrease and never exceed the polyline's length. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::grid::GridGeometry;
use sogm_core::path::traverse_path;
use sogm_fuzz::{byte, numbers, size};

fuzz_target!(|data: &[u8]| {
    let (w, h) = (size(data, 0, 60), size(data, 1, 60));
    let n_points = byte(data, 2) as usize % 8;
    let flags = byte(data, 3);
    let (resolution, origin) = if flags & 1 != 0 {
        (0.05, [-1.3, 0.45])
    } else {
        (1.0, [0.0, 0.0])
    };
    let geometry = GridGeometry::new(w, h, resolution, origin).expect("geometry");
    let mut next = numbers(data, 8, 0.5);
    // A coordinate in grid units: on the lattice of quarter cells (borders, corners and
    // centres), anywhere in the map, or raw.
    let mut coordinate = |k: usize, size: usize| {
        let raw = next();
        match (flags >> (1 + k % 3)) % 3 {
            0 => f64::from((raw.to_bits() % (4 * size as u64 + 1)) as u32) * 0.25,
            1 if raw.is_finite() => raw.abs().fract() * size as f64,
            _ => raw,
        }
    };
    let points: Vec<[f64; 2]> = (0..n_points)
        .map(|i| {
            let (gx, gy) = (coordinate(2 * i, w), coordinate(2 * i + 1, h));
            [origin[0] + gx * resolution, origin[1] + gy * resolution]
        })
        .collect();
    let Ok(steps) = traverse_path(&geometry, &points) else {
        assert!(
            points.is_empty()
                || points
                    .iter()
                    .any(|p| geometry.world_to_cell(p[0], p[1]).is_none()),
            "refused a path of points in the map: {points:?}"
        );
        return;
    };
    let what = format!("{w} x {h}, {points:?}");
    assert_eq!(steps.cells.len(), steps.distance.len());
    assert!(!steps.cells.is_empty(), "{what}");
    assert!(steps.cells.iter().all(|&(x, y)| x < w && y < h), "{what}");
    for pair in steps.cells.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        assert_ne!(a, b, "{what}");
        assert!(
            a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1,
            "{a:?} -> {b:?}: {what}"
        );
    }
    let first = geometry.world_to_cell(points[0][0], points[0][1]);
    let last = points
        .last()
        .and_then(|p| geometry.world_to_cell(p[0], p[1]));
    assert_eq!(Some(steps.cells[0]), first, "{what}");
    assert_eq!(steps.cells.last().copied(), last, "{what}");
    let length: f64 = points
        .windows(2)
        .map(|s| ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt())
        .sum();
    assert!(
        steps.distance.iter().all(|d| d.is_finite() && *d >= 0.0),
        "{what}"
    );
    assert!(
        steps.distance.windows(2).all(|d| d[1] >= d[0]),
        "{:?}: {what}",
        steps.distance
    );
    assert!(
        steps.distance.last().copied().unwrap_or(0.0) <= length * (1.0 + 1e-12) + 1e-12,
        "{what}"
    );
});
