//! Cases shared by the integration tests.
use sogm_core::hmm::Gmm;

/// Emissions of two Bakis chains of 30 states over one feature for the "ruled-out
/// states" case: chain 0's first 10 states have mean 1, its later ones mean 6, chain 1's
/// states mean -1; variance 0.1. Data that fit chain 0's early states for about 37 steps
/// and then chain 1 push chain 1's filtered probability below the smallest normal
/// double while the smoothed posterior ends up almost all there.
pub fn ruled_out_emissions() -> Gmm {
    let n = 60;
    let means: Vec<f64> = (0..n)
        .map(|s| match s {
            0..10 => 1.0,
            10..30 => 6.0,
            _ => -1.0,
        })
        .collect();
    Gmm::diag(n, 1, 1, vec![1.0; n], means, vec![0.1; n]).expect("emissions")
}
