//! The `clutchwork` binary, end to end, on the shipped model files: exit statuses, the files
//! written and the values in them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use clutchwork::file::library::library;

fn clutchwork(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_clutchwork"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh, empty directory for one test's outputs.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

const VEHICLE_CLUTCH: &str = "models/data/models/vehicle_clutch.toml";

/// The rows of a CSV file, split at commas (no quoted commas in ours).
fn csv(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| {
            l.split(',')
                .map(|c| c.trim_matches('"').to_string())
                .collect()
        })
        .collect()
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn list_prints_every_registered_type_from_the_library() {
    let o = clutchwork(&["list"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for ty in library() {
        assert!(
            text.contains(&format!("\n{} ({})\n", ty.name, ty.module))
                || text.starts_with(&format!("{} ({})\n", ty.name, ty.module)),
            "{} is listed",
            ty.name
        );
    }
    assert!(text.contains("Inertia (rotational)\n  connectors: flange_a (rotational flange), flange_b (rotational flange)\n  keys (default):\n    J = 1.0  [kg.m2]\n"));
    assert!(text.contains("  other parameters (for --set and --vary): emf.k = "));
    assert!(text.contains("stribeck = { static, kinetic, w_s, delta, viscous }"));
}

#[test]
fn check_reports_every_reached_mode_of_each_shipped_file() {
    for (file, events) in [
        ("vehicle_direct.toml", 3),
        ("vehicle_clutch.toml", 2),
        ("rig_direct.toml", 3),
        ("rig_clutch.toml", 2),
    ] {
        let path = format!("models/data/models/{file}");
        let o = clutchwork(&["check", &path]);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        let text = stdout(&o);
        assert!(
            text.contains("ok: 3 modes checked")
                && text.contains(&format!("through its {events} events")),
            "{file}: {text}"
        );
    }
    let o = clutchwork(&["check", VEHICLE_CLUTCH, "--equations"]);
    let text = stdout(&o);
    assert!(
        text.contains("  mode [clutch.mode=locked, road.mode=forward] (from t = 1 s): 5 states"),
        "{text}"
    );
    assert!(text.contains("    states (5): "), "{text}");
    assert!(text.contains("    blocks in evaluation order"), "{text}");
}

#[test]
fn simulate_writes_results_summary_and_plots() {
    let dir = scratch("simulate");
    let d = dir.to_str().unwrap();
    let o = clutchwork(&[
        "simulate",
        VEHICLE_CLUTCH,
        "--out",
        d,
        "--plot",
        "motor.rotor.w,wheel.flange_a.w",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 events"), "{}", stdout(&o));
    for f in [
        "results.csv",
        "summary.json",
        "plot.svg",
        "plot.png",
        "plot.csv",
    ] {
        assert!(dir.join(f).is_file(), "{f} written");
    }
    let rows = csv(&dir.join("results.csv"));
    assert_eq!(
        rows[0],
        ["time", "motor.la.i", "motor.rotor.w", "wheel.flange_a.w"]
    );
    // The lock-up at t = 1 s: two rows, before (idling at 30 r/min, the wheel at rest) and
    // after (both at ω₁ = J_e·ω₀/(J_e + J_v), eq. 12).
    let at_one: Vec<&Vec<String>> = rows[1..].iter().filter(|r| r[0] == "1").collect();
    assert_eq!(at_one.len(), 2);
    let num = |s: &str| s.parse::<f64>().unwrap();
    let pi = std::f64::consts::PI;
    assert!((num(&at_one[0][2]) - pi).abs() < 1e-9);
    assert_eq!(num(&at_one[0][3]), 0.0);
    let w1 = 0.5 * pi / (0.5 + 90.0);
    assert!((num(&at_one[1][2]) - w1).abs() < 1e-9);
    assert!((num(&at_one[1][3]) - w1).abs() < 1e-9);
    assert_eq!(
        rows.len(),
        1 + 2001 + 1,
        "100 Hz from 0 to 20 s, and the event's second row"
    );
    let summary = json(&dir.join("summary.json"));
    assert_eq!(summary["model"], "vehicle_clutch_start");
    assert_eq!(summary["events"].as_array().unwrap().len(), 2);
    let lock = &summary["events"][1];
    assert_eq!(lock["transitions"][0]["to"], "locked");
    // The energy the lock-up dissipates: ½·J_e·J_v/(J_e + J_v)·ω₀².
    let lost = 0.5 * 0.5 * 90.0 / 90.5 * pi * pi;
    assert!((lock["energy_lost"].as_f64().unwrap() - lost).abs() < 1e-9);
    assert!(summary["stats"]["steps"].as_u64().unwrap() > 10);
    let svg = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("wheel.flange_a.w"));
}

#[test]
fn simulate_takes_overrides_and_json() {
    let dir = scratch("simulate_set");
    let d = dir.to_str().unwrap();
    // A key of the file (the clutch's capacity) and a parameter of the built model.
    let o = clutchwork(&[
        "simulate",
        VEHICLE_CLUTCH,
        "--out",
        d,
        "--format",
        "json",
        "--set",
        "clutch.capacity=150 N.m",
        "--set",
        "motor.ra.R=0.06",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let result = json(&dir.join("results.json"));
    assert_eq!(result["variables"][0], "motor.la.i");
    let summary = json(&dir.join("summary.json"));
    let to: Vec<&str> = summary["events"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| e["transitions"].as_array().unwrap())
        .map(|t| t["to"].as_str().unwrap())
        .collect();
    assert!(
        to.contains(&"slipping_backward") && to.contains(&"locked"),
        "{to:?}"
    );
    let o = clutchwork(&[
        "simulate",
        VEHICLE_CLUTCH,
        "--out",
        d,
        "--set",
        "motor.r_a=-1",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "a value of the command line the model rejects"
    );
    assert_eq!(
        stderr(&o),
        "error: --set motor.r_a=-1: motor: parameter 'r_a' = -1 is invalid: it must be positive\n"
    );
}

#[test]
fn results_json_holds_the_samples_of_results_csv() {
    let (a, b) = (scratch("format_csv"), scratch("format_json"));
    for (dir, format) in [(&a, "csv"), (&b, "json")] {
        let o = clutchwork(&[
            "simulate",
            "tests/data/good/lockup.toml",
            "--out",
            dir.to_str().unwrap(),
            "--format",
            format,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(!a.join("results.json").exists() && !b.join("results.csv").exists());
    let rows = csv(&a.join("results.csv"));
    let result = json(&b.join("results.json"));
    assert_eq!(
        result["variables"],
        serde_json::json!(["motor.w", "wheel.w"])
    );
    let time = result["time"].as_array().unwrap();
    let columns = result["columns"].as_array().unwrap();
    assert_eq!(time.len(), rows.len() - 1);
    assert_eq!(columns.len(), 2);
    // The same numbers, to the bit (both are written shortest-round-trip, and serde_json's
    // `float_roundtrip` parser reads them back exactly).
    let same = |j: &serde_json::Value, c: &str| j.as_f64().unwrap() == c.parse::<f64>().unwrap();
    for (k, row) in rows[1..].iter().enumerate() {
        assert!(
            same(&time[k], &row[0]),
            "time, row {k}: {} {}",
            time[k],
            row[0]
        );
        for (c, column) in columns.iter().enumerate() {
            assert!(
                same(&column[k], &row[c + 1]),
                "row {k}: {} {}",
                column[k],
                row[c + 1]
            );
        }
    }
    // The event log: the lock-up at 1 s, with the energy it dissipated.
    let events = result["events"].as_array().unwrap();
    let lock = events
        .iter()
        .find(|e| e["time"] == 1.0)
        .expect("the lock-up");
    assert_eq!(lock["transitions"][0]["to"], "locked");
    let pi = std::f64::consts::PI;
    let lost = 0.5 * 0.5 * 90.0 / 90.5 * pi * pi;
    assert!((lock["energy_lost"].as_f64().unwrap() - lost).abs() < 1e-9);
    assert_eq!(json(&b.join("summary.json"))["samples"], time.len());
}

#[test]
fn an_included_files_simulation_is_reported_unused() {
    let dir = scratch("included_simulation");
    let o = clutchwork(&[
        "simulate",
        "tests/data/good/two_axles.toml",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "warning: tests/data/good/lockup.toml:18:1: this [simulation] is not used where the file \
         is included (by tests/data/good/two_axles.toml): a run follows the [simulation] of the \
         file it starts from\n    [simulation]\n    ^^^^^^^^^^^^\n"
    );
    // The run is two_axles.toml's: to 1.5 s at 100 Hz, not lockup.toml's 2 s.
    let summary = json(&dir.join("summary.json"));
    assert_eq!(summary["options"]["stop"], 1.5);
    let rows = csv(&dir.join("results.csv"));
    assert_eq!(rows[0], ["time", "front.wheel.w", "rear.wheel.w"]);
    assert_eq!(rows[rows.len() - 1][0], "1.5");
}

#[test]
fn a_run_that_fails_to_build_writes_nothing() {
    let dir = scratch("failed");
    let d = dir.to_str().unwrap();
    for bad in [
        "tests/data/bad/unknown_type.toml",
        "tests/data/bad/underdetermined.toml",
    ] {
        let o = clutchwork(&["simulate", bad, "--out", d]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(!dir.exists(), "{bad}: nothing written");
        let o = clutchwork(&["sweep", bad, "--vary", "x.y=0:1:1", "--out", d]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(!dir.exists(), "{bad}: nothing written");
    }
    let o = clutchwork(&[
        "simulate",
        VEHICLE_CLUTCH,
        "--out",
        d,
        "--plot",
        "wheel.flange_a.ww",
    ]);
    assert_eq!(o.status.code(), Some(2), "an argument the model rejects");
    assert_eq!(
        stderr(&o),
        "error: --plot wheel.flange_a.ww: no variable 'wheel.flange_a.ww' in the model (did you mean 'wheel.flange_a.w'?)\n"
    );
    assert!(!dir.exists());
    let o = clutchwork(&["simulate"]);
    assert_eq!(o.status.code(), Some(2), "a usage error");
}

#[test]
fn a_sweep_of_121_runs_uses_every_core_without_progress_when_piped() {
    let dir = scratch("sweep");
    let d = dir.to_str().unwrap();
    let o = clutchwork(&[
        "sweep",
        VEHICLE_CLUTCH,
        "--vary",
        "motor.rotor.w0=0:12:0.1",
        "--metric",
        "max(abs(motor.la.i))",
        "--metric",
        "final(wheel.flange_a.w)",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Piped: no progress bar, on either stream.
    assert_eq!(stderr(&o), "");
    let text = stdout(&o);
    assert!(
        !text.contains('\r') && !text.contains('\u{1b}') && !text.contains("runs,"),
        "{text:?}"
    );
    let rows = csv(&dir.join("sweep.csv"));
    assert_eq!(rows.len(), 1 + 121);
    assert_eq!(
        rows[0],
        [
            "motor.rotor.w0",
            "max(abs(motor.la.i))",
            "final(wheel.flange_a.w)",
            "error"
        ]
    );
    let summary = json(&dir.join("sweep.json"));
    assert_eq!(summary["runs"], 121);
    assert_eq!(summary["failed"], 0);
    // The pool has a worker per core; how many of them took runs is up to the scheduler,
    // but on two cores or more the runs are spread.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
    assert_eq!(summary["workers"], cores, "a worker per core");
    let threads = summary["threads"].as_u64().unwrap();
    assert!(threads <= cores, "{threads} threads on {cores} cores");
    if cores >= 2 {
        assert!(
            threads >= 2,
            "the runs were spread over {threads} thread(s)"
        );
    }
    for f in [
        "sweep_metrics.svg",
        "sweep_metrics.png",
        "sweep_metrics.csv",
    ] {
        assert!(dir.join(f).is_file(), "{f} written");
    }
    // The values are 0, 0.1, …, 12 as written, without floating-point noise (0.3, not
    // 0.30000000000000004).
    for (k, row) in rows[1..].iter().enumerate() {
        assert_eq!(row[0], (k as f64 / 10.0).to_string());
    }
    // A point of the sweep is the run that `simulate` makes with the parameter set.
    let row = &rows[31];
    let one = scratch("sweep_point");
    let o = clutchwork(&[
        "simulate",
        VEHICLE_CLUTCH,
        "--out",
        one.to_str().unwrap(),
        "--set",
        &format!("motor.rotor.w0={}", row[0]),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = json(&one.join("summary.json"));
    let final_w = summary["final"]["wheel.flange_a.w"].as_f64().unwrap();
    assert_eq!(row[2].parse::<f64>().unwrap(), final_w);
}

#[test]
fn a_sweep_shows_progress_on_a_terminal() {
    // `script` runs the command on a pseudo-terminal (util-linux).
    let dir = scratch("sweep_tty");
    let cmd = format!(
        "{} sweep {VEHICLE_CLUTCH} --vary supply.k=3:3.5:0.05 --metric 'final(wheel.flange_a.w)' --out {}",
        env!("CARGO_BIN_EXE_clutchwork"),
        dir.display()
    );
    let Ok(o) = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .output()
    else {
        eprintln!("skipped: `script` (util-linux) is not available to run a pseudo-terminal");
        return;
    };
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("sweeping supply.k") && text.contains("11/11 runs"),
        "{text:?}"
    );
}

#[test]
fn help_and_version() {
    let o = clutchwork(&["simulate", "--help"]);
    assert_eq!(o.status.code(), Some(0));
    let text = stdout(&o);
    assert!(
        text.starts_with("usage: clutchwork simulate FILE [--set PATH=VALUE]...")
            && text.contains("\n  --format csv|json  results.csv")
            && !text.contains("clutchwork sweep"),
        "{text}"
    );
    assert_eq!(
        stdout(&clutchwork(&["help", "sweep"])),
        stdout(&clutchwork(&["sweep", "-h"]))
    );
    let o = clutchwork(&[]);
    assert_eq!(o.status.code(), Some(0));
    for command in ["list", "check", "simulate", "sweep", "figures"] {
        assert!(
            stdout(&o).contains(&format!("\n  clutchwork {command}")),
            "{command}"
        );
    }
    let o = clutchwork(&["--version"]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(
        stdout(&o),
        format!("clutchwork {}\n", env!("CARGO_PKG_VERSION"))
    );
}

#[test]
fn a_wrong_command_line_exits_with_2_and_a_model_error_with_1() {
    let status = |o: &Output| (o.status.code(), stderr(o));
    // Wrong as parsed: the hint to the usage, once.
    assert_eq!(
        status(&clutchwork(&["check", VEHICLE_CLUTCH, "--equationz"])),
        (
            Some(2),
            "error: check: unknown option '--equationz'\n(`clutchwork help` prints the usage)\n"
                .into()
        )
    );
    assert_eq!(
        status(&clutchwork(&["check", VEHICLE_CLUTCH, "--until", "-1"])),
        (
            Some(2),
            "error: --until -1: the run starts at 0 s; give a later time\n(`clutchwork help` prints the usage)\n"
                .into()
        )
    );
    assert_eq!(
        status(&clutchwork(&["check", VEHICLE_CLUTCH, "--set", "motor.J"])),
        (
            Some(2),
            "error: --set motor.J: write PATH=VALUE, as motor.J=0.6\n".into()
        )
    );
    // Arguments that name nothing in the model: 2 as well, with the nearest name.
    let dir = scratch("exit_codes");
    let d = dir.to_str().unwrap();
    let sweep = |vary: &str, metric: &str| {
        status(&clutchwork(&[
            "sweep",
            VEHICLE_CLUTCH,
            "--vary",
            vary,
            "--metric",
            metric,
            "--out",
            d,
        ]))
    };
    assert_eq!(
        sweep("motor.rotor.ww0=0:1:1", "final(wheel.flange_a.w)"),
        (
            Some(2),
            "error: --vary motor.rotor.ww0=0:1:1: no parameter 'motor.rotor.ww0' in the model (did you mean 'motor.rotor.w0'?)\n".into()
        )
    );
    assert_eq!(
        sweep("motor.rotor.w=0:1:1", "final(wheel.flange_a.w)"),
        (
            Some(2),
            "error: --vary motor.rotor.w=0:1:1: 'motor.rotor.w' is a variable; --vary takes a parameter (its start value is the parameter 'motor.rotor.w0')\n".into()
        )
    );
    assert_eq!(
        sweep("motor.rotor.w0=0:1:1", "final(wheel.flange_a.ww)"),
        (
            Some(2),
            "error: --metric final(wheel.flange_a.ww): no variable 'wheel.flange_a.ww' in the model (did you mean 'wheel.flange_a.w'?)\n".into()
        )
    );
    assert_eq!(
        sweep("motor.rotor.w0=0:1 kg:1", "final(wheel.flange_a.w)"),
        (
            Some(2),
            "error: --vary motor.rotor.w0=0:1 kg:1: parameter 'motor.rotor.w0' is in rad/s (an angular speed), but '1 kg' is a mass\n".into()
        )
    );
    assert!(!dir.exists(), "nothing written");
    // The model file at fault: 1.
    let o = clutchwork(&["check", "tests/data/bad/unknown_type.toml"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn figures_writes_the_papers_figures() {
    let dir = scratch("figures");
    let o = clutchwork(&["figures", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for fig in ["fig5", "fig6", "fig7", "fig11", "fig12", "fig13", "fig14"] {
        for ext in ["csv", "svg", "png"] {
            assert!(dir.join(format!("{fig}.{ext}")).is_file(), "{fig}.{ext}");
        }
    }
    // The same data as the example's figures: Fig. 7's lock-up current rises with idle speed.
    let rows = csv(&dir.join("fig7.csv"));
    assert!(rows.len() > 25);
}
