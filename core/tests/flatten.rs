//! Flattening a motor–inertia–clutch–inertia drive, and the structural errors that name the
//! part at fault.

mod common;

use clutchwork_core::{HybridSystem, Model, ModelError};
use common::*;

fn names(model: &Model, vars: &[clutchwork_core::VarId]) -> Vec<String> {
    vars.iter()
        .map(|v| model.vars()[v.index()].path.clone())
        .collect()
}

#[test]
fn open_clutch_flattens_to_three_states_with_aliases_merged() {
    let sys = HybridSystem::new(drive(false)).unwrap();
    let d = sys.initial_discretes(0.0);
    let mode = sys.mode(&d).unwrap();
    let model = sys.model();
    assert_eq!(names(model, &mode.states), ["la.i", "motor.w", "wheel.w"]);
    // Square: one equation per unknown (the derivatives and the algebraic variables).
    let flat = sys.flat_mode(&d).unwrap();
    assert_eq!(
        flat.equations.len(),
        flat.states.len() + flat.algebraics.len()
    );
    assert_eq!(flat.equations.len(), mode.n_equations());
    // Every connection equality and two-pin current balance became an alias.
    let aliased = names(
        model,
        &flat.aliases.iter().map(|a| a.var).collect::<Vec<_>>(),
    );
    for v in [
        "ra.p.v",
        "emf.n.v",
        "ground.p.v",
        "clutch.flange_a.w",
        "la.p.i",
    ] {
        assert!(
            aliased.iter().any(|a| a == v),
            "{v} should be an alias: {aliased:?}"
        );
    }
    insta::assert_snapshot!("drive_open", sys.dump_mode(&d).unwrap());
}

#[test]
fn locked_clutch_merges_the_two_speeds() {
    let sys = HybridSystem::new(drive(false)).unwrap();
    let mut d = sys.initial_discretes(0.0);
    let clutch = sys
        .model()
        .discretes()
        .iter()
        .position(|i| i.path == "clutch.mode")
        .unwrap();
    d[clutch] = 1;
    let mode = sys.mode(&d).unwrap();
    assert_eq!(names(sys.model(), &mode.states), ["la.i", "motor.w"]);
    insta::assert_snapshot!("drive_locked", sys.dump_mode(&d).unwrap());
}

fn expect_err(model: Model) -> ModelError {
    let sys = HybridSystem::new(model).unwrap();
    let d = sys.initial_discretes(0.0);
    sys.mode(&d).unwrap_err()
}

#[test]
fn floating_circuit_is_under_determined_and_names_the_node() {
    let mut m = Model::new("floating");
    m.add("source", VoltageSource { v: 1.0 }).unwrap();
    m.add("r", Resistor { r: 2.0 }).unwrap();
    m.connect("source.p", "r.p").unwrap();
    m.connect("source.n", "r.n").unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    assert!(matches!(e, ModelError::UnderDetermined { .. }), "{text}");
    assert!(text.contains("needs a Ground"), "{text}");
    assert!(text.contains(".v"), "names the floating potential: {text}");
}

#[test]
fn parallel_voltage_sources_are_over_determined_and_both_named() {
    let mut m = Model::new("parallel");
    m.add("s1", VoltageSource { v: 10.0 }).unwrap();
    m.add("s2", VoltageSource { v: 12.0 }).unwrap();
    m.add("r", Resistor { r: 1.0 }).unwrap();
    m.add("g", Ground).unwrap();
    for (a, b) in [
        ("s1.p", "s2.p"),
        ("s1.p", "r.p"),
        ("s1.n", "s2.n"),
        ("s1.n", "r.n"),
        ("s1.n", "g.p"),
    ] {
        m.connect(a, b).unwrap();
    }
    let e = expect_err(m);
    let text = e.to_string();
    assert!(matches!(e, ModelError::OverDetermined { .. }), "{text}");
    assert!(text.contains("s1") && text.contains("s2"), "{text}");
}

#[test]
fn inertia_with_two_prescribed_speeds_is_over_determined() {
    let mut m = Model::new("two_speeds");
    m.add(
        "speed1",
        Speed {
            w0: 1.0,
            slope: 0.0,
        },
    )
    .unwrap();
    m.add(
        "speed2",
        Speed {
            w0: 2.0,
            slope: 1.0,
        },
    )
    .unwrap();
    m.add("inertia", Inertia { j: 1.0, w0: 0.0 }).unwrap();
    m.connect("speed1.flange", "inertia.flange_a").unwrap();
    m.connect("speed2.flange", "inertia.flange_b").unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    assert!(matches!(e, ModelError::OverDetermined { .. }), "{text}");
    assert!(text.contains("speed1") && text.contains("speed2"), "{text}");
}

#[test]
fn one_prescribed_speed_drives_an_inertia() {
    let mut m = Model::new("one_speed");
    m.add(
        "speed",
        Speed {
            w0: 1.0,
            slope: 2.0,
        },
    )
    .unwrap();
    m.add("inertia", Inertia { j: 3.0, w0: 1.0 }).unwrap();
    m.connect("speed.flange", "inertia.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let mode = sys.mode(&sys.initial_discretes(0.0)).unwrap();
    // The speed constraint on the inertia's state is used differentiated: der(w) = 2, and
    // the inertia's torque is J·2 = 6.
    let n = sys.model().vars().len();
    assert_eq!(mode.n_states(), 1);
    let out = mode_values(&sys, &sys.initial_discretes(0.0), 0.5, &[2.0]);
    assert_eq!(out[n], 2.0);
    let tau = sys.model().var_id("speed.flange.tau").unwrap();
    assert_eq!(out[tau.index()], -6.0);
}

#[test]
fn wiring_errors_name_the_connector() {
    let mut m = drive(false);
    let e = m.connect("motor.flange_c", "wheel.flange_b").unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("motor.flange_c") && text.contains("flange_a, flange_b"),
        "{text}"
    );
    let e = m.connect("motor.flange_b", "la.p").unwrap_err();
    assert!(matches!(e, ModelError::DomainMismatch { .. }), "{e}");
    let e = m.add("motor", Inertia { j: 1.0, w0: 0.0 }).unwrap_err();
    assert!(matches!(e, ModelError::DuplicateName { .. }), "{e}");
    let e = m.add("bad", Inertia { j: -1.0, w0: 0.0 }).unwrap_err();
    assert_eq!(
        e.to_string(),
        "bad: parameter 'J' = -1 is invalid: it must be positive"
    );
    let e = m
        .add(
            "nan",
            Inertia {
                j: f64::NAN,
                w0: 0.0,
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("finite"), "{e}");
}

#[test]
fn floating_circuit_with_a_coil_still_asks_for_a_ground() {
    let mut m = Model::new("floating_rl");
    m.add("source", VoltageSource { v: 1.0 }).unwrap();
    m.add("r", Resistor { r: 2.0 }).unwrap();
    m.add("l", Inductor { l: 0.1 }).unwrap();
    m.connect("source.p", "r.p").unwrap();
    m.connect("r.n", "l.p").unwrap();
    m.connect("l.n", "source.n").unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    assert!(matches!(e, ModelError::UnderDetermined { .. }), "{text}");
    assert!(text.contains("needs a Ground"), "{text}");
}

/// A drag `tau = c·w` on a flange whose coefficient steps up at t = 0.5 (a mode of its own),
/// stated either as one equation reading the mode through a select or as one equation per mode,
/// by its [`Law`]. A third mode, `held` (never entered by the run), has no case of its own in
/// the select: a mode beyond the last case reads the last.
struct Drag {
    by_select: bool,
    law: Law,
}

/// How a [`Drag`]'s torque reads its mode.
#[derive(Clone, Copy, Debug)]
enum Law {
    /// `tau = 2·w`, then `5·w`.
    Linear,
    /// From a table of speed, `tau = f(w)`, then `2.5·f(w)`.
    Table,
    /// `tau = atan(2·w)`, then `atan(5·w)`: the select under a function.
    Atan,
    /// `tau = f(w)`, then `f(2·w)`: the select in a table's argument.
    TableOfSpeed,
}

impl clutchwork_core::Component for Drag {
    fn type_name(&self) -> &'static str {
        "Drag"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        let m = s.modes("mode", &["light", "heavy", "held"], 0)?;
        let w = f.w().clone();
        let (xs, ys) = (vec![0.0, 5.0, 10.0], vec![0.0, 10.0, 40.0]);
        let (light, heavy) = match (self.law, self.by_select) {
            (Law::Linear, _) => (2.0 * &w, 5.0 * &w),
            (Law::Table, _) => {
                let f_w = s.table("law", w, xs, ys)?;
                (f_w.clone(), 2.5 * f_w)
            }
            (Law::Atan, true) => {
                let tau = m.select(vec![2.0 * &w, 5.0 * &w]).atan();
                (tau.clone(), tau)
            }
            (Law::Atan, false) => ((2.0 * &w).atan(), (5.0 * &w).atan()),
            (Law::TableOfSpeed, true) => {
                let tau = s.table("law", m.select(vec![w.clone(), 2.0 * &w]), xs, ys)?;
                (tau.clone(), tau)
            }
            (Law::TableOfSpeed, false) => (
                s.table("law", w.clone(), xs.clone(), ys.clone())?,
                s.table("law_heavy", 2.0 * &w, xs, ys)?,
            ),
        };
        if self.by_select {
            s.eq(f.tau(), m.select(vec![light, heavy]))?;
        } else {
            s.eq_in(m.is(&[0]), f.tau(), light)?;
            s.eq_in(m.is(&[1, 2]), f.tau(), heavy)?;
        }
        let cmd = s.time_table("command", vec![0.5, 0.5], vec![0.0, 1.0])?;
        s.transition(
            m,
            &[0],
            1,
            clutchwork_core::Condition::gt(cmd - 0.5),
            "light -> heavy",
        )?;
        Ok(())
    }
}

fn dragged_drive(by_select: bool, law: Law) -> HybridSystem {
    let mut m = drive(false);
    m.add("drag", Drag { by_select, law }).unwrap();
    m.connect("wheel.flange_b", "drag.flange").unwrap();
    HybridSystem::new(m).unwrap()
}

/// A mode read through a select in an equation active in every mode keeps that equation out
/// of the aliases shared by all modes; either way of stating the drag gives the same modes
/// (states, aliases, derivatives) and the same lock-up impulse.
#[test]
fn a_mode_read_by_a_select_flattens_like_an_equation_per_mode() {
    for law in [Law::Linear, Law::Table, Law::Atan, Law::TableOfSpeed] {
        select_against_per_mode(law);
    }
}

fn select_against_per_mode(law: Law) {
    let (select, per_mode) = (dragged_drive(true, law), dragged_drive(false, law));
    // The two paths of flattening: from scratch in every mode, and from the shared aliases.
    assert!(!select.shares_invariant_aliases() && per_mode.shares_invariant_aliases());
    let model = select.model();
    let p = model.param_values();
    let index = |path: &str| {
        model
            .discretes()
            .iter()
            .position(|i| i.path == path)
            .unwrap()
    };
    let (clutch, drag) = (index("clutch.mode"), index("drag.mode"));
    for (c, g) in [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)] {
        let mut d = select.initial_discretes(0.0);
        d[clutch] = c;
        d[drag] = g;
        let (a, b) = (select.mode(&d).unwrap(), per_mode.mode(&d).unwrap());
        assert_eq!(names(model, &a.states), names(model, &b.states), "{d:?}");
        // The select resolved to the mode's case: the same variables eliminated.
        let aliased = |sys: &HybridSystem| {
            let flat = sys.flat_mode(&d).unwrap();
            let vars: Vec<_> = flat.aliases.iter().map(|a| a.var).collect();
            names(model, &vars)
        };
        assert_eq!(aliased(&select), aliased(&per_mode), "{d:?}");
        // Printed (`check --equations`) with the mode's case, wherever the select was.
        let printed = select.dump_mode(&d).unwrap();
        assert!(!printed.contains("select("), "{law:?} {d:?}: {printed}");
        let x: Vec<f64> = (0..a.n_states()).map(|k| 1.0 + 0.5 * k as f64).collect();
        let rates = |m: &clutchwork_core::compile::mode::CompiledMode| {
            let mut ws = m.rhs.workspace();
            let args = clutchwork_core::compile::tape::TapeArgs {
                t: 0.7,
                x: &x,
                dx: &[],
                p: &p,
                d: &d,
            };
            m.rhs.eval(&args, &mut ws).unwrap();
            (0..m.n_states())
                .map(|k| m.rhs.output(&ws, k))
                .collect::<Vec<f64>>()
        };
        let (ra, rb) = (rates(&a), rates(&b));
        for (u, v) in ra.iter().zip(&rb) {
            assert!(
                (u - v).abs() <= 1e-12 * v.abs().max(1.0),
                "{d:?}: {ra:?} vs {rb:?}"
            );
        }
        // Entering the mode from the start values (the clutch locks with the wheel at rest).
        let (mut va, mut vb) = (
            select.start_values(&p).unwrap(),
            per_mode.start_values(&p).unwrap(),
        );
        select.impulse(1.0, &p, &d, &mut va).unwrap();
        per_mode.impulse(1.0, &p, &d, &mut vb).unwrap();
        for path in ["motor.w", "wheel.w"] {
            let v = model.var_id(path).unwrap().index();
            assert!(
                (va[v] - vb[v]).abs() <= 1e-12,
                "{d:?} {path}: {} vs {}",
                va[v],
                vb[v]
            );
        }
    }
}

/// A component that observes its relative speed and tries to use an observed variable.
struct Observer {
    misuse: bool,
}

impl clutchwork_core::Component for Observer {
    fn type_name(&self) -> &'static str {
        "Observer"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        s.eq(a.tau(), 0.0)?;
        s.eq(b.tau(), 0.0)?;
        let slip = s.observe("slip", "rad/s", b.w() - a.w())?;
        if self.misuse {
            s.eq(&slip, 1.0)?;
        }
        Ok(())
    }
}

#[test]
fn observed_variables_are_computed_from_the_solution_and_never_unknowns() {
    let mut m = drive(false);
    m.add("probe", Observer { misuse: false }).unwrap();
    m.connect("probe.flange_a", "motor.flange_b").unwrap();
    m.connect("probe.flange_b", "wheel.flange_b").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let model = sys.model();
    for locked in [0u32, 1] {
        let mut d = sys.initial_discretes(0.0);
        let clutch = model
            .discretes()
            .iter()
            .position(|i| i.path == "clutch.mode")
            .unwrap();
        d[clutch] = locked;
        let mode = sys.mode(&d).unwrap();
        let observed: Vec<_> = ["clutch.mode", "probe.slip"]
            .iter()
            .map(|n| model.var_id(n).unwrap())
            .collect();
        for v in &observed {
            let flat = sys.flat_mode(&d).unwrap();
            assert!(!flat.algebraics.contains(v) && !mode.states.contains(v));
        }
        // The mode's code and the slip, from states chosen freely.
        let x: Vec<f64> = (0..mode.n_states()).map(|k| 1.0 + k as f64).collect();
        let values = mode_values(&sys, &d, 0.0, &x);
        let value = |name: &str| values[model.var_id(name).unwrap().index()];
        assert_eq!(value("clutch.mode"), f64::from(locked));
        assert_eq!(value("probe.slip"), value("wheel.w") - value("motor.w"));
    }
    let mut m = drive(false);
    let err = m
        .add("probe", Observer { misuse: true })
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("'probe.slip' is observed") && err.contains("cannot appear in an equation"),
        "{err}"
    );
}

/// `a + b + c = 1`, `a + b + c = 3` and `a − b + c = 0`: three equations in three unknowns
/// (none an alias of another variable) of which the first two contradict each other.
struct Contradiction;

impl clutchwork_core::Component for Contradiction {
    fn type_name(&self) -> &'static str {
        "Contradiction"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let b = s.var("b", "1")?;
        let c = s.var("c", "1")?;
        s.eq(&a + &b + &c, 1.0)?;
        s.eq(&a + &b + &c, 3.0)?;
        s.eq(&a - &b + &c, 0.0)?;
        Ok(())
    }
}

/// A linear block of several unknowns, singular: rejected as linearly dependent, naming its
/// unknowns and its component.
#[test]
fn a_singular_block_of_three_unknowns_is_rejected_as_dependent() {
    let mut m = Model::new("three");
    m.add("x", Contradiction).unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    let ModelError::SingularLoop {
        unknowns, parts, ..
    } = &e
    else {
        panic!("expected a singular loop, got {text}");
    };
    assert_eq!(unknowns, &["x.a", "x.b", "x.c"], "{text}");
    assert_eq!(parts, &["x"], "{text}");
    assert!(
        text.contains("its equations are linearly dependent at these parameter values"),
        "{text}"
    );
}

/// Two holds on one shaft (two held bearings, stuck) state its speed's constraint twice, and
/// how much each holds is undetermined: the one whose constraint comes out `0 = 0` through
/// the other's holds nothing (here b: its equation is `b.tau = −shaft.flange_b.tau = 0`),
/// the other all of the drive's torque, and the mode compiles. (A hold that says nothing by
/// its own connections, a clutch connected to itself, stays an error: algebraic_loops.rs.)
#[test]
fn a_second_hold_on_one_shaft_holds_nothing() {
    let mut m = Model::new("two holds");
    m.add("shaft", Inertia { j: 1.0, w0: 0.0 }).unwrap();
    m.add("drive", Torque { tau: 3.0 }).unwrap();
    m.add("a", HeldBearing).unwrap();
    m.add("b", HeldBearing).unwrap();
    m.connect("drive.flange", "shaft.flange_a").unwrap();
    m.connect("a.flange", "shaft.flange_a").unwrap();
    m.connect("b.flange", "shaft.flange_b").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let d = sys.initial_discretes(0.0);
    sys.mode(&d).unwrap_or_else(|e| panic!("{e}"));
    insta::assert_snapshot!("second_hold", sys.dump_mode(&d).unwrap());
}

/// A component that forgets an equation: two flanges, each with its own speed, and only the
/// torque balance `flange_a.tau + flange_b.tau = 0` (no kinematic relation).
struct Forgetful;

impl clutchwork_core::Component for Forgetful {
    fn type_name(&self) -> &'static str {
        "Forgetful"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        s.eq(a.tau() + b.tau(), 0.0)
    }
}

fn hints(e: &ModelError) -> &[String] {
    match e {
        ModelError::UnderDetermined { hints, .. } => hints,
        other => panic!("expected an under-determined model, got {other}"),
    }
}

/// Under-determined without a redundant equation (a speed nothing determines): the hint names
/// the free part's open connector, not its connected one, nor another component's open
/// connector, and no connection as a self-connection.
#[test]
fn a_speed_nothing_determines_names_only_its_open_connector() {
    let mut m = Model::new("forgetful");
    m.add("c", Forgetful).unwrap();
    m.add("wheel", Inertia { j: 1.0, w0: 0.0 }).unwrap();
    // The wheel's flange_b is open too, but the wheel is determined.
    m.connect("c.flange_a", "wheel.flange_a").unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    assert!(
        text.contains("no equation determines c.flange_b.w; components involved: c"),
        "{text}"
    );
    assert_eq!(hints(&e), ["nothing is connected to c.flange_b"], "{text}");
}

/// A node that holds both flanges of one inertia, which share its speed, equates that speed
/// with the node's once, whichever component was added first: how the node's torque splits
/// between the two flanges is what nothing determines, beside the fault elsewhere, and no
/// connection's `0 = 0` is said to repeat the others.
#[test]
fn both_flanges_of_an_inertia_on_one_node_equate_its_speed_once() {
    for wheel_first in [false, true] {
        let mut m = Model::new("forgetful");
        if wheel_first {
            m.add("wheel", Inertia { j: 1.0, w0: 0.0 }).unwrap();
        }
        m.add("c", Forgetful).unwrap();
        if !wheel_first {
            m.add("wheel", Inertia { j: 1.0, w0: 0.0 }).unwrap();
        }
        m.connect("c.flange_a", "wheel.flange_a").unwrap();
        m.connect("c.flange_a", "wheel.flange_b").unwrap();
        let e = expect_err(m);
        let text = e.to_string();
        let ModelError::UnderDetermined {
            unknowns,
            components,
            ..
        } = &e
        else {
            panic!("{text}")
        };
        let mut unknowns = unknowns.clone();
        unknowns.sort();
        assert_eq!(unknowns[0], "c.flange_b.w", "{text}");
        assert!(
            ["wheel.flange_a.tau", "wheel.flange_b.tau"].contains(&unknowns[1].as_str()),
            "{text}"
        );
        assert_eq!(unknowns.len(), 2, "{text}");
        let mut components = components.clone();
        components.sort();
        assert_eq!(components, ["c", "wheel"], "{text}");
        assert_eq!(hints(&e), ["nothing is connected to c.flange_b"], "{text}");
    }
}

/// The same speed prescribed twice: under-determined (the second constraint says `0 = 0`),
/// and the hint names the two components that state it.
#[test]
fn a_speed_prescribed_twice_names_both_prescribers() {
    let mut m = Model::new("two_equal_speeds");
    for name in ["speed1", "speed2"] {
        m.add(
            name,
            Speed {
                w0: 1.0,
                slope: 0.0,
            },
        )
        .unwrap();
    }
    m.add("inertia", Inertia { j: 1.0, w0: 1.0 }).unwrap();
    m.connect("speed1.flange", "inertia.flange_a").unwrap();
    m.connect("speed2.flange", "inertia.flange_b").unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    let hints = hints(&e);
    assert_eq!(hints.len(), 1, "{text}");
    assert!(
        hints[0].ends_with(
            "says nothing: speed1 and speed2 state the same constraint twice: keep one, \
             or put something compliant between them"
        ),
        "{text}"
    );
}

/// Two ramps of speed on one inertia (constraints that time enters, so neither becomes an
/// alias): over-determined, and the error quotes both ramps' equations, not only the one the
/// matching left over.
#[test]
fn two_speed_ramps_on_one_inertia_quote_both_constraints() {
    let mut m = Model::new("two_ramps");
    m.add(
        "speed1",
        Speed {
            w0: 1.0,
            slope: 1.0,
        },
    )
    .unwrap();
    m.add(
        "speed2",
        Speed {
            w0: 1.0,
            slope: 2.0,
        },
    )
    .unwrap();
    m.add("inertia", Inertia { j: 1.0, w0: 1.0 }).unwrap();
    m.connect("speed1.flange", "inertia.flange_a").unwrap();
    m.connect("speed2.flange", "inertia.flange_b").unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    let ModelError::OverDetermined {
        equations,
        components,
        ..
    } = &e
    else {
        panic!("expected an over-determined model, got {text}");
    };
    // The components (which a model file's error is located at), each once.
    assert_eq!(components, &["speed1", "speed2"], "{text}");
    let quoted: Vec<(&str, &str)> = equations
        .iter()
        .map(|q| (q.origin.as_str(), q.text.as_str()))
        .collect();
    assert_eq!(
        quoted,
        [
            (
                "speed1 + connection at speed1.flange",
                "0 = der(inertia.w) - 1"
            ),
            (
                "speed2 + connection at speed2.flange",
                "0 = der(inertia.w) - 2"
            ),
        ],
        "{text}"
    );
}

/// Linear relations of every shape alias elimination reads, with parameters `k = 2`,
/// `d = 4`: a variable twice in a sum (`x + x = 6`), a negated difference with a constant
/// (`y = −(x − 1)`), a negated variable on the left, which the expression keeps as a
/// negation (`−g = x`), a quotient by a parameter (`z/d = y`), a product with one (`k·u = z`),
/// a sum in which a variable cancels (`(v + w) − w = 5`, so `v = 5`) and a quotient by a
/// variable (`p/v = 2`, not affine in `p` and `v` together), and a chain of aliases with
/// offsets (`q = r2 + 1`, `r2 = t + 2`, so `q = t + 3`).
struct Relations;

impl clutchwork_core::Component for Relations {
    fn type_name(&self) -> &'static str {
        "Relations"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        use clutchwork_core::model::Check;
        let k = s.param("k", 2.0, "1", Check::Finite)?;
        let d = s.param("d", 4.0, "1", Check::Finite)?;
        let [x, y, z, u, v, w, p] = ["x", "y", "z", "u", "v", "w", "p"].map(|n| s.var(n, "1"));
        let (x, y, z, u, v, w, p) = (x?, y?, z?, u?, v?, w?, p?);
        s.eq(&x + &x, 6.0)?;
        s.eq(&y, -(&x - 1.0))?;
        let g = s.var("g", "1")?;
        s.eq(-&g, &x)?;
        s.eq(&z / &d, &y)?;
        s.eq(&k * &u, &z)?;
        s.eq((&v + &w) - &w, 5.0)?;
        s.eq(&w, 1.0 - &p)?;
        s.eq(&p / &v, 2.0)?;
        // A chain of aliases with offsets, q → r2 → t: q = r2 + 1, r2 = t + 2, t/v = 1.
        let [t, r2, q] = ["t", "r2", "q"].map(|n| s.var(n, "1"));
        let (t, r2, q) = (t?, r2?, q?);
        s.eq(&q, &r2 + 1.0)?;
        s.eq(&r2, &t + 2.0)?;
        s.eq(&t / &v, 1.0)
    }
}

/// What `clutchwork check --equations` prints for those relations: every affine one an
/// alias, with its value and the equations it came from; the quotient by a variable left an
/// equation. And the values: x = 3, y = −2, g = −3, z = d·y = −8, u = z/k = −4, v = 5, p = 10,
/// w = −9, t = 5, r2 = 7, q = 8.
#[test]
fn linear_relations_become_aliases_with_their_values() {
    let mut m = Model::new("relations");
    m.add("r", Relations).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let d = sys.initial_discretes(0.0);
    let mode = sys.mode(&d).unwrap_or_else(|e| panic!("{e}"));
    let model = sys.model();
    insta::assert_snapshot!("relations", sys.dump_mode(&d).unwrap());
    assert_eq!(mode.n_states(), 0);
    let out = mode_values(&sys, &d, 0.0, &[]);
    for (name, expected) in [
        ("r.x", 3.0),
        ("r.y", -2.0),
        ("r.g", -3.0),
        ("r.z", -8.0),
        ("r.u", -4.0),
        ("r.v", 5.0),
        ("r.p", 10.0),
        ("r.w", -9.0),
        ("r.t", 5.0),
        ("r.r2", 7.0),
        ("r.q", 8.0),
    ] {
        let got = out[model.var_id(name).unwrap().index()];
        assert!(
            (got - expected).abs() <= 1e-12,
            "{name} = {got}, not {expected}"
        );
    }
}

/// A slip gauge of two stages, `flange_a` to `mid` and `mid` to `flange_b`, that adds the
/// stages' slips with the middle speed moved to both sides,
/// `slip + mid.w = flange_a.w + (mid.w − flange_b.w)`, where it cancels between the sum's
/// other terms. Its flanges only measure (no torque).
struct TwoStageGauge;

impl clutchwork_core::Component for TwoStageGauge {
    fn type_name(&self) -> &'static str {
        "TwoStageGauge"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let [a, mid, b] = ["flange_a", "mid", "flange_b"].map(|n| s.flange(n));
        let (a, mid, b) = (a?, mid?, b?);
        for f in [&a, &mid, &b] {
            s.eq(f.tau(), 0.0)?;
        }
        let slip = s.var("slip", "rad/s")?;
        s.eq(&slip + mid.w(), a.w() + (mid.w() - b.w()))
    }
}

/// The gauge across one rotor, its middle on an idler: its slip is the alias `0`, from its
/// own equation and the connections that put both ends on the rotor (an alias only once
/// those were found), not from the middle's connection: the middle speed cancelled.
#[test]
fn a_cancelled_variable_lends_its_alias_no_origins() {
    let mut m = Model::new("gauged");
    m.add("drive", Torque { tau: 2.0 }).unwrap();
    m.add("rotor", Inertia { j: 1.0, w0: 0.0 }).unwrap();
    m.add("gauge", TwoStageGauge).unwrap();
    m.add("idler", Inertia { j: 3.0, w0: 5.0 }).unwrap();
    m.connect("drive.flange", "rotor.flange_a").unwrap();
    m.connect("rotor.flange_b", "gauge.flange_a").unwrap();
    m.connect("gauge.flange_b", "rotor.flange_a").unwrap();
    m.connect("gauge.mid", "idler.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let d = sys.initial_discretes(0.0);
    let dump = sys.dump_mode(&d).unwrap();
    let slip: Vec<&str> = dump
        .lines()
        .filter(|l| l.trim_start().starts_with("gauge.slip ="))
        .collect();
    assert_eq!(
        slip,
        ["  gauge.slip = 0    [gauge; connection at drive.flange; connection at rotor.flange_b]"],
        "{dump}"
    );
}

/// `x² = 4` on one of two variables tied by `a = b`, declared in the order given, each with
/// an initial value, a guess or no start. The tie's root is the one whose start counts
/// most (an initial value, then a guess): the iteration begins at its start and finds the
/// root on that side, and a guess never conflicts with the initial value it is tied to.
struct TiedRoots {
    a: Start,
    b: Start,
}

#[derive(Clone, Copy, Debug)]
enum Start {
    Initial(f64),
    Guess(f64),
    None,
}

impl clutchwork_core::Component for TiedRoots {
    fn type_name(&self) -> &'static str {
        "TiedRoots"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let (a, b) = (s.var("a", "1")?, s.var("b", "1")?);
        for (v, start) in [(&a, self.a), (&b, self.b)] {
            match start {
                Start::Initial(x) => s.set_start(v, x)?,
                Start::Guess(x) => s.set_guess(v, x)?,
                Start::None => {}
            }
        }
        s.eq(&a, &b)?;
        s.eq(&b * &b, 4.0)
    }
}

/// The root each pair of starts leads to, in both orders: an initial value of −1.5 beside a
/// guess of 3 finds −2 (the guess gives way); a guess of −3 beside no start finds −2 (from
/// no start, 0, the iteration could not begin: the derivative `2·b` is zero there).
#[test]
fn a_tie_keeps_the_start_that_counts_most() {
    for (first, second) in [
        (Start::Initial(-1.5), Start::Guess(3.0)),
        (Start::Guess(-3.0), Start::None),
    ] {
        for (a, b) in [(first, second), (second, first)] {
            let mut m = Model::new("tied");
            m.add("r", TiedRoots { a, b }).unwrap();
            let sys = HybridSystem::new(m).unwrap();
            let start = sys
                .start_values(&sys.model().param_values())
                .unwrap_or_else(|e| panic!("{a:?}, {b:?}: {e}"));
            let d = sys.initial_discretes(0.0);
            let mode = sys.mode(&d).unwrap();
            let x: Vec<f64> = mode.states.iter().map(|v| start[v.index()]).collect();
            let values = mode_values(&sys, &d, 0.0, &x);
            for name in ["r.a", "r.b"] {
                let got = values[sys.model().var_id(name).unwrap().index()];
                assert!((got + 2.0).abs() < 1e-12, "{a:?}, {b:?}: {name} = {got}");
            }
        }
    }
}

/// A sum of more terms than a linear form keeps without an index (16): seventeen variables
/// `a_k = k·(1 + t)` (equations, not aliases: their offsets read time), then `b` twice, which
/// the form meets after it indexed its terms: `a_1 + … + a_17 + b + b = 0`. And an alias
/// whose two coefficients are neither ±1, `2·e = 3·f + 6`, with `f = 2·(1 + t)`.
struct LongSum;

impl clutchwork_core::Component for LongSum {
    fn type_name(&self) -> &'static str {
        "LongSum"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let mut sum = clutchwork_core::Expr::zero();
        for k in 1..=17 {
            let a = s.var(&format!("a{k}"), "1")?;
            s.eq(&a, k as f64 * (1.0 + clutchwork_core::Expr::time()))?;
            sum = sum + a;
        }
        let b = s.var("b", "1")?;
        s.eq(sum + &b + &b, 0.0)?;
        let (e, f) = (s.var("e", "1")?, s.var("f", "1")?);
        s.eq(2.0 * &e, 3.0 * &f + 6.0)?;
        s.eq(&f, 2.0 * (1.0 + clutchwork_core::Expr::time()))
    }
}

/// The repeated `b` of a long sum adds up to `2·b`: `b = −(1 + … + 17)·(1 + t)/2`; and
/// `e = (3·f + 6)/2 = 3·(1 + t) + 3` whichever of `e` and `f` the alias keeps.
#[test]
fn long_sums_and_scaled_aliases_keep_their_coefficients() {
    let mut m = Model::new("long");
    m.add("s", LongSum).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let d = sys.initial_discretes(0.0);
    let id = |name: &str| sys.model().var_id(name).unwrap().index();
    for t in [0.0, 1.0] {
        let values = mode_values(&sys, &d, t, &[]);
        for (name, want) in [
            ("s.b", -153.0 * (1.0 + t) / 2.0),
            ("s.e", 3.0 * (1.0 + t) + 3.0),
            ("s.f", 2.0 * (1.0 + t)),
        ] {
            let got = values[id(name)];
            assert!(
                (got - want).abs() <= 1e-12,
                "{name}({t}) = {got}, not {want}"
            );
        }
    }
}

/// Three shafts joined at one node, driven by 6 N·m: the node's torque balance, three
/// unknown torques, stays an equation, printed as the sum it is; the shafts turn as one,
/// `der(w) = 6/(1 + 2 + 3) = 1`, and each takes `J·der(w)` from the node.
#[test]
fn a_junction_of_three_shafts_keeps_its_torque_balance() {
    let mut m = Model::new("junction");
    m.add("drive", Torque { tau: 6.0 }).unwrap();
    m.add("a", Inertia { j: 1.0, w0: 0.0 }).unwrap();
    m.add("b", Inertia { j: 2.0, w0: 0.0 }).unwrap();
    m.add("c", Inertia { j: 3.0, w0: 0.0 }).unwrap();
    m.connect("drive.flange", "a.flange_a").unwrap();
    m.connect("a.flange_b", "b.flange_a").unwrap();
    m.connect("a.flange_b", "c.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let d = sys.initial_discretes(0.0);
    let mode = sys.mode(&d).unwrap_or_else(|e| panic!("{e}"));
    let model = sys.model();
    insta::assert_snapshot!("junction", sys.dump_mode(&d).unwrap());
    assert_eq!(mode.n_states(), 1);
    let n = model.vars().len();
    let out = mode_values(&sys, &d, 0.0, &[0.5]);
    assert!((out[n] - 1.0).abs() < 1e-12, "der(w) = {}", out[n]);
    for (name, tau) in [("b.flange_a.tau", 2.0), ("c.flange_a.tau", 3.0)] {
        let got = out[model.var_id(name).unwrap().index()];
        assert!((got - tau).abs() < 1e-12, "{name} = {got}");
    }
}

/// A grounded circuit beside a mechanical part that leaves a speed free: the fault is the
/// speed, not a missing ground, and the hint names the part's open connector.
#[test]
fn a_free_speed_beside_a_grounded_circuit_does_not_ask_for_a_ground() {
    let mut m = Model::new("circuit_and_part");
    m.add("source", VoltageSource { v: 1.0 }).unwrap();
    m.add("r", Resistor { r: 2.0 }).unwrap();
    m.add("g", Ground).unwrap();
    m.connect("source.p", "r.p").unwrap();
    m.connect("source.n", "r.n").unwrap();
    m.connect("source.n", "g.p").unwrap();
    m.add("c", Forgetful).unwrap();
    m.add("wheel", Inertia { j: 1.0, w0: 0.0 }).unwrap();
    m.connect("c.flange_a", "wheel.flange_a").unwrap();
    let e = expect_err(m);
    let text = e.to_string();
    assert!(!text.contains("Ground"), "{text}");
    assert_eq!(hints(&e), ["nothing is connected to c.flange_b"], "{text}");
}

/// `a + b + c = 6` in every mode, and in mode `low` `b = 1`, `c = 2`, in mode `high`
/// `b = c`, `c = 4`: three variables, so no alias on its own, stated before the mode's
/// equations that make it one.
struct Lever;

impl clutchwork_core::Component for Lever {
    fn type_name(&self) -> &'static str {
        "Lever"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let [a, b, c] = ["a", "b", "c"].map(|n| s.var(n, "1"));
        let (a, b, c) = (a?, b?, c?);
        let mode = s.modes("mode", &["low", "high"], 0)?;
        s.eq(&a + &b + &c, 6.0)?;
        s.eq_in(mode.is(&[0]), &b, 1.0)?;
        s.eq_in(mode.is(&[0]), &c, 2.0)?;
        s.eq_in(mode.is(&[1]), &b, &c)?;
        s.eq_in(mode.is(&[1]), &c, 4.0)
    }
}

/// An equation of every mode that was no alias by itself becomes one in a mode whose own
/// aliases leave two of its variables one (the equations retried after a mode's links).
#[test]
fn a_mode_s_aliases_make_an_every_mode_equation_one() {
    let mut m = Model::new("lever");
    m.add("lever", Lever).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let model = sys.model();
    for (mode, a) in [(0, 3.0), (1, -2.0)] {
        let d = [mode];
        let flat = sys.flat_mode(&d).unwrap();
        assert!(flat.equations.is_empty(), "{}", sys.dump_mode(&d).unwrap());
        assert_eq!(
            names(
                model,
                &flat.aliases.iter().map(|a| a.var).collect::<Vec<_>>()
            ),
            ["lever.a", "lever.b", "lever.c"]
        );
        let got = mode_values(&sys, &d, 0.0, &[])[model.var_id("lever.a").unwrap().index()];
        assert_eq!(got, a, "mode {mode}");
    }
}
