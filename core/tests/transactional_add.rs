//! `add` is all or nothing: a component whose build fails halfway (after declaring
//! parameters, variables, connectors, equations, modes and sub-components, and connecting
//! some of them) leaves the model exactly as it was, so that a program that catches the
//! error can fix the value and add the component again under the same name.

mod common;

use clutchwork_core::{Check, Component, Domain, HybridSystem, Model, ModelError, Scope};
use common::*;

/// An inertia with a gear of its own inside, which fails after building all of it when
/// `fail` is set: a subsystem that states every kind of thing before it gives up.
struct Geared {
    j: f64,
    fail: bool,
}

impl Component for Geared {
    fn type_name(&self) -> &'static str {
        "Geared"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        s.param("ratio", 2.0, "1", Check::Positive)?;
        s.add("inner", Inertia { j: self.j, w0: 1.0 })?;
        s.add(
            "brake",
            Clutch {
                t_lock: 0.5,
                initially_locked: false,
            },
        )?;
        s.connect("inner.flange_b", "brake.flange_a")?;
        s.expose("flange", "inner.flange_a")?;
        s.var("extra", "1")?;
        s.port("spare", Domain::Rotational)?;
        if self.fail {
            return Err(ModelError::InvalidParameter {
                component: s.path(),
                parameter: "j".into(),
                value: self.j,
                reason: "a test's failure".into(),
            });
        }
        Ok(())
    }
}

/// What a model holds, counted, and the names it knows.
fn contents(m: &Model) -> String {
    format!(
        "{} vars {:?}, {} params, {} discretes, {} equations, {} transitions, {} instances, {} \
         connectors, {} connections, {} graph nodes, {} edges",
        m.vars().len(),
        m.vars().iter().map(|v| &v.path).collect::<Vec<_>>(),
        m.params().len(),
        m.discretes().len(),
        m.equations().len(),
        m.transitions().len(),
        m.instances().len(),
        m.connectors().len(),
        m.connections().len(),
        m.graph().node_count(),
        m.graph().edge_count(),
    )
}

fn base() -> Model {
    let mut m = Model::new("transactional");
    m.add("hub", Inertia { j: 1.0, w0: 0.0 }).unwrap();
    m
}

#[test]
fn a_failed_add_leaves_the_model_as_it_was() {
    let mut m = base();
    let before = contents(&m);
    let err = m.add("g", Geared { j: 1.0, fail: true }).unwrap_err();
    assert!(err.to_string().contains("a test's failure"), "{err}");
    assert_eq!(contents(&m), before);
    for gone in ["g.flange", "g.inner.flange_a", "g.spare"] {
        assert!(m.connector(gone).is_err(), "{gone} is still there");
    }
    assert!(m.param_id("g.ratio").is_err() && m.var_id("g.extra").is_err());
}

#[test]
fn after_a_failed_add_the_same_name_can_be_added_and_the_model_runs_as_if_it_never_was() {
    let mut m = base();
    // A subsystem that fails in its own part: the part's error, nothing of either kept.
    assert!(m
        .add(
            "g",
            Geared {
                j: -1.0,
                fail: false
            }
        )
        .is_err());
    assert!(m.add("g", Geared { j: 1.0, fail: true }).is_err());
    m.add(
        "g",
        Geared {
            j: 1.0,
            fail: false,
        },
    )
    .unwrap();
    m.connect("hub.flange_b", "g.flange").unwrap();

    let mut fresh = base();
    fresh
        .add(
            "g",
            Geared {
                j: 1.0,
                fail: false,
            },
        )
        .unwrap();
    fresh.connect("hub.flange_b", "g.flange").unwrap();
    assert_eq!(contents(&m), contents(&fresh));
    assert_eq!(
        format!("{:?}", m.equations()),
        format!("{:?}", fresh.equations())
    );
    HybridSystem::new(m).unwrap();
}
