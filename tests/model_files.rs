//! The paper's vehicle and rig as shipped model files give the models (and the results) of
//! the Rust-built ones; includes build subsystems with hierarchical names; TOML and JSON
//! read alike.

use std::path::Path;

use clutchwork::file::{open, Built, Override};
use clutchwork::modeling::{HybridSystem, Model};
use clutchwork::models::paper::params::{Rig, Vehicle};
use clutchwork::models::paper::run::{options, Bases, Paths, Start};
use clutchwork::models::paper::study::{rig_bases, vehicle_bases};
use clutchwork::models::paper::{rig, vehicle};
use clutchwork::solvers::simulate;

/// `--set` arguments as overrides.
fn overrides(args: &[String]) -> Vec<Override> {
    args.iter()
        .map(|a| Override::from_argument(a).unwrap())
        .collect()
}

fn shipped(name: &str) -> Built {
    let path = format!("models/data/models/{name}");
    open(Path::new(&path), Vec::new()).unwrap_or_else(|e| panic!("{}", e.report()))
}

/// The file's model has the Rust model's parts, parameters and variables; its run options
/// are the paper's; and its run gives the same samples at 100 Hz.
fn same_as(file: &Built, rust: Model, paths: &Paths, bases: &Bases) {
    let fm = file.system.model();
    assert_eq!(fm.name(), rust.name());
    let names = |m: &Model| -> Vec<String> { m.vars().iter().map(|v| v.path.clone()).collect() };
    assert_eq!(
        names(fm),
        names(&rust),
        "the same variables, in the same order"
    );
    assert_eq!(fm.params().len(), rust.params().len());
    for (a, b) in fm.params().iter().zip(rust.params()) {
        assert_eq!(a.path, b.path);
        assert!(
            (a.value - b.value).abs() <= 1e-15 * b.value.abs().max(1.0),
            "{}: {} in the file, {} in Rust",
            a.path,
            a.value,
            b.value
        );
    }
    let paper = options(paths, bases);
    let opts = &file.options;
    assert_eq!(
        (
            opts.start,
            opts.stop,
            opts.rtol,
            opts.atol,
            &opts.output,
            &opts.record
        ),
        (
            paper.start,
            paper.stop,
            paper.rtol,
            paper.atol,
            &paper.output,
            &paper.record
        )
    );
    let a = simulate(&file.system, opts).expect("the file's model runs");
    let b = simulate(
        &HybridSystem::new(rust).expect("the Rust model builds"),
        &paper,
    )
    .expect("the Rust model runs");
    assert_eq!(a.events.len(), b.events.len());
    for (ea, eb) in a.events.iter().zip(&b.events) {
        assert!(
            (ea.time - eb.time).abs() < 1e-12,
            "events at {} and {}",
            ea.time,
            eb.time
        );
    }
    let samples = ((bases.stop / 0.01).round() as usize) + 1;
    for var in &paper.record {
        for k in 0..samples {
            let t = k as f64 * 0.01;
            let (x, y) = (a.value_at(var, t).unwrap(), b.value_at(var, t).unwrap());
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                "{var} at t = {t}: {x} from the file, {y} from Rust"
            );
        }
    }
}

#[test]
fn the_vehicle_files_are_the_paper_vehicle() {
    let p = Vehicle::table1();
    let form = vehicle::Form::Composed;
    for (file, start) in [
        ("vehicle_direct.toml", Start::Direct),
        ("vehicle_clutch.toml", Start::Clutch { idle_rpm: 30.0 }),
    ] {
        let rust = vehicle::build(&p, start, form).unwrap();
        same_as(
            &shipped(file),
            rust,
            &vehicle::paths(form),
            &vehicle_bases(&p),
        );
    }
}

#[test]
fn the_rig_files_are_the_paper_rig() {
    let p = Rig::table2();
    for (file, start) in [
        ("rig_direct.toml", Start::Direct),
        ("rig_clutch.toml", Start::Clutch { idle_rpm: 32.0 }),
    ] {
        let rust = rig::build(&p, start).unwrap();
        same_as(&shipped(file), rust, &rig::paths(), &rig_bases(&p));
    }
}

#[test]
fn an_include_is_a_subsystem_with_hierarchical_names() {
    let built = open(Path::new("tests/data/good/two_axles.toml"), Vec::new())
        .unwrap_or_else(|e| panic!("{}", e.report()));
    let model = built.system.model();
    // The included file's parts under the include's name, its `set` applied.
    let j = |path: &str| model.params()[model.param_id(path).unwrap().index()].value;
    assert_eq!(j("front.motor.J"), 0.5);
    assert_eq!(j("rear.motor.J"), 0.25);
    assert!(model.var_id("rear.wheel.w").is_ok());
    // lockup.toml's own [simulation] is not used here: a warning, once for both includes.
    let warnings: Vec<String> = built.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(
        warnings,
        [
            "tests/data/good/lockup.toml:22:1: this [simulation] is not used where the file is \
          included (by tests/data/good/two_axles.toml): a run follows the [simulation] of the \
          file it starts from"
        ]
    );
    let result = simulate(&built.system, &built.options).unwrap();
    // Each axle locks at 1 s: ω₁ = J_e·ω₀/(J_e + J_v) with ω₀ = π (eq. 12), the two wheels
    // then joined by the exposed shafts through the spring (which starts relaxed).
    let pi = std::f64::consts::PI;
    let front = result.value_at("front.wheel.w", 1.0).unwrap();
    let rear = result.value_at("rear.wheel.w", 1.0).unwrap();
    assert!((front - 0.5 * pi / 90.5).abs() < 1e-9, "{front}");
    assert!((rear - 0.25 * pi / 90.25).abs() < 1e-9, "{rear}");
}

#[test]
fn command_line_overrides_reach_into_includes() {
    let set = |args: &[&str]| {
        let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        overrides(&args)
    };
    let file = Path::new("tests/data/good/two_axles.toml");
    // A key of an included file's component, a parameter of its built part, and a key of
    // this file's own component.
    let built = open(
        file,
        set(&[
            "front.motor.J=0.75",
            "rear.clutch.phi_rel0=0",
            "shaft.c=2e4 N.m/rad",
        ]),
    );
    let e = built.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        e.starts_with("--set rear.clutch.phi_rel0=0: no parameter"),
        "{e}"
    );
    let built = open(
        file,
        set(&[
            "front.motor.J=0.75",
            "rear.motor.w0=1",
            "shaft.c=2e4 N.m/rad",
        ]),
    )
    .unwrap_or_else(|e| panic!("{}", e.report()));
    let model = built.system.model();
    let value = |path: &str| model.params()[model.param_id(path).unwrap().index()].value;
    assert_eq!(value("front.motor.J"), 0.75);
    assert_eq!(
        value("rear.motor.J"),
        0.25,
        "the include's own `set` still applies"
    );
    assert_eq!(value("rear.motor.w0"), 1.0);
    assert_eq!(value("shaft.c"), 2e4);
    let e = open(file, set(&["front.motor.J=2 kg"])).err().unwrap();
    assert_eq!(
        e.to_string(),
        "--set front.motor.J=2 kg: 'J' of Inertia 'motor' is in kg.m2 (a moment of inertia), but '2 kg' is a mass"
    );
    // A parameter of the built model, which has no key to name: the message names the path.
    let vehicle = Path::new("models/data/models/vehicle_clutch.toml");
    let e = open(vehicle, set(&["motor.ra.R=5 kg"])).err().unwrap();
    assert_eq!(
        e.to_string(),
        "--set motor.ra.R=5 kg: parameter 'motor.ra.R' is in Ohm (a resistance), but '5 kg' is a mass"
    );
}

/// The value of parameter `path` of `file` built with the `--set` arguments `set`.
fn param_with(file: &str, set: &[&str], path: &str) -> f64 {
    let args: Vec<String> = set.iter().map(|a| a.to_string()).collect();
    let built =
        open(Path::new(file), overrides(&args)).unwrap_or_else(|e| panic!("{}", e.report()));
    let model = built.system.model();
    model.params()[model.param_id(path).unwrap().index()].value
}

#[test]
fn the_outermost_override_wins() {
    const TWO: &str = "tests/data/good/two_axles.toml";
    const THREE: &str = "tests/data/good/nested.toml";
    // Two levels: two_axles.toml's `set` changes the rear motor's J of lockup.toml (0.5)...
    assert_eq!(param_with(TWO, &[], "rear.motor.J"), 0.25);
    // ...and the command line changes it again.
    assert_eq!(
        param_with(TWO, &["rear.motor.J=100"], "rear.motor.J"),
        100.0
    );
    // Three levels: nested.toml's `set` beats two_axles.toml's, the command line beats both.
    assert_eq!(param_with(THREE, &[], "pair.rear.motor.J"), 0.3);
    assert_eq!(
        param_with(THREE, &["pair.rear.motor.J=0.4"], "pair.rear.motor.J"),
        0.4
    );
    // What an outer level does not change keeps the inner level's value.
    assert_eq!(param_with(THREE, &[], "pair.front.motor.J"), 0.5);
    assert_eq!(param_with(THREE, &[], "pair.front.clutch.capacity"), 200.0);
    assert_eq!(
        param_with(
            THREE,
            &["pair.front.clutch.capacity=100 N.m"],
            "pair.front.clutch.capacity"
        ),
        100.0
    );
    // The run sees it: the heavier rear motor leaves its wheel faster after the lock-up.
    let run = |set: &[&str]| {
        let args: Vec<String> = set.iter().map(|a| a.to_string()).collect();
        let built = open(Path::new(TWO), overrides(&args)).unwrap();
        let r = simulate(&built.system, &built.options).unwrap();
        r.value_at("rear.wheel.w", 1.0).unwrap()
    };
    let pi = std::f64::consts::PI;
    assert!((run(&["rear.motor.J=100"]) - 100.0 * pi / 190.0).abs() < 1e-9);
}

/// The value of parameter `x.<param>` of a file with the one component `x = { <keys> }`.
fn one_component(keys: &str, param: &str) -> Result<f64, String> {
    let text = format!("[components]\nx = {{ {keys} }}\n");
    let loaded = clutchwork::file::read::load_str(Path::new("one.toml"), text, Vec::new())
        .map_err(|e| e.to_string())?;
    let (model, _, _) = clutchwork::file::build::build_model(&loaded).map_err(|e| e.to_string())?;
    Ok(model.params()[model.param_id(&format!("x.{param}")).unwrap().index()].value)
}

#[test]
fn a_percentage_is_a_ratio_not_an_angle() {
    let drag = one_component("type = \"AerodynamicDrag\", cd = \"30 %\"", "cd").unwrap();
    assert!((drag - 0.3).abs() < 1e-15);
    // GradeForce::percent(m, 15) is atan(0.15); a file writes that angle, in rad or deg.
    let grade = one_component("type = \"GradeForce\", grade = \"8.531 deg\"", "grade").unwrap();
    assert!((grade - 0.15f64.atan()).abs() < 1e-5, "{grade}");
    let e = one_component("type = \"GradeForce\", grade = \"15 %\"", "grade").unwrap_err();
    assert!(
        e.ends_with("'grade' of GradeForce 'x' is an angle in rad, but '15 %' is a ratio: a 15 % grade is atan(0.15) = 0.1489 rad; write \"0.1489 rad\" or \"8.531 deg\""),
        "{e}"
    );
}

#[test]
fn an_override_without_a_path_is_an_error() {
    use std::sync::Arc;

    use clutchwork::file::node::{Node, Origin, Source, Span, Value};
    let source = Arc::new(Source {
        origin: Origin::Argument("api".into()),
        text: "2".into(),
    });
    let span = Span {
        source,
        start: 0,
        end: 1,
    };
    for path in [
        vec![],
        vec![String::new()],
        vec!["motor".into(), String::new()],
    ] {
        let o = Override {
            path,
            value: Node {
                value: Value::Integer(2),
                span: span.clone(),
            },
            span: span.clone(),
            may_be_parameter: true,
        };
        let e = open(Path::new("tests/data/good/lockup.toml"), vec![o])
            .err()
            .map(|e| e.to_string());
        assert!(
            e.as_deref().is_some_and(|e| e.starts_with("api: '")
                && e.ends_with("' is not a path: name a component and its key, as 'motor.J'")),
            "{e:?}"
        );
    }
}

/// lockup.toml with an `[initial]` table and more `[simulation]` keys.
fn lockup_with(simulation: &str, initial: &str) -> Built {
    let text = std::fs::read_to_string("tests/data/good/lockup.toml").unwrap();
    let text = text.replace(
        "[simulation]\n",
        &format!("[initial]\n{initial}\n\n[simulation]\n{simulation}\n"),
    );
    clutchwork::file::check_text(Path::new("tests/data/good/lockup_variant.toml"), text)
        .unwrap_or_else(|e| panic!("{}", e.report()))
}

#[test]
fn initial_values_set_the_start_parameter() {
    // The wheel starts at 1 rad/s (its start value is the parameter wheel.w0); the lock-up
    // at 1 s then conserves momentum: ω₁ = (J_e·ω₀ + J_v·1)/(J_e + J_v).
    let built = lockup_with("", "\"wheel.w\" = \"1 rad/s\"");
    let model = built.system.model();
    assert_eq!(
        model.params()[model.param_id("wheel.w0").unwrap().index()].value,
        1.0
    );
    let r = simulate(&built.system, &built.options).unwrap();
    assert_eq!(r.value_at("wheel.w", 0.0), Some(1.0));
    let pi = std::f64::consts::PI;
    let w1 = (0.5 * pi + 90.0) / 90.5;
    assert!((r.value_at("wheel.w", 1.5).unwrap() - w1).abs() < 1e-9);
}

#[test]
fn an_initial_stretch_of_a_spring_is_its_start_not_where_it_relaxes() {
    // A spring's start has its own parameter, phi_rel_start: [initial] sets it and leaves
    // phi_rel0 (it set phi_rel0 once, so the spring started relaxed wherever it was put).
    let text = r#"
name = "stretched"
[components]
wall = { type = "Fixed" }
spring = { type = "Spring", c = "100 N.m/rad", phi_rel0 = 0.1 }
body = { type = "Inertia", J = "1 kg.m2" }
[connections]
"wall.flange" = "spring.flange_a"
"spring.flange_b" = "body.flange_a"
[initial]
"spring.phi_rel" = 0.3
[simulation]
stop = "0.1 s"
"#;
    let built = clutchwork::file::check_text(Path::new("stretched.toml"), text.into())
        .unwrap_or_else(|e| panic!("{}", e.report()));
    let model = built.system.model();
    let value = |path: &str| model.params()[model.param_id(path).unwrap().index()].value;
    assert_eq!(
        (value("spring.phi_rel0"), value("spring.phi_rel_start")),
        (0.1, 0.3)
    );
    let r = simulate(&built.system, &built.options).unwrap();
    assert_eq!(r.value_at("spring.tau", 0.0), Some(100.0 * (0.3 - 0.1)));
}

#[test]
fn simulation_keys_reach_the_run_options() {
    use clutchwork::solvers::{Method, OutputGrid};
    // events_only: the start, each event instant (twice) and the stop.
    let text = std::fs::read_to_string("tests/data/good/lockup.toml").unwrap();
    let text = text.replace("interval = \"10 ms\"\n", "events_only = true\n");
    let built = clutchwork::file::check_text(Path::new("events.toml"), text).unwrap();
    assert_eq!(built.options.output, OutputGrid::EventsOnly);
    let r = simulate(&built.system, &built.options).unwrap();
    assert_eq!(r.time, [0.0, 1.0, 1.0, 2.0]);
    // max_step: no step is longer, so a 2 s run takes at least 200 of 10 ms.
    let built = lockup_with("max_step = \"10 ms\"", "");
    assert_eq!(built.options.max_step, Some(0.01));
    let r = simulate(&built.system, &built.options).unwrap();
    assert!(r.stats.steps >= 200, "{} steps", r.stats.steps);
    let free = simulate(&lockup_with("", "").system, &lockup_with("", "").options).unwrap();
    assert!(
        free.stats.steps < 200,
        "{} steps unlimited",
        free.stats.steps
    );
    // solver: each method gives the lock-up's exact speed, ω₁ = J_e·ω₀/(J_e + J_v).
    let w1 = 0.5 * std::f64::consts::PI / 90.5;
    for (name, method) in [
        ("bdf", Method::Bdf),
        ("esdirk34", Method::Esdirk34),
        ("tr_bdf2", Method::TrBdf2),
    ] {
        let built = lockup_with(&format!("solver = \"{name}\""), "");
        assert_eq!(built.options.method, method);
        let r = simulate(&built.system, &built.options).unwrap();
        assert!(
            (r.value_at("wheel.w", 1.5).unwrap() - w1).abs() < 1e-9,
            "{name}"
        );
    }
}

#[test]
fn json_and_toml_read_alike() {
    let t = open(Path::new("tests/data/good/lockup.toml"), Vec::new()).unwrap();
    let j = open(Path::new("tests/data/good/lockup.json"), Vec::new()).unwrap();
    let values = |b: &Built| -> Vec<(String, f64)> {
        let m = b.system.model();
        m.params()
            .iter()
            .map(|p| (p.path.clone(), p.value))
            .collect()
    };
    assert_eq!(values(&t), values(&j));
    assert_eq!(t.options, j.options);
    let a = simulate(&t.system, &t.options).unwrap();
    let b = simulate(&j.system, &j.options).unwrap();
    assert_eq!(a, b);
}

#[test]
fn the_readme_example_file_builds_and_runs() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let start = readme.find("```toml\n").expect("a TOML example") + 8;
    let end = start + readme[start..].find("```").unwrap();
    let built = clutchwork::file::check_text(Path::new("README.toml"), readme[start..end].into())
        .unwrap_or_else(|e| panic!("{}", e.report()));
    let result = simulate(&built.system, &built.options).unwrap();
    let w = result.value_at("wheel.w", 1.5).unwrap();
    assert!((w - 0.5 * std::f64::consts::PI / 90.5).abs() < 1e-9, "{w}");
}
