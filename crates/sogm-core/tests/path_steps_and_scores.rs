//! Path traversal, true classes, scores and baselines without Python.
use sogm_core::classify::{
    ClassifyError, kmeans_classes, majority_class, score, stratified_random,
};
use sogm_core::grid::{GridError, GridGeometry};
use sogm_core::path::{classes_at, traverse_path};

#[test]
fn a_polyline_visits_cells_in_order_without_consecutive_repeats() {
    let g = GridGeometry::new(20, 20, 0.5, [-5.0, -5.0]).expect("geometry");
    let steps =
        traverse_path(&g, &[[-4.9, -4.9], [0.1, -4.9], [0.1, 0.1], [-4.9, 0.1]]).expect("path");
    // Right along row 0, up column 10, left along row 10.
    assert_eq!(steps.cells.first(), Some(&(0, 0)));
    assert_eq!(steps.cells.last(), Some(&(0, 10)));
    assert_eq!(steps.cells.len(), 11 + 10 + 10);
    assert!(steps.cells.windows(2).all(|w| w[0] != w[1]));
    let total = 5.0 + 5.0 + 5.0;
    assert!(steps.distance.iter().all(|&d| (0.0..=total).contains(&d)));
    let raster: Vec<i64> = (0..400).map(|i| if i % 20 >= 10 { 1 } else { 0 }).collect();
    let classes = classes_at(&g, &raster, &steps.cells).expect("classes");
    assert_eq!(classes[0], 0);
    assert_eq!(classes[11], 1);
    assert!(matches!(
        traverse_path(&g, &[[0.0, 0.0], [9.0, 0.0]]),
        Err(GridError::PointOutsideMap { index: 1, .. })
    ));
}

#[test]
fn scores_and_baselines() {
    let s = score(&[0, 1, 2, 2], &[0, 2, 2, 2], 3).expect("score");
    assert_eq!(s.confusion, vec![1, 0, 0, 0, 0, 1, 0, 0, 2]);
    assert_eq!(s.f1, vec![1.0, 0.0, 0.8]);
    assert!((s.macro_f1 - 0.6).abs() < 1e-12);
    assert!(score(&[0], &[3], 3).is_err());
    assert_eq!(majority_class(&[2, 1, 2, 0], 3), 2);
    assert_eq!(majority_class(&[2, 1, 2, 0], usize::MAX), 2);
    let r = stratified_random(&[0, 0, 0, 1], 2, 1000, 9).expect("draws");
    assert_eq!(
        r,
        stratified_random(&[0, 0, 0, 1], 2, 1000, 9).expect("draws")
    );
    // Absurd sizes are refused, not an abort.
    assert!(matches!(
        score(&[0], &[0], usize::MAX),
        Err(ClassifyError::TooLarge {
            argument: "n_classes",
            ..
        })
    ));
    assert!(matches!(
        stratified_random(&[0, 1], 2, usize::MAX / 2, 9),
        Err(ClassifyError::TooLarge { argument: "n", .. })
    ));
    let ones = r.iter().filter(|&&c| c == 1).count();
    assert!((200..300).contains(&ones));
    let labels = kmeans_classes(&[-2.0, -1.9, 2.1, 1.8], 1, &[-1.0, 1.0], 10).expect("kmeans");
    assert_eq!(labels, vec![0, 0, 1, 1]);
}
