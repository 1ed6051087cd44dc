//! Criterion bench of W-GRID: laser scans of 683 beams over ±120°, up to 5 m, integrated
//! into a 2000 x 2000 x 3 grid of 1 cm cells (one layer model per layer).
#![allow(missing_docs)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
use std::hint::black_box;

fn scan_ends(origin: [f64; 2], heading: f64, range: f64) -> (Vec<[f64; 2]>, Vec<bool>) {
    let n = 683;
    let fov = 240f64.to_radians();
    let mut ends = Vec::with_capacity(n);
    let mut hits = Vec::with_capacity(n);
    for i in 0..n {
        let a = heading - fov / 2.0 + fov * i as f64 / (n - 1) as f64;
        let r = range * (0.6 + 0.4 * ((i as f64) * 0.37).sin().abs());
        ends.push([origin[0] + r * a.cos(), origin[1] + r * a.sin()]);
        hits.push(i % 5 != 0);
    }
    (ends, hits)
}

fn bench_scan(c: &mut Criterion) {
    let geometry = GridGeometry::new(2000, 2000, 0.01, [0.0, 0.0]).expect("geometry");
    let mut grid =
        SemanticGrid::with_layer_names(geometry, &["anomaly", "corner", "obstacle"]).expect("grid");
    let ism = InverseSensorModel::from_probabilities(0.4, 0.7).expect("model");
    let models: Vec<LayerModel> = (0..3).map(|k| LayerModel::new(k, ism)).collect();
    let origin = [10.0, 10.0];
    let (ends, hits) = scan_ends(origin, 0.3, 5.0);
    let cells = grid
        .integrate_scan(origin, &ends, &hits, &models)
        .expect("scan");
    let mut group = c.benchmark_group("w_grid");
    group.throughput(Throughput::Elements(
        (cells.passed_cells + cells.hit_cells) as u64,
    ));
    group.bench_function("scan_683_beams_5m_3_layers", |b| {
        b.iter(|| {
            black_box(
                grid.integrate_scan(black_box(origin), &ends, &hits, &models)
                    .expect("scan"),
            )
        })
    });
    // Scans from 50 poses spread over the whole map, as `benches/bench_grid.py` does:
    // every scan lands in cells the caches have not seen.
    let poses: Vec<([f64; 2], f64)> = (0..50)
        .map(|i| {
            let u = |k: u64| {
                (((i as u64 * 3 + k) * 0x9e37_79b9_7f4a_7c15) >> 11) as f64 / (1u64 << 53) as f64
            };
            (
                [2.0 + 16.0 * u(1), 2.0 + 16.0 * u(2)],
                std::f64::consts::TAU * u(3),
            )
        })
        .collect();
    let spread: Vec<_> = poses
        .iter()
        .map(|&(o, h)| (o, scan_ends(o, h, 5.0)))
        .collect();
    let cells: usize = spread
        .iter()
        .map(|(o, (e, h))| {
            let u = grid.integrate_scan(*o, e, h, &models).expect("scan");
            u.passed_cells + u.hit_cells
        })
        .sum();
    group.throughput(Throughput::Elements(cells as u64));
    group.sample_size(20);
    group.bench_function("50_scans_spread_over_the_map", |b| {
        b.iter(|| {
            for (o, (e, h)) in &spread {
                black_box(grid.integrate_scan(*o, e, h, &models).expect("scan"));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench_scan);
criterion_main!(benches);
