//! MSL `Modelica.Electrical.Machines.Examples.DCMachines.DCEE_Start`: an electrically
//! (separately) excited DC machine whose field is switched on at t = 0 and whose armature is
//! started by a voltage ramp, then loaded by a torque step.
//!
//! The circuit is DCPM_Start's ([`add_start_circuit`]) with the machine replaced by a
//! [`DcEeMachine`] and a field source of its own:
//!
//! ```text
//! excitation ─▶ constantVoltage ─ p ─▶ dcee.fp ┄ dcee.fn ─▶ constantVoltage.n ─ groundExcitation
//! ramp ─▶ signalVoltage ─ p ─▶ dcee.p ┄ dcee.n ─▶ signalVoltage.n ─ ground
//!                                dcee.flange ─ loadInertia ─ loadTorqueStep ◀─ loadTorque
//! ```
//!
//! The machine data (`DcElectricalExcitedData` defaults, every loss but the two winding
//! resistances off, no stray field inductance): `ve = Re·ie + Le·die/dt`, `ψe = Le·ie`,
//! `va = Ra·ia + La·dia/dt + c·ψe·w`, `(Jr + JLoad)·dw/dt = c·ψe·ia + τ`, with the turns
//! ratio `c = (VaNominal − Ra·IaNominal)/(wNominal·Le·IeNominal) = 2/π` 1/rad. Both currents
//! start at 0.
//!
//! Our machine writes the flux as `K = k_f·i_f` (V·s/rad, `k_f = c·Le`), so the reference's
//! excitation flux `dcee.airGapDC.psi_e = Le·ie` is compared as `l_f · dcee.lf.i`; the other
//! signals are ours under the reference's names.

use clutchwork_components::electrical::{DcEeMachine, DcField, Ground, VoltageSource};
use clutchwork_components::signals::Constant;
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{SimOptions, SimResult};

use super::dcpm_start::{add_start_circuit, IA_NOMINAL, JR, LA, N_NOMINAL_RPM, RA, VA_NOMINAL};
use crate::reference::{self, CompareError, Comparison};

/// The excitation voltage `Ve` (V), applied from t = 0.
pub const VE: f64 = 100.0;
/// The machine data's nominal excitation current `IeNominal` (A).
pub const IE_NOMINAL: f64 = 1.0;
/// The field resistance `Re` (Ω).
pub const RE: f64 = 100.0;
/// The field inductance `Le` (H), all of it main inductance (`sigmae = 0`).
pub const LE: f64 = 1.0;

/// The reference's excitation flux, which our model computes as `LE · FIELD_CURRENT`.
pub const FLUX: &str = "dcee.airGapDC.psi_e";
/// Our field current.
pub const FIELD_CURRENT: &str = "dcee.lf.i";
/// What a run records: the field current and the reference's other signals.
pub const RECORDED: [&str; 4] = [
    FIELD_CURRENT,
    "dcee.la.i",
    "loadInertia.phi",
    "loadInertia.w",
];

/// The reference's tube width (relative to each signal's range, csv-compare).
pub const TUBE: f64 = 2e-3;

/// The machine of the example: the data record's rating with its field current at rest.
pub fn machine() -> DcEeMachine {
    let field = DcField {
        u_f: RE * IE_NOMINAL,
        i_f: IE_NOMINAL,
        l_f: LE,
    };
    DcEeMachine {
        i_f0: 0.0,
        ..DcEeMachine::from_rating(VA_NOMINAL, IA_NOMINAL, N_NOMINAL_RPM, RA, LA, JR, field)
    }
}

/// Builds the example and its run options (the reference run's: 0 to 2 s, output every
/// 5e-5 s, relative tolerance 1e-7).
pub fn dcee_start() -> Result<(Model, SimOptions), ModelError> {
    let mut m = Model::new("DCEE_Start");
    m.add("dcee", machine())?;
    add_start_circuit(&mut m, "dcee")?;
    m.add("excitation", Constant { k: VE })?;
    m.add("constantVoltage", VoltageSource)?;
    m.add("groundExcitation", Ground)?;
    m.connect("excitation.y", "constantVoltage.v")?;
    m.connect("constantVoltage.p", "dcee.fp")?;
    m.connect("constantVoltage.n", "dcee.fn")?;
    m.connect("constantVoltage.n", "groundExcitation.p")?;
    let options = SimOptions::until(2.0)
        .every(5e-5)
        .tolerances(1e-7, 1e-9)
        .record(&RECORDED);
    Ok((m, options))
}

/// Compares a run of [`dcee_start`] with the library's reference result: every signal of its
/// list inside csv-compare's tube of relative width `tol`, and the event instants.
pub fn compare(res: &SimResult, tol: f64) -> Result<Comparison, CompareError> {
    reference::compare_with("DCEE_Start", res, tol, 1e-6, |signal| {
        if signal == FLUX {
            let i_f = res.column(FIELD_CURRENT)?;
            Some(i_f.iter().map(|i| LE * i).collect())
        } else {
            res.column(signal).map(<[f64]>::to_vec)
        }
    })
}
