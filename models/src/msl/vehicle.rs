//! `Modelica.Mechanics.Translational.Examples.Vehicle`, built from our [`Vehicle`], and its
//! comparison with the library's reference result (`data/reference/Vehicle.csv`).
//!
//! Three vehicles of 100 kg on wheels of 0.25 m (`J = 0`), drag `Cd = 0.5` on 1 m², rolling
//! resistance `Cr = 0.01`. The nominal torque is the driving resistance at `vNom = 25/3.5 m/s`
//! on level ground times the radius, with the example's air density `rho = 1.18 kg/m³`; the
//! example does not hand that density to its vehicles, which drive through air of their
//! default 1.2 kg/m³ (and so settle a little below `vNom`). `vehicle` is driven by a multiple of
//! it from a table of time (0 until 5 s, 5.6 until 10.8 s, 1 until 20 s, 2.8 until 25 s while
//! the road rises by 5 %, 1 until 50 s, −5 until 55 s, then 0); `vehicle1` by twice that,
//! pulling `trailer` (not driven) coupled at its tow point; the three share the road's
//! inclination. The library's rolling resistance is regularised (linear in `v` within
//! `vReg = 1 mm/s` of standstill), and so is ours here (`v_reg`); a vehicle of ours sticks at
//! standstill without it (see the test, which runs `vehicle` that way too).

use clutchwork_components::rotational::TorqueSource;
use clutchwork_components::signals::{Gain, TimeTable};
use clutchwork_components::vehicle::Vehicle;
use clutchwork_components::G_N;
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{SimOptions, SimResult};

use crate::reference::{self, CompareError, Comparison};

/// The example's vehicle: `m`, `R`, `A`, `Cd`, `Cr` of the library's example, the default
/// `rho` of the library's `Vehicle`.
fn vehicle() -> Vehicle {
    Vehicle {
        m: 100.0,
        j: 0.0,
        r: 0.25,
        g: G_N,
        f_static: 0.01,
        f_dynamic: 0.01,
        v_reg: 1e-3,
        inclination: 0.0,
        use_inclination_input: true,
        rho: 1.2,
        cd: 0.5,
        area: 1.0,
        v_wind: 0.0,
        v0: 0.0,
        s0: 0.0,
    }
}

/// A table of time that jumps at each of `steps`' times (the value before, then after).
fn jumps(start: f64, steps: &[(f64, f64)]) -> TimeTable {
    let mut times = vec![0.0];
    let mut values = vec![start];
    let mut last = start;
    for &(t, v) in steps {
        times.extend([t, t]);
        values.extend([last, v]);
        last = v;
    }
    TimeTable { times, values }
}

/// How the example's driven vehicles roll.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rolling {
    /// Regularised, as the library's: the example itself.
    Regularised,
    /// Sticking at standstill, ours (`v_reg = 0`) for `vehicle` and `vehicle1`; the trailer
    /// stays regularised, or the coupled pair standing would hold one constraint twice.
    StickSlip,
}

/// The example's model and its run: 0 to 60 s, output every 5 ms, as the reference (Dymola,
/// DASSL, tolerance 1e-6); ours at `rtol = 1e-7`, `atol = 1e-9`.
pub fn vehicle_example(rolling: Rolling) -> Result<(Model, SimOptions), ModelError> {
    let v = vehicle();
    let v_nom = 25.0 / 3.5;
    let rho = 1.18;
    let drag = v.cd * v.area * rho * v_nom * v_nom / 2.0;
    let roll = v.f_dynamic * v.m * G_N;
    let nominal = (drag + roll) * v.r;
    let mut m = Model::new("Vehicle");
    m.add(
        "torqueFactor",
        jumps(
            0.0,
            &[
                (5.0, 5.6),
                (10.8, 1.0),
                (20.0, 2.8),
                (25.0, 1.0),
                (50.0, -5.0),
                (55.0, 0.0),
            ],
        ),
    )?;
    m.add("inclination", jumps(0.0, &[(20.0, 0.05), (25.0, 0.0)]))?;
    m.add("gain", Gain { k: nominal })?;
    m.add("gain1", Gain { k: 2.0 })?;
    m.add("torque", TorqueSource)?;
    m.add("torque1", TorqueSource)?;
    for name in ["vehicle", "vehicle1", "trailer"] {
        let driven = name != "trailer";
        let v_reg = if driven && rolling == Rolling::StickSlip {
            0.0
        } else {
            v.v_reg
        };
        m.add(name, Vehicle { v_reg, ..v.clone() })?;
        m.connect("inclination.y", &format!("{name}.inclination"))?;
    }
    m.connect("torqueFactor.y", "gain.u")?;
    m.connect("gain.y", "torque.tau")?;
    m.connect("gain.y", "gain1.u")?;
    m.connect("gain1.y", "torque1.tau")?;
    m.connect("torque.flange", "vehicle.flange_r")?;
    m.connect("torque1.flange", "vehicle1.flange_r")?;
    m.connect("vehicle1.flange_t", "trailer.flange_t")?;
    Ok((
        m,
        SimOptions::until(60.0).every(5e-3).tolerances(1e-7, 1e-9),
    ))
}

/// Compares a run of [`vehicle_example`] with the library's reference result: every signal
/// of its list (each vehicle's position and velocity) inside csv-compare's tube of relative
/// width `tol`, and the event instants.
pub fn compare(res: &SimResult, tol: f64) -> Result<Comparison, CompareError> {
    reference::compare("Vehicle", res, tol, 1e-6)
}
