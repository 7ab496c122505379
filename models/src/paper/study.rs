//! Everything the paper's figures and claims need, computed once from our models.

use clutchwork_core::{HybridSystem, Model, ModelError, ParamId};
use clutchwork_solvers::simulate_with;

use super::params::{rpm, Engagement, Rig, Vehicle};
use super::rig;
use super::run::{measure, options, run, Bases, Paths, RunError, Start, StartRun};
use super::strategy::{search, sweep, Search, SweepPoint, VariableIdle};
use super::vehicle::{self, Form};

/// The idle speeds of the vehicle's sweep (Fig. 7), r/min.
pub fn vehicle_idle_grid() -> Vec<f64> {
    (0..=24).map(|k| 10.0 + 2.5 * k as f64).collect()
}

/// The idle speeds of the rig's sweep (Fig. 11), r/min.
pub fn rig_idle_grid() -> Vec<f64> {
    (0..=30).map(|k| 10.0 + 2.0 * k as f64).collect()
}

/// The offline search's threshold on the jerk increase per step: a tenth of the recommended
/// jerk limit (m/s³) for the vehicle.
pub const VEHICLE_JERK_THRESHOLD: f64 = 1.0;

/// The offline search's threshold for the rig (rad/s³ of the loading motor's speed): the
/// same tenth of the limit, over the rig's radius of 1.
pub const RIG_JERK_THRESHOLD: f64 = 1.0;

/// The payloads over which the variable-idle strategy is calibrated (gross mass, kg).
pub const STRATEGY_MASSES: [f64; 4] = [700.0, 850.0, 1000.0, 1150.0];

/// The vehicle's results.
#[derive(Clone, Debug)]
pub struct VehicleStudy {
    /// The parameters.
    pub params: Vehicle,
    /// The direct start.
    pub direct: StartRun,
    /// The direct start with the mass lumped into `J_v` (eq. 4): the same trajectory.
    pub direct_lumped: StartRun,
    /// The clutch start at the paper's idle speed.
    pub clutch: StartRun,
    /// The same with the finite engagement.
    pub clutch_slipping: StartRun,
    /// The idle-speed sweep and search (the paper's ideal clutch).
    pub sweep: Search,
    /// The sweep with the finite engagement.
    pub sweep_slipping: Search,
    /// The variable-idle strategy calibrated over payloads.
    pub strategy: VariableIdle,
    /// The strategy's choice for the paper's load, and the clutch start it makes.
    pub strategy_start: Option<(f64, StartRun)>,
}

/// The rig's results.
#[derive(Clone, Debug)]
pub struct RigStudy {
    /// The parameters.
    pub params: Rig,
    /// The direct start.
    pub direct: StartRun,
    /// The clutch start idling at 22 r/min (Fig. 12).
    pub idle_22: StartRun,
    /// The clutch start idling at 32 r/min (Figs. 13, 14).
    pub idle_32: StartRun,
    /// The idle-speed sweep and search (ideal clutch).
    pub sweep: Search,
    /// The sweep with the finite engagement.
    pub sweep_slipping: Search,
}

/// The whole study.
#[derive(Clone, Debug)]
pub struct Study {
    /// The simulated vehicle.
    pub vehicle: VehicleStudy,
    /// The test rig.
    pub rig: RigStudy,
}

/// The vehicle's per-unit bases and measuring window.
pub fn vehicle_bases(p: &Vehicle) -> Bases {
    Bases {
        rated_current: p.rated_current,
        radius: p.wheel_radius,
        start: p.start,
        stop: p.stop,
    }
}

/// The rig's per-unit bases and measuring window (its load speed stays angular).
pub fn rig_bases(p: &Rig) -> Bases {
    Bases {
        rated_current: p.rated_current,
        radius: 1.0,
        start: p.start,
        stop: p.stop,
    }
}

/// A start of the vehicle (composed form).
pub fn vehicle_start(p: &Vehicle, start: Start) -> Result<StartRun, RunError> {
    vehicle_start_as(p, start, Form::Composed)
}

fn vehicle_start_as(p: &Vehicle, start: Start, form: Form) -> Result<StartRun, RunError> {
    run(
        vehicle::build(p, start, form)?,
        &vehicle::paths(form),
        &vehicle_bases(p),
        start,
    )
}

/// A start of the rig.
pub fn rig_start(p: &Rig, start: Start) -> Result<StartRun, RunError> {
    run(rig::build(p, start)?, &rig::paths(), &rig_bases(p), start)
}

/// Where a compiled clutch-start model holds its idle speed: the idle voltage
/// `supply.k = K·ω₀` and the driving end's initial speeds. Setting it changes parameters
/// only, so the modes compiled for one idle speed serve every other.
pub struct IdleSetting {
    voltage: ParamId,
    speeds: Vec<ParamId>,
    k: f64,
}

impl IdleSetting {
    /// The setting of `model` (motor constant `k`, V·s/rad) whose parts `spinning` (paths of
    /// their `w0` parameters) idle with the motor.
    pub fn find(model: &Model, k: f64, spinning: &[&str]) -> Result<IdleSetting, ModelError> {
        Ok(IdleSetting {
            voltage: model.param_id("supply.k")?,
            speeds: spinning
                .iter()
                .map(|path| model.param_id(path))
                .collect::<Result<Vec<_>, _>>()?,
            k,
        })
    }

    /// Sets the idle speed `idle_rpm` (r/min) in the parameter values `params`.
    pub fn apply(&self, params: &mut [f64], idle_rpm: f64) {
        params[self.voltage.index()] = self.k * rpm(idle_rpm);
        for id in &self.speeds {
            params[id.index()] = rpm(idle_rpm);
        }
    }
}

/// Clutch starts over the idle speeds `grid` of one compiled model (built at the first idle
/// speed), each point changing only the [`IdleSetting`].
fn idle_sweep(
    model: Model,
    paths: &Paths,
    bases: &Bases,
    grid: &[f64],
    k: f64,
    spinning: &[&str],
) -> Result<Vec<SweepPoint>, RunError> {
    let sys = HybridSystem::new(model)?;
    let idle = IdleSetting::find(sys.model(), k, spinning)?;
    let opts = options(paths, bases);
    let mut params = sys.model().param_values();
    sweep(grid, |idle_rpm| {
        idle.apply(&mut params, idle_rpm);
        let result = simulate_with(&sys, &params, &opts)?;
        measure(&result, paths, bases)
    })
}

/// The vehicle's offline search over `grid`.
pub fn vehicle_search(p: &Vehicle, grid: &[f64]) -> Result<Search, RunError> {
    let first = Start::Clutch {
        idle_rpm: grid.first().copied().unwrap_or(p.idle_rpm),
    };
    let form = Form::Composed;
    let points = idle_sweep(
        vehicle::build(p, first, form)?,
        &vehicle::paths(form),
        &vehicle_bases(p),
        grid,
        p.k(),
        &["motor.rotor.w0"],
    )?;
    Ok(search(points, VEHICLE_JERK_THRESHOLD))
}

/// The rig's offline search over `grid`.
pub fn rig_search(p: &Rig, grid: &[f64]) -> Result<Search, RunError> {
    let first = Start::Clutch {
        idle_rpm: grid.first().copied().unwrap_or(22.0),
    };
    let points = idle_sweep(
        rig::build(p, first)?,
        &rig::paths(),
        &rig_bases(p),
        grid,
        p.k(),
        &["motor.rotor.w0", "flywheel.w0"],
    )?;
    Ok(search(points, RIG_JERK_THRESHOLD))
}

/// `p` with the finite engagement of its [`Vehicle::engagement_torque`].
fn slipping_vehicle(p: &Vehicle) -> Vehicle {
    Vehicle {
        engagement: Engagement::Slipping {
            torque: p.engagement_torque(),
        },
        ..p.clone()
    }
}

fn slipping_rig(p: &Rig) -> Rig {
    Rig {
        engagement: Engagement::Slipping {
            torque: p.engagement_torque(),
        },
        ..p.clone()
    }
}

impl VehicleStudy {
    /// Runs the vehicle's starts, sweeps and strategy for `p`.
    pub fn run(p: &Vehicle) -> Result<VehicleStudy, RunError> {
        let clutch = Start::Clutch {
            idle_rpm: p.idle_rpm,
        };
        let slipping = slipping_vehicle(p);
        let grid = vehicle_idle_grid();
        // The strategy: the creep threshold for each payload, on a coarser grid.
        let coarse: Vec<f64> = (1..=16).map(|k| 5.0 * k as f64).collect();
        let strategy = VariableIdle::calibrate(
            &STRATEGY_MASSES
                .iter()
                .map(|&m| {
                    Vehicle {
                        mass: m,
                        ..p.clone()
                    }
                    .static_torque()
                })
                .collect::<Vec<_>>(),
            |resistance| {
                let mass = resistance / (p.f_static * p.g * p.wheel_radius / p.gear_ratio);
                vehicle_search(&Vehicle { mass, ..p.clone() }, &coarse)
            },
        )?;
        let strategy_start = match strategy.idle_for(p.static_torque()) {
            Some(idle_rpm) => Some((idle_rpm, vehicle_start(p, Start::Clutch { idle_rpm })?)),
            None => None,
        };
        Ok(VehicleStudy {
            direct: vehicle_start(p, Start::Direct)?,
            direct_lumped: vehicle_start_as(p, Start::Direct, Form::Lumped)?,
            clutch: vehicle_start(p, clutch)?,
            clutch_slipping: vehicle_start(&slipping, clutch)?,
            sweep: vehicle_search(p, &grid)?,
            sweep_slipping: vehicle_search(&slipping, &grid)?,
            strategy,
            strategy_start,
            params: p.clone(),
        })
    }
}

impl RigStudy {
    /// Runs the rig's starts and sweeps for `p`.
    pub fn run(p: &Rig) -> Result<RigStudy, RunError> {
        let grid = rig_idle_grid();
        Ok(RigStudy {
            direct: rig_start(p, Start::Direct)?,
            idle_22: rig_start(p, Start::Clutch { idle_rpm: 22.0 })?,
            idle_32: rig_start(p, Start::Clutch { idle_rpm: 32.0 })?,
            sweep: rig_search(p, &grid)?,
            sweep_slipping: rig_search(&slipping_rig(p), &grid)?,
            params: p.clone(),
        })
    }
}

impl Study {
    /// The study with the paper's parameters ([`Vehicle::table1`], [`Rig::table2`]).
    pub fn run() -> Result<Study, RunError> {
        Ok(Study {
            vehicle: VehicleStudy::run(&Vehicle::table1())?,
            rig: RigStudy::run(&Rig::table2())?,
        })
    }
}
