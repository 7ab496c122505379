//! A current-limited start (models/data/models/ev_current_limited.toml): the paper's vehicle
//! started from its full 60 V through a PI current controller, as an inverter limits it.
//! The current holds at the limit without overshoot, the car accelerates at the limit's
//! torque, the voltage stays within the supply's range, and the energy balance closes.

use std::path::Path;

use clutchwork::file::open;
use clutchwork::solvers::simulate;

#[test]
fn a_current_limited_start_holds_the_current_and_accelerates_at_its_torque() {
    let built = open(
        Path::new("models/data/models/ev_current_limited.toml"),
        Vec::new(),
    )
    .unwrap_or_else(|e| panic!("{}", e.report()));
    let r = simulate(&built.system, &built.options).unwrap();
    let p = |path: &str| {
        let m = built.system.model();
        m.params()[m.param_id(path).unwrap().index()].value
    };
    let (k, i_max) = (p("motor.k"), 2.0 * 56.0);
    let (i, v, w) = (
        r.column("motor.la.i").unwrap(),
        r.column("source.v").unwrap(),
        r.column("motor.rotor.w").unwrap(),
    );
    for (n, &t) in r.time.iter().enumerate() {
        assert!(
            i[n] <= i_max * (1.0 + 1e-6),
            "t = {t}: {} A above the limit",
            i[n]
        );
        assert!((0.0..=60.0 + 1e-9).contains(&v[n]), "t = {t}: {} V", v[n]);
        if t > 1.5 {
            assert!((i[n] - i_max).abs() < 5e-3 * i_max, "t = {t}: {} A", i[n]);
        }
    }
    // At the limit: (J_e + M·r_w²)·dw/dt = K·I_max − f_r·M·g·r_w.
    let j = 0.5 + 1000.0 * 0.3 * 0.3;
    let rate = (k * i_max - 0.01 * 1000.0 * 9.81 * 0.3) / j;
    let at = |t: f64| r.value_at("motor.rotor.w", t).unwrap();
    let measured = (at(15.0) - at(5.0)) / 10.0;
    assert!(
        (measured - rate).abs() < 5e-3 * rate,
        "{measured} vs {rate} rad/s2"
    );
    assert!(w[w.len() - 1] > 0.0);
    assert!(
        r.energy.relative_residual() < 1e-6,
        "{:e}",
        r.energy.relative_residual()
    );
}
