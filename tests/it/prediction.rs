//! The locality model's 95 % upper prediction bound, checked for coverage in the EPEC
//! paper's simulation: fitted on half of a rover's (distance, final error) pairs, it must
//! cover at least 93 % of the other half.

use epec::epec::locality::fit_locality;
use epec::sim::grid::target_grid;
use epec::sim::{SimModels, error_set, run_set};

#[test]
fn the_95_percent_bound_covers_held_out_final_errors() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    for (index, name) in ["Arm1", "Cam2", "All2"].iter().enumerate() {
        let set = error_set(name).expect("a paper set");
        let result = run_set(&models, &grid, &set, index, 12, 2007);
        let (mut covered, mut total) = (0usize, 0usize);
        for member in 0..result.members {
            let pairs: Vec<(f64, f64)> = result
                .samples
                .iter()
                .filter(|s| s.member == member)
                .map(|s| (s.distance_m, s.error_m))
                .collect();
            let fit: Vec<(f64, f64)> = pairs.iter().step_by(2).copied().collect();
            let model = fit_locality(&fit).expect("fits");
            for &(d, e) in pairs.iter().skip(1).step_by(2) {
                let upper = model.predicted_error_upper_m(d).expect("bounded");
                total += 1;
                if e <= upper {
                    covered += 1;
                }
            }
        }
        let coverage = covered as f64 / total as f64;
        // The floor. A conformal bound covers at least 95 % of exchangeable new
        // errors; over about 2,000 held-out pairs (correlated within a member, so fewer
        // independent ones) its coverage scatters by about half a percent, and 93 % leaves
        // room for that and for the reuse pairs not being exactly exchangeable.
        assert!(coverage >= 0.93, "{name}: coverage {coverage}");
    }
}
