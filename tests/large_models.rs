//! Models of 20,000 components build, compile and run on a thread with a 256 KiB stack: no
//! walk over a model's structure or its expressions recurses as deep as the model is large
//! (issue 13: 20,000 unconnected inertias, or a 20,000-inertia spring chain, overflowed the
//! main thread's 8 MiB stack in the tape compiler).

use std::path::Path;

use clutchwork::components::rotational::{
    Damper, Inertia, QuadraticSpeedDependentTorque, SpeedSensor, SpeedSource, Spring,
};
use clutchwork::modeling::compile::tape::TapeArgs;
use clutchwork::modeling::{HybridSystem, Model};
use clutchwork::solvers::{simulate, OutputGrid, SimOptions, SimResult};

const N: usize = 20_000;

/// Runs `f` on a thread with a 256 KiB stack (an overflow aborts the test binary).
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(f)
        .expect("a thread")
        .join()
        .expect("no panic")
}

/// Builds `model` and runs it for 1 ms, recording `record`.
fn run(model: Model, record: Vec<String>) -> SimResult {
    let sys = HybridSystem::new(model).expect("the model builds");
    let mut options = SimOptions::until(1e-3);
    options.output = OutputGrid::EventsOnly;
    options.record = record;
    simulate(&sys, &options).expect("the model runs")
}

#[test]
fn twenty_thousand_unconnected_inertias_keep_their_speeds() {
    let r = on_small_stack(|| {
        let mut m = Model::new("loose");
        for k in 0..N {
            m.add(&format!("j{k}"), Inertia::spinning(1.0, k as f64))
                .unwrap();
        }
        run(m, vec!["j0.w".into(), format!("j{}.w", N - 1)])
    });
    assert_eq!(r.column("j0.w").unwrap().last(), Some(&0.0));
    let last = r.column(&format!("j{}.w", N - 1)).unwrap();
    assert_eq!(last.last(), Some(&((N - 1) as f64)));
}

#[test]
fn a_twenty_thousand_inertia_spring_chain_conserves_its_momentum() {
    let r = on_small_stack(|| {
        let mut m = Model::new("chain");
        for k in 0..N {
            let w0 = if k == 0 { 1.0 } else { 0.0 };
            m.add(&format!("j{k}"), Inertia::spinning(1.0, w0)).unwrap();
        }
        for k in 1..N {
            m.add(&format!("s{k}"), Spring::default()).unwrap();
            m.connect(&format!("j{}.flange_b", k - 1), &format!("s{k}.flange_a"))
                .unwrap();
            m.connect(&format!("s{k}.flange_b"), &format!("j{k}.flange_a"))
                .unwrap();
        }
        run(m, Vec::new())
    });
    // Unit inertias and no external torque: the speeds sum to the first one's 1 rad/s, and
    // within 1 ms the stiff springs have passed some of it on.
    let speeds: Vec<f64> = r
        .variables
        .iter()
        .zip(&r.columns)
        .filter(|(name, _)| name.starts_with('j') && name.ends_with(".w"))
        .map(|(_, column)| *column.last().unwrap())
        .collect();
    assert_eq!(speeds.len(), N);
    let total: f64 = speeds.iter().sum();
    assert!((total - 1.0).abs() < 1e-9, "momentum {total}");
    let end = |k: usize| *r.column(&format!("j{k}.w")).unwrap().last().unwrap();
    assert!(end(0) < 1.0 && end(1) > 0.0, "{} {}", end(0), end(1));
}

#[test]
fn a_model_file_of_twenty_thousand_inertias_is_checked() {
    let built = on_small_stack(|| {
        let mut text = String::from("[components]\n");
        for k in 0..N {
            text.push_str(&format!("j{k} = {{ type = \"Inertia\", w0 = {k} }}\n"));
        }
        text.push_str("[simulation]\nstop = 0.001\n");
        clutchwork::file::check_text(Path::new("loose.toml"), text)
            .map(|b| b.system.model().vars().len())
            .map_err(|e| e.to_string())
    });
    assert_eq!(built, Ok(5 * N));
}

/// The hub's springs.
const SPOKES: usize = 1_000;

#[test]
fn a_hub_with_a_thousand_springs_sums_their_torques() {
    // One connection set of 1,001 flanges: the hub's torque balance sums 1,000 spring
    // torques, an expression 1,000 deep that is flattened, solved, differentiated (the
    // Jacobian) and compiled; its derivatives are evaluated. (Each column of the Jacobian
    // differentiates the hub's row again, so this costs the square of the hub's springs.)
    let (hub, wheel) = on_small_stack(|| {
        let mut m = Model::new("hub");
        m.add("hub", Inertia::new(1.0)).unwrap();
        for k in 0..SPOKES {
            m.add(&format!("s{k}"), Spring::default()).unwrap();
            m.add(&format!("j{k}"), Inertia::new(1.0)).unwrap();
            m.connect("hub.flange_b", &format!("s{k}.flange_a"))
                .unwrap();
            m.connect(&format!("s{k}.flange_b"), &format!("j{k}.flange_a"))
                .unwrap();
        }
        let sys = HybridSystem::new(m).expect("the model builds");
        let d = sys.initial_discretes(0.0);
        let mode = sys.mode(&d).expect("its mode compiles");
        let model = sys.model();
        // Every spring stretched by 1 mrad.
        let x: Vec<f64> = mode
            .states
            .iter()
            .map(|v| {
                let stretched = model.vars()[v.index()].path.ends_with(".phi_rel");
                if stretched {
                    1e-3
                } else {
                    0.0
                }
            })
            .collect();
        let p = model.param_values();
        let mut der = vec![0.0; x.len()];
        let mut ws = mode.rhs.workspace();
        let args = TapeArgs {
            t: 0.0,
            x: &x,
            dx: &[],
            p: &p,
            d: &d,
        };
        mode.rhs.eval_into(&args, &mut ws, &mut der).unwrap();
        let of = |path: &str| {
            let v = model.var_id(path).unwrap();
            der[mode.states.iter().position(|s| *s == v).unwrap()]
        };
        (of("hub.w"), of("j7.w"))
    });
    // Each spring pulls the hub forward and its wheel back with c·1 mrad = 100 N·m.
    assert_eq!(wheel, -100.0);
    assert!((hub - 100.0 * SPOKES as f64).abs() < 1e-9, "{hub}");
}

/// Stages of a massless shaft between a damper and a fan (`d·(w_in − w) = w²`, a nonlinear
/// loop), each driven at the speed of the fan before it.
const STAGES: usize = 500;

#[test]
fn five_hundred_nonlinear_loops_in_a_row_are_solved() {
    let r = on_small_stack(|| {
        let mut m = Model::new("fans");
        m.add(
            "speed",
            clutchwork::components::signals::Constant { k: 8.0 },
        )
        .unwrap();
        for k in 0..STAGES {
            m.add(&format!("drive{k}"), SpeedSource).unwrap();
            m.add(
                &format!("coupling{k}"),
                Damper {
                    d: 2.0,
                    use_heat_port: false,
                },
            )
            .unwrap();
            m.add(
                &format!("fan{k}"),
                QuadraticSpeedDependentTorque {
                    tau_nominal: -1.0,
                    w_nominal: 1.0,
                    same_direction: true,
                },
            )
            .unwrap();
            m.add(&format!("sensor{k}"), SpeedSensor).unwrap();
            let input = if k == 0 {
                "speed.y".to_string()
            } else {
                format!("sensor{}.w", k - 1)
            };
            m.connect(&input, &format!("drive{k}.w_ref")).unwrap();
            m.connect(
                &format!("drive{k}.flange"),
                &format!("coupling{k}.flange_a"),
            )
            .unwrap();
            m.connect(&format!("coupling{k}.flange_b"), &format!("fan{k}.flange"))
                .unwrap();
            m.connect(&format!("fan{k}.flange"), &format!("sensor{k}.flange"))
                .unwrap();
        }
        run(m, vec![format!("fan{}.flange.w", STAGES - 1)])
    });
    // Each stage's speed is w = √(1 + 2·w_in) − 1 of the one before: from 8 rad/s the
    // speeds fall towards the fixed point 0 (w ≈ w_in − w_in²/2 for small w_in).
    let mut w = 8.0f64;
    for _ in 0..STAGES {
        w = (1.0 + 2.0 * w).sqrt() - 1.0;
    }
    let last = *r
        .column(&format!("fan{}.flange.w", STAGES - 1))
        .unwrap()
        .last()
        .unwrap();
    assert!((last - w).abs() < 1e-9 * w.max(1e-3), "{last} vs {w}");
}
