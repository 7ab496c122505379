//! Relations between a component's parameters (a static friction coefficient at least the
//! kinetic one, a limiter's `min` at most its `max`, a PI's start value within its output
//! bounds) hold after every change, not only when the component is built: `set_param` and a
//! run's parameter values that break one are refused, naming the parameter, and change
//! nothing. Before, only the build checked them, so `--set`, `--vary` and `set_param` could
//! run a clutch that sticks weaker than it slides.

use clutchwork_components::controllers::PI;
use clutchwork_components::friction::{Brake, Clutch, FrictionLaw, RollingResistance};
use clutchwork_components::signals::{Constant, Limiter};
use clutchwork_core::{Component, HybridSystem, Model, ModelError, Order};
use clutchwork_solvers::{simulate_with, SimError, SimOptions};

/// A model holding one `component` named `c`.
fn model_of(component: impl Component) -> Model {
    let mut m = Model::new("relations");
    m.add("c", component).unwrap();
    m
}

/// `(parameter, order, other)` of every relation `component` states, by local names.
fn relations(component: impl Component) -> Vec<(String, Order, String)> {
    let m = model_of(component);
    let name = |id: clutchwork_core::ParamId| {
        let path = &m.params()[id.index()].path;
        path.strip_prefix("c.").unwrap_or(path).to_string()
    };
    (m.relations().iter())
        .map(|r| (name(r.param), r.order, name(r.other)))
        .collect()
}

fn kinetic_clutch() -> Clutch {
    Clutch::new(
        100.0,
        FrictionLaw::StaticKinetic {
            mu_static: 0.5,
            mu_kinetic: 0.3,
        },
    )
}

fn stribeck_brake() -> Brake {
    Brake::new(
        100.0,
        FrictionLaw::Stribeck {
            static_: 0.5,
            kinetic: 0.3,
            w_s: 1.0,
            delta: 1.0,
            viscous: 0.0,
        },
    )
}

#[test]
fn the_library_states_its_relations() {
    let r = |a: &str, o, b: &str| (a.to_string(), o, b.to_string());
    assert_eq!(
        relations(kinetic_clutch()),
        [r("mu_static", Order::AtLeast, "mu_kinetic")]
    );
    assert_eq!(
        relations(stribeck_brake()),
        [r("static", Order::AtLeast, "kinetic")]
    );
    assert_eq!(
        relations(Limiter::default()),
        [r("u_min", Order::AtMost, "u_max")]
    );
    assert_eq!(
        relations(PI::default()),
        [
            r("y_min", Order::Below, "y_max"),
            r("y0", Order::AtLeast, "y_min"),
            r("y0", Order::AtMost, "y_max"),
        ]
    );
    assert_eq!(
        relations(RollingResistance::default()),
        [r("f_static", Order::AtLeast, "f_dynamic")]
    );
}

/// Setting `path` to `value` fails with `message`, and changes nothing.
fn refused(m: &mut Model, path: &str, value: f64, message: &str) {
    let before = m.param_values();
    match m.set_param(path, value) {
        Err(e @ ModelError::RelationBroken { .. }) => assert_eq!(e.to_string(), message),
        other => panic!("setting {path} = {value}: {other:?}"),
    }
    assert_eq!(m.param_values(), before, "a refused change changed a value");
}

#[test]
fn set_param_keeps_every_relation_from_either_side() {
    let mut m = model_of(kinetic_clutch());
    refused(
        &mut m,
        "c.mu_kinetic",
        0.6,
        "c: parameter 'mu_static' = 0.5 is invalid: it must be at least mu_kinetic = 0.6",
    );
    refused(
        &mut m,
        "c.mu_static",
        0.2,
        "c: parameter 'mu_static' = 0.2 is invalid: it must be at least mu_kinetic = 0.3",
    );
    // Equal coefficients are allowed (a Coulomb law), and a change that keeps the order.
    m.set_param("c.mu_kinetic", 0.5).unwrap();
    m.set_param("c.mu_static", 0.8).unwrap();

    let mut m = model_of(Limiter::default());
    refused(
        &mut m,
        "c.max",
        -2.0,
        "c: parameter 'u_min' = -1 is invalid: it must be at most u_max = -2",
    );
    m.set_param("c.max", -1.0).unwrap(); // min = max is a constant output

    let mut m = model_of(PI::default());
    refused(
        &mut m,
        "c.y_max",
        -1.0,
        "c: parameter 'y_min' = -1 is invalid: it must be below y_max = -1",
    );
    refused(
        &mut m,
        "c.y_min",
        0.5,
        "c: parameter 'y0' = 0 is invalid: it must be at least y_min = 0.5",
    );
    refused(
        &mut m,
        "c.y0",
        2.0,
        "c: parameter 'y0' = 2 is invalid: it must be at most y_max = 1",
    );

    let mut m = model_of(RollingResistance::default());
    refused(
        &mut m,
        "c.f_dynamic",
        0.05,
        "c: parameter 'f_static' = 0.03 is invalid: it must be at least f_dynamic = 0.05",
    );
}

#[test]
fn a_run_whose_values_break_a_relation_is_refused_before_it_starts() {
    let mut m = model_of(Limiter::default());
    m.add("u", Constant { k: 0.5 }).unwrap();
    m.connect("u.y", "c.u").unwrap();
    let min = m.param_id("c.min").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let mut p = sys.model().param_values();
    p[min.index()] = 2.0;
    match simulate_with(&sys, &p, &SimOptions::until(1.0)) {
        Err(SimError::Options(message)) => assert_eq!(
            message,
            "c: parameter 'u_min' = 2 is invalid: it must be at most u_max = 1"
        ),
        other => panic!("{:?}", other.map(|r| r.time.len())),
    }
    p[min.index()] = 0.75;
    let r = simulate_with(&sys, &p, &SimOptions::until(1.0)).unwrap();
    assert_eq!(r.value_at("c.y", 0.5), Some(0.75));
}

#[test]
fn a_relation_broken_when_built_names_the_parameter() {
    let mut m = Model::new("relations");
    let err = m
        .add(
            "c",
            Limiter {
                u_min: 2.0,
                u_max: 1.0,
            },
        )
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "c: parameter 'u_min' = 2 is invalid: it must be at most u_max = 1"
    );
}
