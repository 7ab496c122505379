//! A vehicle coasting to rest against rolling resistance, against the closed form: it
//! decelerates at `f_dynamic·g`, stops at `v0/(f_dynamic·g)` and stays; the energy ledger
//! books its whole kinetic energy `½·m·v0²` as dissipated by the rolling resistance. The
//! static coefficient may equal the dynamic one (the documented bound is
//! `f_static ≥ f_dynamic`), which is the case here.

use clutchwork_components::friction::RollingResistance;
use clutchwork_components::translational::Mass;
use clutchwork_components::G_N;
use clutchwork_core::{HybridSystem, Model};
use clutchwork_solvers::{simulate, EventKind, SimOptions};

#[test]
fn a_coasting_vehicle_stops_and_its_kinetic_energy_is_dissipated_by_the_road() {
    let (mass, v0, f) = (1000.0, 2.0, 0.02);
    let mut m = Model::new("coast");
    m.add("car", Mass::moving(mass, v0)).unwrap();
    m.add("road", RollingResistance::new(mass, f, f)).unwrap();
    m.connect("car.flange_b", "road.flange").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(
        &sys,
        &SimOptions::until(12.0).every(0.5).tolerances(1e-10, 1e-12),
    )
    .unwrap();
    let t_stop = v0 / (f * G_N);
    let stops: Vec<f64> = res
        .events_of("road")
        .filter(|e| e.kind != EventKind::Initial)
        .map(|e| e.time)
        .collect();
    assert_eq!(stops.len(), 1, "{:#?}", res.events);
    assert!(((stops[0] - t_stop) / t_stop).abs() < 1e-9, "{stops:?}");
    assert_eq!(res.value_at("car.v", 12.0).unwrap(), 0.0);
    let kinetic = 0.5 * mass * v0 * v0;
    let road = res.energy.component("road").unwrap();
    assert!(
        ((road.dissipated - kinetic) / kinetic).abs() < 1e-8,
        "{road:?}, expected {kinetic} J dissipated"
    );
    assert!(res.energy.relative_residual() < 1e-9, "{:?}", res.energy);
}
