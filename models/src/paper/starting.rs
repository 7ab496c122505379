//! What the vehicle and the rig share about starting: the armature supply and the coupling
//! of the motor to its load, rigid for a direct start and through the clutch for a clutch
//! start.

use clutchwork_components::friction::IdealClutch;
use clutchwork_components::signals::{BooleanSchedule, Constant, TimeTable};
use clutchwork_core::{Model, ModelError};

use super::params::Engagement;
use super::run::Start;

/// Adds the armature voltage signal `supply`: for a direct start a step from 0 to
/// `direct_voltage` at `at`; for a clutch start the constant `idle_voltage(idle_rpm)`, on
/// which the motor idles from the beginning.
pub(crate) fn add_supply(
    m: &mut Model,
    start: Start,
    at: f64,
    direct_voltage: f64,
    idle_voltage: impl Fn(f64) -> f64,
) -> Result<(), ModelError> {
    match start {
        Start::Direct => m.add(
            "supply",
            TimeTable {
                times: vec![at, at],
                values: vec![0.0, direct_voltage],
            },
        )?,
        Start::Clutch { idle_rpm } => m.add(
            "supply",
            Constant {
                k: idle_voltage(idle_rpm),
            },
        )?,
    };
    Ok(())
}

/// Couples the flange `driving` to `driven`: rigidly for a direct start; for a clutch start
/// through the clutch `clutch`, commanded to engage at `at`.
pub(crate) fn couple(
    m: &mut Model,
    start: Start,
    engagement: Engagement,
    at: f64,
    driving: &str,
    driven: &str,
) -> Result<(), ModelError> {
    match start {
        Start::Direct => m.connect(driving, driven),
        Start::Clutch { .. } => {
            m.add(
                "clutch",
                IdealClutch {
                    capacity: match engagement {
                        Engagement::Impulsive => None,
                        Engagement::Slipping { torque } => Some(torque),
                    },
                },
            )?;
            m.add("command", BooleanSchedule::on_at(at))?;
            m.connect(driving, "clutch.flange_a")?;
            m.connect("clutch.flange_b", driven)?;
            m.connect("command.y", "clutch.engaged")
        }
    }
}
