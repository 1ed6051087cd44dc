//! Reframing and growing maps on hostile windows and points: offsets anywhere in the
//! `i64` range, sizes up to and past the value limit, points and margins that are NaN,
//! infinite, 1e300 or on cell borders. A refused call names why; an accepted window
//! holds, in every cell, the values of the map's cell it lies on (unknown where the map
//! has none), and a grown map keeps the whole map and covers every point with its
//! margin. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::grid::{GridError, GridGeometry, SemanticGrid};
use sogm_fuzz::{byte, numbers, size};

fuzz_target!(|data: &[u8]| {
    let (w, h) = (size(data, 0, 12), size(data, 1, 12));
    let flags = byte(data, 2);
    let (resolution, origin) = if flags & 1 != 0 {
        (0.05, [-1.3, 0.45])
    } else {
        (1.0, [0.0, 0.0])
    };
    let geometry = GridGeometry::new(w, h, resolution, origin).expect("geometry");
    let mut g = SemanticGrid::with_layer_names(geometry, &["a", "b"]).expect("grid");
    for k in 0..w * h {
        let (ix, iy) = (k % w, k / w);
        g.add_log_odds(ix, iy, k % 2, 0.25 * (k % 7) as f32 - 0.5)
            .expect("update");
    }
    let mut next = numbers(data, 8, 0.5);
    // An offset near the map, or anywhere in the i64 range.
    let mut offset = |k: u8| {
        let raw = next();
        if flags & (2 << k) != 0 {
            raw.to_bits() as i64
        } else {
            (raw.to_bits() % 41) as i64 - 20
        }
    };
    let (ix0, iy0) = (offset(0), offset(1));
    let width = if flags & 8 != 0 {
        1 << 16
    } else {
        byte(data, 3) as usize % 30
    };
    let height = byte(data, 4) as usize % 30;
    match g.reframe(ix0, iy0, width, height) {
        Ok(window) => {
            let wg = window.geometry();
            assert_eq!((wg.width, wg.height), (width, height));
            for jy in 0..height {
                for jx in 0..width.min(64) {
                    let (ix, iy) = (ix0 + jx as i64, iy0 + jy as i64);
                    for layer in 0..2 {
                        let want = if g.geometry().contains_cell(ix, iy) {
                            g.log_odds_at(ix as usize, iy as usize, layer)
                                .expect("read")
                        } else {
                            0.0
                        };
                        assert_eq!(window.log_odds_at(jx, jy, layer).expect("read"), want);
                    }
                }
            }
        }
        Err(GridError::InvalidArgument { argument, .. }) => assert_eq!(argument, "window"),
        Err(GridError::TooLarge { .. }) => assert!(width * height * 2 > 1 << 30),
        Err(e) => panic!("reframe refused as {e}"),
    }
    // Growing to cover points given in grid units: on quarter cells near the map, or raw.
    let mut more = numbers(data, 24, 0.5);
    let n_points = byte(data, 5) as usize % 4;
    let points: Vec<[f64; 2]> = (0..n_points)
        .map(|_| {
            let (a, b) = (more(), more());
            if flags & 32 != 0 {
                [a, b]
            } else {
                let quarter = |v: f64| ((v.to_bits() % 161) as f64 - 80.0) * 0.25;
                [
                    origin[0] + quarter(a) * resolution,
                    origin[1] + quarter(b) * resolution,
                ]
            }
        })
        .collect();
    let margin = if flags & 64 != 0 {
        more()
    } else {
        f64::from(byte(data, 6) % 8) * 0.25 * resolution
    };
    // A cover of up to 2^30 values is legitimate but takes gigabytes: only those that
    // stay small, or that must be refused, are made here.
    let cells = |v: f64, o: f64| ((v - o) / resolution).floor().clamp(-1e30, 1e30);
    let span = |k: usize, n: usize| {
        let (mut lo, mut hi) = (0.0f64, n as f64 - 1.0);
        for p in &points {
            for v in [p[k] - margin, p[k] + margin] {
                lo = lo.min(cells(v, origin[k]));
                hi = hi.max(cells(v, origin[k]));
            }
        }
        hi - lo + 3.0
    };
    let values = span(0, w) * span(1, h) * 2.0;
    if margin.is_finite() && values > f64::from(1 << 22) && values < 2.0 * f64::from(1 << 30) {
        return;
    }
    match g.grown_to_cover(&points, margin) {
        Ok(grown) => {
            let gg = grown.geometry();
            let first = g.geometry().cell_center(0, 0);
            let (ox, oy) = gg.world_to_cell_unbounded(first[0], first[1]);
            assert!(ox >= 0 && oy >= 0);
            assert!(ox as usize + w <= gg.width && oy as usize + h <= gg.height);
            for iy in 0..h {
                for ix in 0..w {
                    for layer in 0..2 {
                        assert_eq!(
                            grown
                                .log_odds_at(ox as usize + ix, oy as usize + iy, layer)
                                .expect("read"),
                            g.log_odds_at(ix, iy, layer).expect("read")
                        );
                    }
                }
            }
            for p in &points {
                for c in [
                    [p[0] - margin, p[1] - margin],
                    [p[0] + margin, p[1] + margin],
                ] {
                    assert!(gg.world_to_cell(c[0], c[1]).is_some(), "{c:?} not in {gg}");
                }
            }
        }
        Err(GridError::InvalidArgument { argument, .. }) => {
            assert!(argument == "margin" || argument == "points/margin" || argument == "window");
        }
        Err(GridError::NonFinite { argument, .. }) => assert_eq!(argument, "points"),
        Err(e) => panic!("grown_to_cover refused as {e}"),
    }
});
