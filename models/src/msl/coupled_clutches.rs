//! `Modelica.Mechanics.Rotational.Examples.CoupledClutches`, built from our components, and
//! its comparison with the library's reference result (`data/reference/CoupledClutches.csv`).
//!
//! The chain: a sine torque `10·sin(2π·5·t)` drives `J1` (which starts at `w = 10`);
//! `J1 — clutch1 — J2 — clutch2 — J3 — clutch3 — J4`, all inertias 1 kg·m², `J4`'s far
//! flange open. Every clutch has `fn_max = 20 N`, `cgeo = 1`, `peak = 1.1` and the table
//! `mu_pos = [0, 0.5]` (a constant coefficient 0.5). Normal forces: clutch1
//! `sin(2π·0.2·t + π/2)` (released at 1.25 s, when it reaches zero), clutch2 a step 0 → 1
//! at 0.4 s, clutch3 at 0.9 s. The library's torque source reacts on a `Fixed` support;
//! ours reacts on the ground directly, which is the same.

use clutchwork_components::friction::{Clutch, FrictionLaw};
use clutchwork_components::rotational::{Inertia, TorqueSource};
use clutchwork_components::signals::{Sine, Step};
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{SimOptions, SimResult};

use crate::reference::{self, CompareError, Comparison};

/// The clutches of the example.
pub const CLUTCHES: [&str; 3] = ["clutch1", "clutch2", "clutch3"];

/// The library's clutch parameters in the example.
fn clutch() -> Clutch {
    Clutch {
        fn_max: 20.0,
        cgeo: 1.0,
        peak: 1.1,
        // mu_pos = [0, 0.5]: a one-row table, the constant 0.5.
        law: FrictionLaw::Table {
            speeds: vec![0.0],
            values: vec![0.5],
        },
        use_heat_port: false,
    }
}

/// The example's model and its run: 0 to 1.5 s, output every 5e-4 s as the reference, and
/// tolerances `rtol = 1e-7`, `atol = 1e-9`.
///
/// The reference was computed with tolerance 1e-6. Ours at 1e-6 passes the comparison too,
/// but our BDF then finds clutch1's first re-sticking 3e-5 s early (J1.w off by 5e-5 of its
/// range); at 1e-7 every event is within 3e-6 s of the reference and the signals within
/// 1.1e-5 of their range, as close as our converged solution (rtol 1e-10) gets: the rest is
/// the reference's own integration error. The cost is 620 steps instead of 460.
pub fn coupled_clutches() -> Result<(Model, SimOptions), ModelError> {
    let mut m = Model::new("CoupledClutches");
    m.add("sin1", Sine::new(10.0, 5.0, 0.0))?;
    m.add("torque", TorqueSource)?;
    m.add(
        "J1",
        Inertia {
            j: 1.0,
            w0: 10.0,
            phi0: 0.0,
        },
    )?;
    for j in ["J2", "J3", "J4"] {
        m.add(j, Inertia::new(1.0))?;
    }
    for c in CLUTCHES {
        m.add(c, clutch())?;
    }
    // The library writes the phase as 1.570796326794897, one ulp above π/2: no difference.
    m.add("sin2", Sine::new(1.0, 0.2, std::f64::consts::FRAC_PI_2))?;
    for (name, start) in [("step1", 0.4), ("step2", 0.9)] {
        m.add(
            name,
            Step {
                height: 1.0,
                offset: 0.0,
                start,
            },
        )?;
    }
    m.connect("sin1.y", "torque.tau")?;
    m.connect("torque.flange", "J1.flange_a")?;
    m.connect("J1.flange_b", "clutch1.flange_a")?;
    m.connect("clutch1.flange_b", "J2.flange_a")?;
    m.connect("J2.flange_b", "clutch2.flange_a")?;
    m.connect("clutch2.flange_b", "J3.flange_a")?;
    m.connect("J3.flange_b", "clutch3.flange_a")?;
    m.connect("clutch3.flange_b", "J4.flange_a")?;
    m.connect("sin2.y", "clutch1.f_normalized")?;
    m.connect("step1.y", "clutch2.f_normalized")?;
    m.connect("step2.y", "clutch3.f_normalized")?;
    let opts = SimOptions::until(1.5).every(5e-4).tolerances(1e-7, 1e-9);
    Ok((m, opts))
}

/// Compares a run of [`coupled_clutches`] with the library's reference result
/// (`data/reference/CoupledClutches.csv`): every signal of its list inside csv-compare's tube
/// of relative width `tol`, the clutches' `mode`, `startForward` and `startBackward`
/// included (our recorded flags: the library's are true over the ~1e-10 s between a
/// breakaway event and the one where sliding starts, ours at the breakaway's instant, where
/// the slip is still zero), and the event instants, the reference's two events of a
/// breakaway counting as one.
pub fn compare(res: &SimResult, tol: f64) -> Result<Comparison, CompareError> {
    reference::compare("CoupledClutches", res, tol, 1e-6)
}
