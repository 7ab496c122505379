//! MSL `Modelica.Mechanics.Rotational.Examples.Backlash`: an inertia released from a
//! stretched spring-damper, beside the same inertia on an [`ElastoBacklash`] of the same
//! stiffness and damping with a gap of 45°.
//!
//! ```text
//! fixed1 ─ springDamper ─ inertia1
//! fixed2 ─ elastoBacklash ─ inertia2
//! ```
//!
//! Both inertias start at rest at 90°, so both elements start stretched by 90°: the
//! spring-damper oscillates about 0 and decays; the backlash is in contact until its torque
//! would pull, coasts across the gap at constant speed and strikes its other side. The
//! example's third row, `ElastoBacklash2` (a variant whose contact torque jumps), is not
//! in our library and not among the compared signals.

use std::f64::consts::PI;

use clutchwork_components::rotational::{ElastoBacklash, Fixed, Inertia, SpringDamper};
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{SimOptions, SimResult};

use crate::reference::{self, CompareError, Comparison};

/// Both elements' stiffness `c` (N·m/rad).
pub const C: f64 = 20e3;
/// Both elements' damping `d` (N·m·s/rad).
pub const D: f64 = 50.0;
/// The total backlash `b` (rad): 45°.
pub const B: f64 = PI / 4.0;
/// Both inertias `J` (kg·m²).
pub const J: f64 = 5.0;
/// Both inertias' start angle (rad): 90°.
pub const PHI0: f64 = PI / 2.0;

/// The reference's tube width (relative to each signal's range, csv-compare).
pub const TUBE: f64 = 2e-3;

/// Builds the example and its run options (the reference run's: 0 to 1 s, output every
/// 5e-4 s, relative tolerance 1e-6).
pub fn backlash() -> Result<(Model, SimOptions), ModelError> {
    let mut m = Model::new("Backlash");
    let inertia = Inertia {
        phi0: PHI0,
        ..Inertia::new(J)
    };
    m.add("fixed1", Fixed)?;
    m.add(
        "springDamper",
        SpringDamper {
            c: C,
            d: D,
            phi_rel0: 0.0,
            phi_rel_start: Some(PHI0),
            use_heat_port: false,
        },
    )?;
    m.add("inertia1", inertia.clone())?;
    m.add("fixed2", Fixed)?;
    m.add(
        "elastoBacklash",
        ElastoBacklash {
            c: C,
            d: D,
            b: B,
            phi_rel0: 0.0,
            phi_rel_start: Some(PHI0),
            use_heat_port: false,
        },
    )?;
    m.add("inertia2", inertia)?;
    m.connect("fixed1.flange", "springDamper.flange_a")?;
    m.connect("springDamper.flange_b", "inertia1.flange_a")?;
    m.connect("fixed2.flange", "elastoBacklash.flange_a")?;
    m.connect("elastoBacklash.flange_b", "inertia2.flange_a")?;
    let options = SimOptions::until(1.0).every(5e-4).tolerances(1e-6, 1e-9);
    Ok((m, options))
}

/// Compares a run of [`backlash`] with the library's reference result: every signal of its
/// list inside csv-compare's tube of relative width `tol`, and the event instants.
pub fn compare(res: &SimResult, tol: f64) -> Result<Comparison, CompareError> {
    reference::compare("Backlash", res, tol, 1e-9)
}
