//! `Modelica.Mechanics.Rotational.Examples.LossyGearDemo1` and `LossyGearDemo2`, built from
//! our components, and their comparison with the library's reference results
//! (`data/reference/LossyGearDemo1.csv`, `LossyGearDemo2.csv`).
//!
//! Two inertias through a lossy gear: a sine torque `10·sin(2π·t)` drives `Inertia1`
//! (J = 1 kg·m²) on `flange_a`; `Inertia2` (J = 1.5 kg·m²) on `flange_b` carries the load, a
//! ramp from −10 N·m rising by 5 N·m over 2 s. The gear: `ratio = 2`, the loss table
//! `[0, 0.5, 0.5, 0, 0]` (mesh efficiency 0.5 both ways, no bearing friction). The load
//! drives the gear backward at once; it sticks when the drive takes over, rolls forward,
//! sticks again and is driven backward again. Demo2 adds bearing friction between the drive
//! and `Inertia1` (the table `tau_pos = [0, 0.5; 1, 1]`: 0.5 N·m at rest, rising by
//! 0.5 N·m per rad/s). The library's sources, gear and bearing react on one `Fixed`; ours:
//! the bearing on a `Fixed`, the sources and the gear on the ground, which is the same.

use clutchwork_components::friction::{BearingFriction, FrictionLaw, LossyGear};
use clutchwork_components::rotational::{Fixed, Inertia, TorqueSource};
use clutchwork_components::signals::{Ramp, Sine};
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{SimOptions, SimResult};

use crate::reference::{self, CompareError, Comparison};

/// The example's model, with the bearing friction of Demo2 or without (Demo1), and its run:
/// 0 to 0.5 s, output every 5e-4 s as the references; tolerances `rtol = 1e-7`,
/// `atol = 1e-9` (the references: DASSL at 1e-6).
fn demo(name: &str, bearing: bool) -> Result<(Model, SimOptions), ModelError> {
    let mut m = Model::new(name);
    m.add("DriveSine", Sine::new(10.0, 1.0, 0.0))?;
    m.add(
        "load",
        Ramp {
            height: 5.0,
            duration: 2.0,
            offset: -10.0,
            start: 0.0,
        },
    )?;
    m.add("torque1", TorqueSource)?;
    m.add("torque2", TorqueSource)?;
    m.add("Inertia1", Inertia::new(1.0))?;
    m.add("Inertia2", Inertia::new(1.5))?;
    m.add("gear", LossyGear::constant(2.0, [0.5, 0.5, 0.0, 0.0]))?;
    m.connect("DriveSine.y", "torque1.tau")?;
    m.connect("load.y", "torque2.tau")?;
    if bearing {
        m.add(
            "bearingFriction",
            BearingFriction {
                peak: 1.0,
                law: FrictionLaw::Table {
                    speeds: vec![0.0, 1.0],
                    values: vec![0.5, 1.0],
                },
                use_heat_port: false,
            },
        )?;
        m.add("fixed", Fixed)?;
        m.connect("bearingFriction.support", "fixed.flange")?;
        m.connect("torque1.flange", "bearingFriction.flange_a")?;
        m.connect("bearingFriction.flange_b", "Inertia1.flange_a")?;
    } else {
        m.connect("torque1.flange", "Inertia1.flange_a")?;
    }
    m.connect("Inertia1.flange_b", "gear.flange_a")?;
    m.connect("gear.flange_b", "Inertia2.flange_a")?;
    m.connect("torque2.flange", "Inertia2.flange_b")?;
    Ok((m, SimOptions::until(0.5).every(5e-4).tolerances(1e-7, 1e-9)))
}

/// `LossyGearDemo1`: the gear alone.
pub fn lossy_gear_demo1() -> Result<(Model, SimOptions), ModelError> {
    demo("LossyGearDemo1", false)
}

/// `LossyGearDemo2`: the gear and bearing friction on its input shaft.
pub fn lossy_gear_demo2() -> Result<(Model, SimOptions), ModelError> {
    demo("LossyGearDemo2", true)
}

/// Compares a run of [`lossy_gear_demo1`] or [`lossy_gear_demo2`] (`name` the reference's,
/// `LossyGearDemo1` or `LossyGearDemo2`) with the library's reference result: every signal
/// of its list inside csv-compare's tube of relative width `tol` (`gear.mode` and Demo2's
/// bearing friction's `mode`, `startForward` and `startBackward` included), and the event
/// instants.
pub fn compare(name: &str, res: &SimResult, tol: f64) -> Result<Comparison, CompareError> {
    reference::compare(name, res, tol, 1e-6)
}
