//! The scale benchmark's chains are checked as physics: with no external torque, angular
//! momentum is conserved through every slip and every engagement (eq. (12) applied clutch
//! after clutch), so the speeds a chain ends at are known exactly. The burst chain locks more
//! inertias than the dense block solver takes: a slipping clutch's torque decelerates the
//! locked group through the sparse LU, and any error there breaks the momentum balance.

use clutchwork::models::benchmarks::{chain_burst_case, chain_case, Case};
use clutchwork_core::inspect::SPARSE_ABOVE;

/// The final speed of every inertia of the chain, after checking that the total momentum
/// (unit inertias: the sum of the speeds) stays `momentum` at every recorded instant.
fn final_speeds(mut case: Case, n: usize, momentum: f64) -> Vec<f64> {
    case.options.record = (0..n).map(|k| format!("j{k}.w")).collect();
    let r = case.run().expect("the chain runs");
    let speeds: Vec<&[f64]> = (0..n)
        .map(|k| r.column(&format!("j{k}.w")).unwrap())
        .collect();
    for i in 0..speeds[0].len() {
        let total: f64 = speeds.iter().map(|w| w[i]).sum();
        assert!(
            (total - momentum).abs() < 1e-9,
            "sample {i}: momentum {total}"
        );
    }
    speeds.iter().map(|w| *w.last().unwrap()).collect()
}

#[test]
fn ten_paced_engagements_share_the_first_inertias_momentum() {
    let n = 14;
    let w = final_speeds(chain_case(n).unwrap(), n, 1.0);
    // Clutches 1..=10 close within the second and stick; the rest of the chain is at rest.
    for (k, wk) in w.iter().enumerate() {
        let expected = if k <= 10 { 1.0 / 11.0 } else { 0.0 };
        assert!((wk - expected).abs() < 1e-9, "j{k}: {wk} vs {expected}");
    }
}

#[test]
fn a_burst_locks_the_whole_chain_at_the_mean_speed_through_the_sparse_solver() {
    let n = 32;
    assert!(n > SPARSE_ABOVE);
    let w = final_speeds(chain_burst_case(n).unwrap(), n, 10.0);
    for (k, wk) in w.iter().enumerate() {
        assert!((wk - 10.0 / n as f64).abs() < 1e-9, "j{k}: {wk}");
    }
}
