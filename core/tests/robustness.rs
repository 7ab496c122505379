//! No panic on any user input: random wirings of random components with random (also
//! invalid) parameters either build and analyse, or fail with a typed error.

mod common;

use clutchwork_core::{HybridSystem, Model, ModelError};
use common::*;

/// Adds a random component with a random (possibly invalid) parameter value.
fn add_random(m: &mut Model, name: &str, rng: &mut Rng) -> Result<(), ModelError> {
    let value = match (rng.next_f64() * 6.0) as usize {
        0 => f64::NAN,
        1 => -1.0,
        2 => 0.0,
        3 => f64::INFINITY,
        _ => rng.range(0.1, 10.0),
    };
    let w0 = rng.range(-5.0, 5.0);
    let flag = rng.next_f64() < 0.5;
    match (rng.next_f64() * 9.0) as usize {
        0 => m.add(name, Inertia { j: value, w0 }),
        1 => m.add(
            name,
            Clutch {
                t_lock: w0.abs(),
                initially_locked: flag,
            },
        ),
        2 => m.add(name, StuckBrake),
        3 => m.add(
            name,
            Speed {
                w0: value,
                slope: 1.0,
            },
        ),
        4 => m.add(name, Ground),
        5 => m.add(name, Resistor { r: value }),
        6 => m.add(name, Inductor { l: value }),
        7 => m.add(name, VoltageSource { v: value }),
        _ => m.add(name, Emf { k: value }),
    }
    .map(|_| ())
}

const CONNECTORS: [&str; 8] = [
    "flange_a", "flange_b", "flange", "p", "n", "pin", "x", "flange_c",
];

#[test]
fn random_models_never_panic() {
    let mut rng = Rng(0xdead_beef_cafe_f00d);
    let mut outcomes = [0usize; 3];
    for _ in 0..300 {
        let mut m = Model::new("random");
        let n = 1 + (rng.next_f64() * 6.0) as usize;
        let mut names = Vec::new();
        for k in 0..n {
            let name = if rng.next_f64() < 0.05 {
                "bad name".to_string()
            } else {
                format!("c{k}")
            };
            if add_random(&mut m, &name, &mut rng).is_ok() {
                names.push(name);
            }
        }
        for _ in 0..(rng.next_f64() * 8.0) as usize {
            let pick = |rng: &mut Rng| {
                let c = &names[(rng.next_f64() * names.len() as f64) as usize % names.len().max(1)];
                format!("{c}.{}", CONNECTORS[(rng.next_f64() * 8.0) as usize % 8])
            };
            if names.is_empty() {
                break;
            }
            let (a, b) = (pick(&mut rng), pick(&mut rng));
            let _ = m.connect(&a, &b);
        }
        let Ok(sys) = HybridSystem::new(m) else {
            outcomes[0] += 1;
            continue;
        };
        let d = sys.initial_discretes(0.0);
        match sys.mode(&d) {
            Err(e) => {
                assert!(!e.to_string().is_empty());
                outcomes[1] += 1;
            }
            Ok(_) => {
                let p = sys.model().param_values();
                if let Ok(mut values) = sys.start_values(&p) {
                    let _ = sys.impulse(0.0, &p, &d, &mut values);
                }
                outcomes[2] += 1;
            }
        }
    }
    // The generator reaches both outcomes of the analysis, so errors and successes are
    // exercised (connection-set errors need signal components, which this palette lacks).
    assert!(outcomes[1] > 0 && outcomes[2] > 0, "{outcomes:?}");
}

/// Sets the start value of a variable it did not declare.
struct Meddler;

impl clutchwork_core::Component for Meddler {
    fn type_name(&self) -> &'static str {
        "Meddler"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        s.set_start(&clutchwork_core::Expr::var(clutchwork_core::VarId(0)), 1.0)
    }
}

#[test]
fn calls_with_out_of_range_arguments_are_errors() {
    use clutchwork_core::compile::tape::{EvalError, InputLayout, Tape, TapeArgs};
    use clutchwork_core::inspect::eval;
    use clutchwork_core::{Expr, ParamId, VarId};

    let sys = HybridSystem::new(drive(false)).unwrap();
    let p = sys.model().param_values();
    // Discrete vectors of the wrong length or with a mode that does not exist.
    assert!(matches!(sys.mode(&[]), Err(ModelError::InvalidMode { .. })));
    let e = sys.mode(&[7, 0]).unwrap_err().to_string();
    assert!(e.contains("clutch") && e.contains("no mode 7"), "{e}");
    let mut values = sys.start_values(&p).unwrap();
    let pre = values.clone();
    assert!(sys.impulse(0.0, &p, &[0, 0, 0], &mut values).is_err());
    assert!(sys.reinit(99, 0.0, &p, &[0], &pre, &mut values).is_err());
    assert!(matches!(
        sys.model().check_param(ParamId(999), 1.0),
        Err(ModelError::UnknownParameter { .. })
    ));
    // Programs given too few values.
    let x = Expr::var(VarId(3)) + Expr::param(ParamId(2));
    let layout = InputLayout::from_vars(&[VarId(0), VarId(1), VarId(2), VarId(3)]);
    let tape = Tape::compile(std::slice::from_ref(&x), &layout, "test").unwrap();
    let short = TapeArgs {
        t: 0.0,
        x: &[1.0, 2.0],
        dx: &[],
        p: &[1.0, 2.0, 3.0],
        d: &[],
    };
    let err = tape.eval(&short, &mut tape.workspace()).unwrap_err();
    assert!(
        matches!(
            err,
            EvalError::ShortInput {
                needed: 4,
                given: 2,
                ..
            }
        ),
        "{err}"
    );
    assert!(eval(&x, &layout, &short).is_err());
    let other = Tape::compile(&[x.clone() * 2.0], &layout, "other").unwrap();
    let full = TapeArgs {
        x: &[1.0, 2.0, 3.0, 4.0],
        ..short
    };
    assert!(matches!(
        tape.eval(&full, &mut other.workspace()),
        Err(EvalError::ForeignWorkspace { .. })
    ));
    // A component reaching for another's variable.
    let mut m = drive(false);
    let e = m.add("meddler", Meddler).unwrap_err().to_string();
    assert!(e.contains("meddler") && e.contains("start"), "{e}");
}
