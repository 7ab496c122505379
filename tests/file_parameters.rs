//! A model file's `[parameters]`: expressions with units wherever a number is written, set
//! from the command line and by an including file, and swept with everything computed from
//! them following.

use std::path::{Path, PathBuf};
use std::process::Command;

use clutchwork::file::{open, Override};
use clutchwork::models::paper::params::{rpm, Vehicle};
use clutchwork::models::paper::study::vehicle_search;

const VEHICLE_CLUTCH: &str = "models/data/models/vehicle_clutch.toml";
const EV: &str = "models/data/models/ev_geared_slope.toml";

/// A fresh, empty directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("file_parameters")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn param(built: &clutchwork::file::Built, path: &str) -> f64 {
    let model = built.system.model();
    model.params()[model.param_id(path).unwrap().index()].value
}

/// `sweep.csv` of `clutchwork sweep FILE ARGS… --out OUT`, which must succeed.
fn sweep_table(file: &str, args: &[&str], out: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_clutchwork"))
        .args(["sweep", file])
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out.join("sweep.csv")).unwrap()
}

#[test]
fn the_fig7_sweep_of_the_idle_speed_runs_from_the_command_line() {
    // The sweep the README and `help sweep` suggest: the idle speed is a parameter of the
    // file, and the supply voltage K·w_idle and the motor's initial speed follow it, as the
    // Rust study's sweep sets both.
    let dir = scratch("fig7");
    let out = dir.join("out");
    let args = ["--vary", "w_idle=0:60:10rpm", "--metric", "max(motor.la.i)"];
    let text = sweep_table(VEHICLE_CLUTCH, &args, &out);
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0],
        ["\"w_idle (rpm)\"", "\"max(motor.la.i) (A)\"", "\"error\""]
    );
    let grid: Vec<f64> = (0..=6).map(|k| 10.0 * k as f64).collect();
    let study = vehicle_search(&Vehicle::table1(), &grid).unwrap();
    let rated = Vehicle::table1().rated_current;
    assert_eq!(rows.len(), 1 + grid.len());
    for (row, point) in rows[1..].iter().zip(&study.points) {
        // Values in the unit written.
        assert_eq!(row[0].parse::<f64>().unwrap(), point.idle_rpm);
        let ours: f64 = row[1].parse().unwrap();
        let rust = point.metrics.peak_current_pu * rated;
        assert!(
            (ours - rust).abs() <= 1e-6 * rust.abs().max(1.0),
            "w_idle = {} rpm: {ours} A from the file, {rust} A from the study",
            point.idle_rpm
        );
    }
    // The lock-up current rises with the idle speed (Fig. 7a).
    let peaks: Vec<f64> = rows[1..].iter().map(|r| r[1].parse().unwrap()).collect();
    assert!(peaks.windows(2).all(|w| w[1] > w[0]), "{peaks:?}");
}

#[test]
fn a_parameter_set_on_the_command_line_moves_what_is_computed_from_it() {
    let set = Override::from_argument("w_idle=45rpm").unwrap();
    let built =
        open(Path::new(VEHICLE_CLUTCH), vec![set]).unwrap_or_else(|e| panic!("{}", e.report()));
    let p = Vehicle::table1();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(close(param(&built, "motor.rotor.w0"), rpm(45.0)));
    assert!(close(param(&built, "supply.k"), p.k() * rpm(45.0)));
    // A parameter written as an expression of others, set to a bare number: SI.
    let set = Override::from_argument("K=2").unwrap();
    let built = open(Path::new(VEHICLE_CLUTCH), vec![set]).unwrap();
    assert!(close(param(&built, "supply.k"), 2.0 * rpm(30.0)));
    assert!(close(param(&built, "motor.emf.k"), 2.0));
}

#[test]
fn an_including_file_sets_the_parameters_of_the_file_it_includes() {
    let dir = scratch("include");
    std::fs::write(
        dir.join("axle.toml"),
        r#"
[parameters]
J = "0.5 kg.m2"
w = "10 rad/s"
[components]
motor = { type = "Inertia", J = "J" }
[initial]
"motor.w" = "2 * w"
"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("car.toml"),
        r#"
[parameters]
J_front = "1 kg.m2"
t_end = "250 ms"
[include.front]
file = "axle.toml"
set = { J = "2 * J_front" }
[include.rear]
file = "axle.toml"
[simulation]
stop = "2 * t_end"
"#,
    )
    .unwrap();
    let car = dir.join("car.toml");
    let built = open(&car, Vec::new()).unwrap_or_else(|e| panic!("{}", e.report()));
    // `J_front` is the including file's: evaluated there, then set in the included one.
    assert_eq!(param(&built, "front.motor.J"), 2.0);
    assert_eq!(param(&built, "rear.motor.J"), 0.5);
    assert_eq!(param(&built, "front.motor.w0"), 20.0);
    assert_eq!(built.options.stop, 0.5);
    // The command line wins over the including file, and reaches the included one.
    let set = Override::from_argument("front.J=3").unwrap();
    let built = open(&car, vec![set]).unwrap();
    assert_eq!(param(&built, "front.motor.J"), 3.0);
    let set = Override::from_argument("J_front=4kg.m2").unwrap();
    let built = open(&car, vec![set]).unwrap();
    assert_eq!(param(&built, "front.motor.J"), 8.0);
    // A name that is no parameter of the included file is an error at the `set`.
    std::fs::write(
        dir.join("typo.toml"),
        "[include.front]\nfile = \"axle.toml\"\nset = { JJ = 1 }\n",
    )
    .unwrap();
    let e = open(&dir.join("typo.toml"), Vec::new()).err().unwrap();
    assert!(
        e.to_string()
            .contains("'JJ' names no parameter, component or include"),
        "{}",
        e.report()
    );
}

/// A number rounded to `digits` significant digits, for a table that must not depend on the
/// last bits of a run.
fn significant(x: f64, digits: i32) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    format!("{}", (x * scale).round() / scale)
}

#[test]
fn the_geared_ev_on_a_slope_sweeps_a_grid_of_idle_speed_and_mass() {
    // The README's grid: every combination of three idle speeds and three masses.
    let dir = scratch("grid");
    let out = dir.join("out");
    let args = [
        "--vary",
        "w_m=1000:2000:500rpm",
        "--vary",
        "M=1000:1400:200kg",
    ];
    let metrics = ["--metric", "max(motor.la.i)", "--metric", "final(car.v)"];
    let text = sweep_table(EV, &[&args[..], &metrics[..]].concat(), &out);
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    // Each final speed is the steady climb of the closed form (to the 0.5 % the car has not
    // yet settled by 8 s): the motor's voltage K·w_m = K·G·v/r_w + R_a·I with K·I·G/r_w the
    // force against the slope, rolling resistance and drag.
    let (k, g, r_w, r_a) = ((96.0 - 120.0 * 0.04) / rpm(3000.0), 8.0, 0.3, 0.04);
    let theta = 0.05f64.atan();
    for row in &rows[1..] {
        let (w_m, mass): (f64, f64) = (row[0].parse().unwrap(), row[1].parse().unwrap());
        let force = |v: f64| {
            mass * 9.80665 * (theta.sin() + 0.01 * theta.cos()) + 0.5 * 1.2 * 0.3 * 2.2 * v * v
        };
        let excess = |v: f64| k * g * v / r_w + r_a * force(v) * r_w / (g * k) - k * rpm(w_m);
        let (mut lo, mut hi) = (0.0, 50.0);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if excess(mid) > 0.0 {
                hi = mid
            } else {
                lo = mid
            }
        }
        let v: f64 = row[3].parse().unwrap();
        assert!((v - lo).abs() < 5e-3 * lo, "{row:?}: steady {lo} m/s");
    }
    let table: Vec<String> = rows
        .iter()
        .map(|r| {
            r.iter()
                .map(|c| {
                    c.parse::<f64>()
                        .map_or(c.to_string(), |x| significant(x, 4))
                })
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect();
    insta::assert_snapshot!(table.join("\n"));
}

/// The varied values of each run of a sweep (`sweep.csv`'s first `axes` columns).
fn swept_values(args: &[&str], out: &Path, axes: usize) -> Vec<Vec<f64>> {
    let text = sweep_table(EV, &[args, &["--metric", "final(car.v)"]].concat(), out);
    text.lines()
        .skip(1)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert!(cells[axes].parse::<f64>().is_ok(), "a run failed: {l}");
            cells[..axes].iter().map(|c| c.parse().unwrap()).collect()
        })
        .collect()
}

#[test]
fn a_latin_hypercube_draws_each_stratum_of_each_range_once_and_its_seed_repeats_it() {
    let dir = scratch("lhs");
    let vary = ["--vary", "w_m=1000:2000rpm", "--vary", "M=1000:1400kg"];
    let run = |seed: &str, name: &str| {
        let args = [&vary[..], &["--samples", "10", "--seed", seed]].concat();
        swept_values(&args, &dir.join(name), 2)
    };
    let points = run("7", "a");
    assert_eq!(points.len(), 10);
    for (axis, (lo, hi)) in [(1000.0, 2000.0), (1000.0, 1400.0)].into_iter().enumerate() {
        let mut strata: Vec<usize> = points
            .iter()
            .map(|p| ((p[axis] - lo) / (hi - lo) * 10.0).floor() as usize)
            .collect();
        strata.sort();
        assert_eq!(
            strata,
            (0..10).collect::<Vec<_>>(),
            "axis {axis}: {points:?}"
        );
    }
    assert_eq!(run("7", "b"), points);
    assert_ne!(run("8", "c"), points);
    // Independent draws stay in their ranges.
    let args = [&vary[..], &["--samples", "20", "--design", "random"]].concat();
    for p in swept_values(&args, &dir.join("random"), 2) {
        assert!(
            (1000.0..2000.0).contains(&p[0]) && (1000.0..1400.0).contains(&p[1]),
            "{p:?}"
        );
    }
}

#[test]
fn recorded_variables_are_written_in_the_units_record_asks_for() {
    let dir = scratch("units");
    let out = dir.join("out");
    let file = EV;
    let o = Command::new(env!("CARGO_BIN_EXE_clutchwork"))
        .args(["simulate", file, "--units", "--format", "csv", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "\"time\",\"motor.la.i (A)\",\"motor.rotor.w (rpm)\",\"car.v (km/h)\",\
             \"clutch.w_rel (rad/s)\""
        )
    );
    // The motor idles at w_m = 1500 rpm: written in rpm, its slip in rad/s.
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(
        (first[2] - 1500.0).abs() < 1e-9 && (first[4] + rpm(1500.0)).abs() < 1e-9,
        "{first:?}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["units"]["car.v"], "km/h");
    assert_eq!(summary["units"]["motor.la.i"], "A");
    // The final speed in km/h is the run's in m/s times 3.6.
    let built = open(Path::new(file), Vec::new()).unwrap();
    let run = clutchwork::solvers::simulate(&built.system, &built.options).unwrap();
    let v = run.column("car.v").unwrap().last().copied().unwrap();
    let shown = summary["final"]["car.v"].as_f64().unwrap();
    assert!(
        (shown - 3.6 * v).abs() < 1e-9 * shown,
        "{shown} km/h, {v} m/s"
    );
}
