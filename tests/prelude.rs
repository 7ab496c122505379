//! A program written against `clutchwork::prelude` alone: parameters changed by name for a
//! run (`Params`), checked as they are set, and the run's result against the closed form of
//! an impulsive lock-up (the paper's eq. 12: `ω₁ = J_e ω₀ / (J_e + J_v)`).

use clutchwork::components::friction::IdealClutch;
use clutchwork::components::rotational::Inertia;
use clutchwork::components::signals::BooleanSchedule;
use clutchwork::prelude::*;

fn lockup() -> Result<HybridSystem, ModelError> {
    let mut m = Model::new("lockup");
    m.add("motor", Inertia::spinning(0.5, 3.0))?;
    m.add("clutch", IdealClutch::default())?;
    m.add("command", BooleanSchedule::on_at(1.0))?;
    m.add("wheel", Inertia::new(90.0))?;
    m.connect("motor.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "wheel.flange_a")?;
    m.connect("command.y", "clutch.engaged")?;
    HybridSystem::new(m)
}

#[test]
fn parameters_set_by_name_change_the_run() -> Result<(), Box<dyn std::error::Error>> {
    let sys = lockup()?;
    let mut params = sys.params();
    params.set("wheel.J", 9.5)?.set("motor.J", 0.5)?;
    assert_eq!(params.get("wheel.J")?, 9.5);
    let result = simulate_with(&sys, &params, &SimOptions::until(2.0).every(0.01))?;
    let w1 = result.value_at("wheel.w", 1.5).ok_or("no wheel.w")?;
    assert!((w1 - 0.5 * 3.0 / (0.5 + 9.5)).abs() < 1e-9, "w1 = {w1}");
    // The defaults are the model's, untouched by the run's values.
    assert_eq!(sys.params().get("wheel.J")?, 90.0);
    Ok(())
}

#[test]
fn a_wrong_name_or_value_is_refused_as_it_is_set() -> Result<(), ModelError> {
    let sys = lockup()?;
    let mut params = sys.params();
    let e = params.set("wheel.JJ", 2.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no parameter 'wheel.JJ' in the model (did you mean 'wheel.J'?)"
    );
    let e = params.set("wheel.J", -2.0).unwrap_err();
    assert!(matches!(e, ModelError::InvalidParameter { .. }), "{e}");
    assert_eq!(params.get("wheel.J")?, 90.0, "a refused value was kept");
    params.check()
}
