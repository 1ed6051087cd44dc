//! SLIC: coverage, connectivity, masks and bad input, without Python.
use sogm_core::supercell::{SlicParams, SupercellError, slic};

fn grid(h: usize, w: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(h * w * 2);
    for y in 0..h {
        for x in 0..w {
            let inside = (x as i64 - 30).pow(2) + (y as i64 - 20).pow(2) < 144;
            let noise = ((x * 7919 + y * 104_729) % 97) as f64 / 970.0;
            v.push(if inside { 1.0 } else { 0.0 } + noise);
            v.push(x as f64 / w as f64 + noise);
        }
    }
    v
}

fn connected_pieces(labels: &[i32], h: usize, w: usize, label: i32) -> usize {
    let mut seen = vec![false; h * w];
    let mut pieces = 0;
    for s in 0..h * w {
        if labels[s] != label || seen[s] {
            continue;
        }
        pieces += 1;
        let mut stack = vec![s];
        seen[s] = true;
        while let Some(i) = stack.pop() {
            let (y, x) = (i / w, i % w);
            let mut nb = Vec::new();
            if x > 0 {
                nb.push(i - 1);
            }
            if x + 1 < w {
                nb.push(i + 1);
            }
            if y > 0 {
                nb.push(i - w);
            }
            if y + 1 < h {
                nb.push(i + w);
            }
            for j in nb {
                if labels[j] == label && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    pieces
}

#[test]
fn every_label_is_one_piece_of_bounded_size() {
    let (h, w) = (48, 64);
    let img = grid(h, w);
    let p = SlicParams {
        n_segments: 40,
        compactness: 0.2,
        ..SlicParams::default()
    };
    let seg = slic(&img, h, w, 2, None, &p).expect("slic");
    assert!(
        seg.labels
            .iter()
            .all(|&l| l >= 0 && (l as usize) < seg.n_labels)
    );
    let segment = (h * w) as f64 / 40.0;
    for l in 0..seg.n_labels as i32 {
        assert_eq!(connected_pieces(&seg.labels, h, w, l), 1);
        let size = seg.labels.iter().filter(|&&v| v == l).count();
        assert!(size >= (0.5 * segment) as usize && size <= (3.0 * segment) as usize);
    }
    assert_eq!(slic(&img, h, w, 2, None, &p).expect("again"), seg);
}

#[test]
fn masked_cells_are_minus_one() {
    let (h, w) = (30, 40);
    let img = grid(h, w);
    let mask: Vec<bool> = (0..h * w).map(|i| i % w >= 10).collect();
    let seg = slic(
        &img,
        h,
        w,
        2,
        Some(&mask),
        &SlicParams {
            n_segments: 12,
            ..Default::default()
        },
    )
    .expect("slic");
    for (l, m) in seg.labels.iter().zip(&mask) {
        assert_eq!(*l < 0, !*m);
    }
}

#[test]
fn bad_input_is_refused() {
    let img = grid(10, 10);
    let p = SlicParams::default();
    assert!(matches!(
        slic(
            &img,
            10,
            10,
            2,
            None,
            &SlicParams {
                n_segments: 0,
                ..p.clone()
            }
        ),
        Err(SupercellError::InvalidArgument {
            argument: "n_segments",
            ..
        })
    ));
    assert!(
        slic(
            &img,
            10,
            10,
            2,
            None,
            &SlicParams {
                compactness: 0.0,
                ..p.clone()
            }
        )
        .is_err()
    );
    assert!(slic(&img, 10, 10, 3, None, &p).is_err());
    assert!(slic(&img, 10, 10, 2, Some(&[true; 5]), &p).is_err());
    let mut nan = img.clone();
    nan[7] = f64::NAN;
    assert!(matches!(
        slic(&nan, 10, 10, 2, None, &SlicParams { n_segments: 4, ..p }),
        Err(SupercellError::NonFinite { index: 7, .. })
    ));
}

#[test]
fn smoothing_and_lab_conversion_keep_labels_connected_and_check_their_input() {
    let (h, w) = (48, 64);
    let two = grid(h, w);
    // Three channels in [0, 1], as an sRGB picture.
    let rgb: Vec<f64> = two
        .chunks(2)
        .flat_map(|p| [p[0].min(1.0), p[1].min(1.0), 0.5])
        .collect();
    let p = SlicParams {
        n_segments: 30,
        compactness: 10.0,
        sigma: [1.0, 1.5],
        convert2lab: true,
        ..SlicParams::default()
    };
    let seg = slic(&rgb, h, w, 3, None, &p).expect("slic");
    for l in 0..seg.n_labels as i32 {
        assert_eq!(connected_pieces(&seg.labels, h, w, l), 1, "label {l}");
    }
    let plain = slic(
        &rgb,
        h,
        w,
        3,
        None,
        &SlicParams {
            sigma: [0.0; 2],
            ..p.clone()
        },
    )
    .expect("slic");
    assert_ne!(plain.labels, seg.labels, "the smoothing is applied");
    assert!(matches!(
        slic(&two, h, w, 2, None, &p),
        Err(SupercellError::InvalidArgument {
            argument: "convert2lab",
            ..
        })
    ));
    let bad = SlicParams {
        sigma: [-1.0, 0.0],
        convert2lab: false,
        ..p
    };
    assert!(matches!(
        slic(&rgb, h, w, 3, None, &bad),
        Err(SupercellError::InvalidArgument {
            argument: "sigma",
            ..
        })
    ));
}
