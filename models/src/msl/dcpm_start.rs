//! MSL `Modelica.Electrical.Machines.Examples.DCMachines.DCPM_Start`: a permanent-magnet DC
//! machine started by an armature-voltage ramp, then loaded by a torque step.
//!
//! The example as MSL states it (docs/msl-friction.md §4), with our components under the same
//! names, so the reference's signals map one to one: `dcpm.la.i` (armature current),
//! `loadInertia.phi`, `loadInertia.w`.
//!
//! ```text
//! ramp ─▶ signalVoltage ─ p ─▶ dcpm.p ┄ dcpm.n ─▶ signalVoltage.n ─ ground
//!                                dcpm.flange ─ loadInertia ─ loadTorqueStep ◀─ loadTorque
//! ```
//!
//! The machine data (`DcPermanentMagnetData` defaults) with every loss except the armature
//! resistance switched off: `va = Ra·ia + La·dia/dt + k·w`, `(Jr + JLoad)·dw/dt = k·ia + τ`,
//! `k = (VaNominal − Ra·IaNominal)/wNominal = 2/π V·s/rad`.

use std::path::PathBuf;

use clutchwork_components::electrical::{DcPmMachine, Ground, VoltageSource};
use clutchwork_components::rotational::{Inertia, TorqueSource};
use clutchwork_components::signals::{Ramp, Step};
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{SimOptions, SimResult};

use crate::reference::{compare_column, reference_dir, CompareError, Table, TubeReport};

/// Final armature voltage `Va` (V).
pub const VA: f64 = 100.0;
/// Start of the armature-voltage ramp `tStart` (s).
pub const T_START: f64 = 0.2;
/// Duration of the ramp `tRamp` (s).
pub const T_RAMP: f64 = 0.8;
/// Nominal load torque `TLoad` (N·m), applied against the motion.
pub const T_LOAD: f64 = 63.66;
/// Time of the load-torque step `tStep` (s).
pub const T_STEP: f64 = 1.5;
/// The load's moment of inertia `JLoad` (kg·m²).
pub const J_LOAD: f64 = 0.15;

/// The machine data record's nominal armature voltage `VaNominal` (V).
pub const VA_NOMINAL: f64 = 100.0;
/// Nominal armature current `IaNominal` (A).
pub const IA_NOMINAL: f64 = 100.0;
/// Nominal speed (r/min): `wNominal = 1425 r/min`.
pub const N_NOMINAL_RPM: f64 = 1425.0;
/// Armature resistance `Ra` (Ω) at the operating temperature (`alpha20a = 0`).
pub const RA: f64 = 0.05;
/// Armature inductance `La` (H).
pub const LA: f64 = 0.0015;
/// Rotor inertia `Jr` (kg·m²).
pub const JR: f64 = 0.15;

/// The reference's compared signals; our model has variables of the same names.
pub const COMPARED: [&str; 3] = ["dcpm.la.i", "loadInertia.phi", "loadInertia.w"];

/// The reference's tube width (relative to each signal's range, csv-compare).
pub const TUBE: f64 = 2e-3;

/// Builds the example and its run options (the reference run's: 0 to 2 s, output every
/// 5e-5 s, relative tolerance 1e-7).
pub fn dcpm_start() -> Result<(Model, SimOptions), ModelError> {
    let mut m = Model::new("DCPM_Start");
    m.add(
        "dcpm",
        DcPmMachine::from_rating(VA_NOMINAL, IA_NOMINAL, N_NOMINAL_RPM, RA, LA, JR),
    )?;
    add_start_circuit(&mut m, "dcpm")?;
    let options = SimOptions::until(2.0)
        .every(5e-5)
        .tolerances(1e-7, 1e-9)
        .record(&COMPARED);
    Ok((m, options))
}

/// What the DC machine examples share around the machine `machine` (with pins `p`, `n` and
/// a flange): the armature-voltage ramp `ramp` into `signalVoltage` and `ground`, and the
/// load `loadInertia` with its torque step `loadTorque` → `loadTorqueStep`.
pub fn add_start_circuit(m: &mut Model, machine: &str) -> Result<(), ModelError> {
    m.add(
        "ramp",
        Ramp {
            height: VA,
            duration: T_RAMP,
            offset: 0.0,
            start: T_START,
        },
    )?;
    m.add("signalVoltage", VoltageSource)?;
    m.add("ground", Ground)?;
    m.add("loadInertia", Inertia::new(J_LOAD))?;
    m.add(
        "loadTorque",
        Step {
            height: -T_LOAD,
            offset: 0.0,
            start: T_STEP,
        },
    )?;
    m.add("loadTorqueStep", TorqueSource)?;
    m.connect("ramp.y", "signalVoltage.v")?;
    m.connect("signalVoltage.p", &format!("{machine}.p"))?;
    m.connect("signalVoltage.n", "ground.p")?;
    m.connect(&format!("{machine}.n"), "signalVoltage.n")?;
    m.connect(&format!("{machine}.flange"), "loadInertia.flange_a")?;
    m.connect("loadInertia.flange_b", "loadTorqueStep.flange")?;
    m.connect("loadTorque.y", "loadTorqueStep.tau")
}

/// The reference result file, `models/data/reference/DCPM_Start.csv`.
pub fn reference_file() -> PathBuf {
    reference_dir().join("DCPM_Start.csv")
}

/// Compares every signal of [`COMPARED`] in `result` with the reference inside the tube of
/// relative width `tol`.
pub fn compare(result: &SimResult, tol: f64) -> Result<Vec<TubeReport>, CompareError> {
    let reference = Table::read(&reference_file())?;
    COMPARED
        .iter()
        .map(|&name| {
            let y = result.column(name).ok_or_else(|| CompareError::Missing {
                signal: name.into(),
                source_name: "result",
            })?;
            compare_column(&reference, name, &result.time, y, tol)
        })
        .collect()
}
