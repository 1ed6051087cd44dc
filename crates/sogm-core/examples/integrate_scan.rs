//! The onboard-controller path, without Python: build a semantic grid, integrate a few
//! laser scans with an inverse sensor model, check the way ahead by casting rays on the
//! map, and print a summary. Nothing is saved.
//!
//! Run with `cargo run -p sogm-core --example integrate_scan`.

use sogm_core::grid::raycast::{RayCast, RayCastParams};
use sogm_core::grid::{GridError, GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};

fn main() -> Result<(), GridError> {
    // A 2 m x 2 m table top at 1 cm, the paper's three layers.
    let geometry = GridGeometry::new(200, 200, 0.01, [0.0, 0.0])?;
    let mut grid = SemanticGrid::with_layer_names(geometry, &["anomaly", "corner", "obstacle"])?;
    let obstacle = grid.layer_index("obstacle")?;
    let models = [LayerModel::new(
        obstacle,
        InverseSensorModel::from_probabilities(0.4, 0.7)?,
    )];

    // A round obstacle of radius 0.1 m at (1.4, 1.0); the robot scans it from three poses.
    let (cx, cy, radius): (f64, f64, f64) = (1.4, 1.0, 0.1);
    let poses = [[0.6, 1.0], [0.8, 0.7], [0.8, 1.3]];
    let beams = 683;
    let fov = 240f64.to_radians();
    for origin in poses {
        let heading = (cy - origin[1]).atan2(cx - origin[0]);
        let mut ends = Vec::with_capacity(beams);
        let mut hits = Vec::with_capacity(beams);
        for i in 0..beams {
            let a = heading - fov / 2.0 + fov * i as f64 / (beams - 1) as f64;
            let (dx, dy) = (a.cos(), a.sin());
            // Ray-circle intersection; max range 0.9 m otherwise.
            let (ox, oy) = (origin[0] - cx, origin[1] - cy);
            let b = ox * dx + oy * dy;
            let disc = b * b - (ox * ox + oy * oy - radius * radius);
            let t = if disc >= 0.0 { -b - disc.sqrt() } else { -1.0 };
            let (range, hit) = if t > 0.0 && t < 0.9 {
                (t, true)
            } else {
                (0.9, false)
            };
            ends.push([origin[0] + range * dx, origin[1] + range * dy]);
            hits.push(hit);
        }
        let update = grid.integrate_scan(origin, &ends, &hits, &models)?;
        println!(
            "scan from ({:.2}, {:.2}): {} cells passed, {} cells hit",
            origin[0], origin[1], update.passed_cells, update.hit_cells
        );
    }

    let n = grid.n_layers();
    let observed = grid
        .counts()
        .iter()
        .skip(obstacle)
        .step_by(n)
        .filter(|&&c| c > 0)
        .count();
    let occupied = grid
        .probabilities()
        .iter()
        .skip(obstacle)
        .step_by(n)
        .filter(|&&p| p > 0.65)
        .count();
    println!(
        "obstacle layer: {observed} of {} cells observed, {occupied} occupied (p > 0.65)",
        grid.geometry().n_cells()
    );
    println!(
        "p(obstacle) at the obstacle's near side: {:.3}; in free space: {:.3}",
        grid.probabilities_at(&[[1.305, 1.0]])?[obstacle],
        grid.probabilities_at(&[[1.0, 1.0]])?[obstacle]
    );

    // The way ahead from (0.6, 1.0): the first occupied cell along three headings.
    let params = RayCastParams {
        layer: obstacle,
        threshold: 0.65,
        max_range: 1.5,
        ignore_unknown: true,
    };
    let headings = [0.0f64, 0.3, -0.6];
    let directions: Vec<[f64; 2]> = headings.iter().map(|a| [a.cos(), a.sin()]).collect();
    for (a, found) in headings
        .iter()
        .zip(grid.cast_rays(&[[0.6, 1.0]], &directions, &params)?)
    {
        match found {
            RayCast::Hit { cell, distance } => println!(
                "heading {a:+.1} rad: obstacle at {distance:.3} m (cell {}, {})",
                cell.0, cell.1
            ),
            RayCast::Unknown { distance, .. } => {
                println!("heading {a:+.1} rad: unknown from {distance:.3} m")
            }
            RayCast::Free { distance } => println!("heading {a:+.1} rad: free for {distance:.3} m"),
        }
    }

    // The robot heads for (2.3, 1.0), past the map's right edge, with a laser reaching
    // 0.5 m: grow the map first, so that no update there is lost. Every cell keeps its
    // values; the new ones are unknown.
    let grid = grid.grown_to_cover(&[[2.3, 1.0]], 0.5)?;
    let g = grid.geometry();
    println!(
        "grown to {} x {} cells from ({}, {}); the obstacle still reads {:.2}",
        g.width,
        g.height,
        g.origin[0],
        g.origin[1],
        grid.probabilities_at(&[[1.305, 1.0]])?[obstacle]
    );
    Ok(())
}
