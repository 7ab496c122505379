//! The benchmark cases, shared by the criterion benches (`cargo bench`) and the bench example
//! (`cargo run --release --example bench`), so both measure the same thing.

use clutchwork_components::friction::{Clutch, FrictionLaw};
use clutchwork_components::rotational::{Inertia, Spring};
use clutchwork_components::signals::Step;
use clutchwork_core::{HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate_with, SimOptions, SimResult};
use rayon::prelude::*;

use crate::msl::coupled_clutches::coupled_clutches;
use crate::paper::params::Vehicle;
use crate::paper::run::{options, RunError, Start};
use crate::paper::study::{vehicle_bases, IdleSetting};
use crate::paper::vehicle::{self, Form};

/// A compiled model with the options and parameters of one run.
pub struct Case {
    /// The model, compiled.
    pub system: HybridSystem,
    /// The run's options.
    pub options: SimOptions,
    /// The run's parameter values.
    pub params: Vec<f64>,
}

impl Case {
    fn new(model: Model, options: SimOptions) -> Result<Case, ModelError> {
        let system = HybridSystem::new(model)?;
        let params = system.model().param_values();
        Ok(Case {
            system,
            options,
            params,
        })
    }

    /// One run.
    pub fn run(&self) -> Result<SimResult, RunError> {
        Ok(simulate_with(&self.system, &self.params, &self.options)?)
    }
}

/// The paper's vehicle (Table 1), 20 s at rtol 1e-6 with 100 Hz output of the armature
/// current, the motor speed and the wheel speed.
pub fn vehicle_case(start: Start) -> Result<Case, ModelError> {
    let p = Vehicle::table1();
    let form = Form::Composed;
    let bases = vehicle_bases(&p);
    Case::new(
        vehicle::build(&p, start, form)?,
        options(&vehicle::paths(form), &bases),
    )
}

/// The Fig. 7 sweep: clutch starts of the vehicle idling at 0–60 r/min every 0.5 r/min
/// (121 runs) on one compiled model, on one thread or on all cores. Returns each run's final
/// wheel speed.
pub fn idle_sweep(parallel: bool) -> Result<Vec<f64>, RunError> {
    let case = vehicle_case(Start::Clutch { idle_rpm: 30.0 })?;
    let idle = IdleSetting::find(
        case.system.model(),
        Vehicle::table1().k(),
        &["motor.rotor.w0"],
    )?;
    let one = |idle_rpm: f64| -> Result<f64, RunError> {
        let mut p = case.params.clone();
        idle.apply(&mut p, idle_rpm);
        let r = simulate_with(&case.system, &p, &case.options)?;
        Ok(r.column("wheel.flange_a.w")
            .and_then(|w| w.last().copied())
            .unwrap_or(0.0))
    };
    let grid: Vec<f64> = (0..=120).map(|k| 0.5 * k as f64).collect();
    if parallel {
        grid.par_iter().map(|&i| one(i)).collect()
    } else {
        grid.iter().map(|&i| one(i)).collect()
    }
}

/// The Modelica Standard Library's CoupledClutches (1.5 s).
pub fn coupled_clutches_case() -> Result<Case, ModelError> {
    let (model, options) = coupled_clutches()?;
    Case::new(model, options)
}

/// The scale case: a chain of `n` unit inertias joined by `n − 1` friction clutches (Coulomb,
/// sliding at 10 N·m, static limit 15 N·m) that close one after another, one every 0.1 s
/// (clutch k at 0.1·k − 0.05 s): the first inertia spins at 1 rad/s, each clutch slips, then
/// sticks, and the turning part of the chain grows by one inertia at a time. One simulated
/// second, output at the events only: whatever `n`, the same ten engagements happen in it,
/// so its cost against `n` is what one simulated second of a larger drivetrain costs.
pub fn chain_case(n: usize) -> Result<Case, ModelError> {
    chain(n, 1.0, |k| 0.1 * k as f64 - 0.05)
}

/// The same chain with every clutch closing within the first 0.9 s (clutch k at
/// 0.9·k / n s), the first inertia at 10 rad/s: the number of events in the simulated second
/// grows with `n`, and so, with every event a new mode of the whole model, does the cost per
/// event (docs/limitations.md).
pub fn chain_burst_case(n: usize) -> Result<Case, ModelError> {
    chain(n, 10.0, |k| 0.9 * k as f64 / n as f64)
}

/// `n` unit inertias, the first spinning at `w0`, clutch k closing at `close_at(k)`.
fn chain(n: usize, w0: f64, close_at: impl Fn(usize) -> f64) -> Result<Case, ModelError> {
    let mut m = Model::new(format!("chain_{n}"));
    for k in 0..n {
        let w = if k == 0 { w0 } else { 0.0 };
        m.add(&format!("j{k}"), Inertia::spinning(1.0, w))?;
    }
    for k in 1..n {
        // A static limit 1.5 times the sliding torque: a stuck clutch carries at most the
        // sliding torque of the one slipping next to it, so it stays stuck.
        let mut clutch = Clutch::new(20.0, FrictionLaw::Coulomb { mu: 0.5 });
        clutch.peak = 1.5;
        m.add(&format!("c{k}"), clutch)?;
        m.add(
            &format!("f{k}"),
            Step {
                height: 1.0,
                offset: 0.0,
                start: close_at(k),
            },
        )?;
        m.connect(&format!("j{}.flange_b", k - 1), &format!("c{k}.flange_a"))?;
        m.connect(&format!("c{k}.flange_b"), &format!("j{k}.flange_a"))?;
        m.connect(&format!("f{k}.y"), &format!("c{k}.f_normalized"))?;
    }
    let mut options = SimOptions::until(1.0).tolerances(1e-6, 1e-8);
    options.output = clutchwork_solvers::OutputGrid::EventsOnly;
    options.record = vec!["j0.w".into()];
    Case::new(m, options)
}

/// A ring of `n` unit inertias and `n` springs (`Spring::default()`), the first inertia
/// spinning at 1 rad/s: `2n` components, every one of them connected at both ends. The
/// size case of the model builder (`cargo run --release --example build_bench`).
pub fn spring_ring(n: usize) -> Result<Model, ModelError> {
    let mut m = Model::new(format!("spring_ring_{n}"));
    for k in 0..n {
        let w = if k == 0 { 1.0 } else { 0.0 };
        m.add(&format!("j{k}"), Inertia::spinning(1.0, w))?;
    }
    for k in 0..n {
        m.add(&format!("s{k}"), Spring::default())?;
        m.connect(&format!("j{k}.flange_b"), &format!("s{k}.flange_a"))?;
        m.connect(
            &format!("s{k}.flange_b"),
            &format!("j{}.flange_a", (k + 1) % n),
        )?;
    }
    Ok(m)
}
