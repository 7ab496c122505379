//! `Modelica.Mechanics.Rotational.Examples.SimpleGearShift`, built from our components, and
//! its comparison with the library's reference result (`data/reference/SimpleGearShift.csv`).
//!
//! An automatic gear shift from a planetary gear set, a brake and a clutch. A torque step of
//! 20 N·m at 0.5 s drives the engine (J = 1 kg·m²) on the sun; the load (J = 10 kg·m²,
//! against a quadratic speed-dependent torque of −20 N·m at 100 r/min) hangs on the
//! carrier. At first the brake holds the ring (gear ratio `1/(1 + 75/50)`); from 2 s a ramp
//! over 0.1 s presses the clutch (sun to ring) in from zero normal force while the brake's
//! force `1 − ramp` falls to zero: the ring is released and the set turns as one (ratio 1).
//! Both friction elements: `cgeo = 2`, `fn_max = 100 N`, the library's default `μ = 0.5`.
//! The library's brake is fixed to the ground internally (`useSupport = false`); ours is
//! connected to a `Fixed`, which is the same.

use clutchwork_components::friction::{Brake, Clutch, FrictionLaw};
use clutchwork_components::rotational::{
    Fixed, IdealPlanetary, Inertia, QuadraticSpeedDependentTorque, TorqueStep,
};
use clutchwork_components::signals::{Constant, Feedback, Ramp};
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{SimOptions, SimResult};

use crate::reference::{self, CompareError, Comparison};

/// The friction law of both elements: the library's default `mu_pos = [0, 0.5]`.
const MU: FrictionLaw = FrictionLaw::Coulomb { mu: 0.5 };

/// The example's model and its run: 0 to 5 s, output every 5 ms, as the reference (Dymola,
/// DASSL, tolerance 1e-6); ours at `rtol = 1e-7`, `atol = 1e-9`.
pub fn simple_gear_shift() -> Result<(Model, SimOptions), ModelError> {
    let mut m = Model::new("SimpleGearShift");
    m.add(
        "torqueStep",
        TorqueStep {
            step_torque: 20.0,
            offset_torque: 0.0,
            start: 0.5,
        },
    )?;
    m.add("engine", Inertia::new(1.0))?;
    m.add("idealPlanetary", IdealPlanetary { ratio: 75.0 / 50.0 })?;
    m.add("load", Inertia::new(10.0))?;
    m.add(
        "quadraticSpeedDependentTorque",
        QuadraticSpeedDependentTorque {
            tau_nominal: -20.0,
            // 100 r/min, as the library writes it.
            w_nominal: 10.471975511966,
            same_direction: true,
        },
    )?;
    m.add(
        "clutch",
        Clutch {
            cgeo: 2.0,
            ..Clutch::new(100.0, MU)
        },
    )?;
    m.add(
        "brake",
        Brake {
            cgeo: 2.0,
            ..Brake::new(100.0, MU)
        },
    )?;
    m.add("fixed", Fixed)?;
    m.add("feedback", Feedback)?;
    m.add("const1", Constant { k: 1.0 })?;
    m.add(
        "ramp",
        Ramp {
            height: 1.0,
            duration: 0.1,
            offset: 0.0,
            start: 2.0,
        },
    )?;
    m.connect("torqueStep.flange", "engine.flange_a")?;
    m.connect("quadraticSpeedDependentTorque.flange", "load.flange_b")?;
    m.connect("feedback.y", "brake.f_normalized")?;
    m.connect("engine.flange_b", "idealPlanetary.sun")?;
    m.connect("idealPlanetary.sun", "clutch.flange_a")?;
    m.connect("idealPlanetary.ring", "clutch.flange_b")?;
    m.connect("idealPlanetary.ring", "brake.flange_a")?;
    m.connect("brake.support", "fixed.flange")?;
    m.connect("idealPlanetary.carrier", "load.flange_a")?;
    m.connect("const1.y", "feedback.u1")?;
    m.connect("ramp.y", "feedback.u2")?;
    m.connect("ramp.y", "clutch.f_normalized")?;
    Ok((m, SimOptions::until(5.0).every(5e-3).tolerances(1e-7, 1e-9)))
}

/// Compares a run of [`simple_gear_shift`] with the library's reference result: every
/// signal of its list inside csv-compare's tube of relative width `tol` (the clutch's and
/// brake's `mode`, `startForward` and `startBackward` included), and the event instants, the
/// reference's two events of the brake's breakaway (9e-8 s apart) counting as one.
pub fn compare(res: &SimResult, tol: f64) -> Result<Comparison, CompareError> {
    reference::compare("SimpleGearShift", res, tol, 1e-6)
}
