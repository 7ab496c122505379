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
fn list_of_one_type_prints_its_ranges_relations_aliases_and_modes() {
    let o = clutchwork(&["list", "Clutch"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.starts_with("Clutch (friction)\n"), "{text}");
    assert!(text.contains("    fn_max = 1.0  [N]; > 0\n"), "{text}");
    assert!(text.contains("    peak = 1.0  [1]; >= 1\n"), "{text}");
    assert!(
        text.contains(
            "  modes (the variable 'mode'): free, stuck, forward, backward; at the start: free\n"
        ),
        "{text}"
    );
    let text = stdout(&clutchwork(&["list", "DcPmMachine"]));
    assert!(
        text.contains("    w0 = 0.0  [rad/s]; any finite number; sets rotor.w0\n"),
        "{text}"
    );
    // A type's modes with each transition's guard.
    let text = stdout(&clutchwork(&["list", "GreaterThreshold"]));
    assert!(
        text.contains("    false -> true (u > threshold): when u - threshold > 0\n"),
        "{text}"
    );
    let text = stdout(&clutchwork(&["list", "Limiter"]));
    assert!(
        text.contains("  relation (checked on every change): u_min <= u_max\n"),
        "{text}"
    );
    // A renamed type under its old name: described under its name, with the old one.
    let text = stdout(&clutchwork(&["list", "DcSeMachine"]));
    assert!(text.starts_with("DcEeMachine (electrical)\n"), "{text}");
    assert!(
        text.contains("  formerly DcSeMachine (files naming it still read)\n"),
        "{text}"
    );
    let o = clutchwork(&["list", "Cluth"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no component type 'Cluth' (did you mean 'Clutch'?)"),
        "{}",
        stderr(&o)
    );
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
        "motor.rotor.w,wheel.flange_a.w;motor.la.i",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 events"), "{}", stdout(&o));
    // Two panels: the speeds together, the current on its own.
    let plotted = std::fs::read_to_string(dir.join("plot.csv")).unwrap();
    // Rows of `"panel","series",x,y`: the panel's title may hold commas.
    let mut pairs: Vec<(String, String)> = plotted
        .lines()
        .skip(1)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            let n = cells.len();
            (cells[..n - 3].join(","), cells[n - 3].to_string())
        })
        .collect();
    pairs.dedup();
    let pairs: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(p, s)| (p.as_str(), s.as_str()))
        .collect();
    assert_eq!(
        pairs,
        [
            ("\"motor.rotor.w, wheel.flange_a.w\"", "\"motor.rotor.w\""),
            (
                "\"motor.rotor.w, wheel.flange_a.w\"",
                "\"wheel.flange_a.w\""
            ),
            ("\"motor.la.i\"", "\"motor.la.i\""),
        ]
    );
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
fn a_value_that_breaks_a_relation_between_parameters_is_refused_before_any_run() {
    // The road's static rolling coefficient must stay at least its dynamic one, whichever of
    // the two the command line changes (before, a --vary ran roads that stick weaker than
    // they roll).
    let d = scratch("relation");
    let o = clutchwork(&[
        "simulate",
        VEHICLE_CLUTCH,
        "--out",
        d.to_str().unwrap(),
        "--set",
        "road.f_dynamic=0.05",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "error: --set road.f_dynamic=0.05: road: parameter 'f_static' = 0.03 is invalid: it \
         must be at least f_dynamic = 0.05\n"
    );
    let o = clutchwork(&[
        "sweep",
        VEHICLE_CLUTCH,
        "--out",
        d.to_str().unwrap(),
        "--vary",
        "road.f_dynamic=0.01:0.04:0.01",
        "--metric",
        "final(body.v)",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "error: --vary road.f_dynamic=0.01:0.04:0.01: road: parameter 'f_static' = 0.03 is \
         invalid: it must be at least f_dynamic = 0.04\n"
    );
    assert!(!d.exists(), "a refused command wrote {}", d.display());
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
        "warning: tests/data/good/lockup.toml:22:1: this [simulation] is not used where the file \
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
            "motor.rotor.w0 (rad/s)",
            "max(abs(motor.la.i)) (A)",
            "final(wheel.flange_a.w) (rad/s)",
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

/// A fresh scratch directory that exists.
fn scratch_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The entries of `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn only_regular_files_are_read_so_devices_and_fifos_fail_at_once() {
    let o = clutchwork(&["check", "/dev/zero"]);
    assert_eq!(
        (o.status.code(), stderr(&o)),
        (
            Some(1),
            "error: /dev/zero: cannot read the model file: it is a character device, not a \
             regular file (only files are read)\n"
                .into()
        )
    );
    // A FIFO blocks whoever opens it until something writes to it: as the model file and as
    // an include, it is refused without being opened.
    let dir = scratch_dir("fifo");
    let fifo = dir.join("pipe.toml");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: `mkfifo` is not available to make a FIFO");
        return;
    }
    let o = clutchwork(&["check", fifo.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).ends_with(
            "pipe.toml: cannot read the model file: it is a FIFO (named pipe), not a regular \
             file (only files are read)\n"
        ),
        "{}",
        stderr(&o)
    );
    let including = dir.join("includes_pipe.toml");
    std::fs::write(&including, "[include.p]\nfile = \"pipe.toml\"\n").unwrap();
    let o = clutchwork(&["check", including.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("includes_pipe.toml:2:8: cannot read the included file '")
            && stderr(&o).contains("pipe.toml': it is a FIFO (named pipe)"),
        "{}",
        stderr(&o)
    );
}

/// lockup.toml with its `[simulation]` replaced.
fn lockup_run(dir: &Path, name: &str, simulation: &str) -> PathBuf {
    let text = std::fs::read_to_string("tests/data/good/lockup.toml").unwrap();
    let (model, _) = text.split_once("[simulation]").unwrap();
    let path = dir.join(name);
    std::fs::write(&path, format!("{model}[simulation]\n{simulation}\n")).unwrap();
    path
}

#[test]
fn a_run_over_the_output_budget_fails_before_it_starts() {
    let dir = scratch_dir("budget");
    // The issue's run: every variable every 10 ms to 1e6 s, which passed check and then
    // aborted at 6 GB.
    let long = lockup_run(&dir, "long.toml", "stop = 1e6\ninterval = \"10 ms\"");
    let out = dir.join("out");
    let (long, o_dir) = (long.to_str().unwrap(), out.to_str().unwrap());
    for args in [vec!["check", long], vec!["simulate", long, "--out", o_dir]] {
        let command = args[0];
        let o = clutchwork(&args);
        assert_eq!(o.status.code(), Some(1), "{command}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(
                "long.toml:24:1: the run records 100000001 samples of 22 variables (every \
                 variable), 2.200000022e9 values, more than its output budget of 10000000"
            ),
            "{command}: {}",
            stderr(&o)
        );
    }
    assert!(!out.exists(), "nothing written");
    // The budget is a key, and the option sets it over the file's.
    let small = lockup_run(&dir, "small.toml", "stop = 2\nmax_values = 100");
    let o = clutchwork(&[
        "simulate",
        small.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("more than its output budget of 100:"));
    let o = clutchwork(&[
        "simulate",
        small.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--max-values",
        "1e4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 201 samples of the 22 variables, and the lock-up's second row.
    assert_eq!(csv(&out.join("results.csv")).len(), 1 + 202);
    let o = clutchwork(&["simulate", small.to_str().unwrap(), "--max-values", "0"]);
    assert_eq!(
        (o.status.code(), stderr(&o)),
        (
            Some(2),
            "error: --max-values 0: 'max_values' = 0 must be a whole number from 1\n".into()
        )
    );
}

#[test]
fn a_failed_write_leaves_the_output_directory_as_it_was() {
    let dir = scratch_dir("atomic");
    // What a previous run wrote, and a directory where this run's plot.png would go.
    std::fs::write(dir.join("results.csv"), "old").unwrap();
    std::fs::create_dir(dir.join("plot.png")).unwrap();
    let o = clutchwork(&[
        "simulate",
        "tests/data/good/lockup.toml",
        "--out",
        dir.to_str().unwrap(),
        "--plot",
        "motor.w",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).ends_with("plot.png': a directory of that name is in the way\n"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("results.csv")).unwrap(),
        "old"
    );
    assert_eq!(entries(&dir), ["plot.png", "results.csv"]);
    // Nor does a sweep whose summary.json cannot be written; and nothing stays beside.
    std::fs::create_dir(dir.join("sweep.json")).unwrap();
    let o = clutchwork(&[
        "sweep",
        "tests/data/good/lockup.toml",
        "--vary",
        "motor.J=0.5:1:0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(entries(&dir), ["plot.png", "results.csv", "sweep.json"]);
    assert_eq!(
        entries(dir.parent().unwrap())
            .iter()
            .filter(|n| n.contains("partial"))
            .count(),
        0,
        "no temporary directory left"
    );
    // A new directory, with its missing parents, appears whole; an existing one takes the
    // new files beside what it holds.
    let nested = dir.join("new").join("deeper");
    let o = clutchwork(&[
        "simulate",
        "tests/data/good/lockup.toml",
        "--out",
        nested.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(entries(&nested), ["results.csv", "summary.json"]);
    // An empty --out named the current directory.
    let cwd = scratch_dir("empty_out");
    let o = Command::new(env!("CARGO_BIN_EXE_clutchwork"))
        .args([
            "simulate",
            "../../../../tests/data/good/lockup.toml",
            "--out",
            "",
        ])
        .current_dir(&cwd)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("error: --out '': give a directory's name"));
    assert!(entries(&cwd).is_empty());
    // A file in the way is found before the run.
    let file = dir.join("results.csv");
    let o = clutchwork(&[
        "simulate",
        "tests/data/good/lockup.toml",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).ends_with("results.csv': it exists and is not a directory\n"));
}

#[test]
fn sweep_metrics_are_checked_before_any_run_and_a_non_finite_value_fails_its_run() {
    let dir = scratch("metric_checks");
    let d = dir.to_str().unwrap();
    let sweep = |metric: &str| {
        clutchwork(&[
            "sweep",
            "tests/data/good/lockup.toml",
            "--vary",
            "motor.w0=0:2:1",
            "--metric",
            metric,
            "--out",
            d,
        ])
    };
    // Not reduced to a number, at() outside the run, a constant that overflows: argument
    // errors before any run, nothing written.
    for (metric, message) in [
        (
            "abs(motor.w)",
            "--metric abs(motor.w): it is a series, not a number: reduce it with max, min, \
             final, mean, integral, …",
        ),
        (
            "at(motor.w, 100)",
            "--metric at(motor.w, 100): at(motor.w, 100): t = 100 s is outside the run, from 0 \
             s to 2 s",
        ),
        (
            "max(motor.w) * 1e308 ^ 2",
            "--metric max(motor.w) * 1e308 ^ 2: 1e308 ^ 2 overflows (1e308 ^ 2)",
        ),
    ] {
        let o = sweep(metric);
        assert_eq!(
            (o.status.code(), stderr(&o)),
            (
                Some(2),
                format!("error: {message}\n(`clutchwork help` prints the usage)\n")
            ),
            "{metric}"
        );
        assert!(!dir.exists(), "{metric}: nothing written");
    }
    // A division by zero fails that run (w0 = 0), with its reason; the others stand.
    let o = sweep("1 / initial(motor.w)");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("over 3 values on ") && stdout(&o).contains("; 1 run failed"));
    let rows = csv(&dir.join("sweep.csv"));
    assert_eq!(rows[1][..2], ["0", ""]);
    assert_eq!(
        rows[1][2],
        "metric '1 / initial(motor.w)': 1 / initial(motor.w) divides by zero (1 / 0)"
    );
    assert_eq!(rows[2][..2], ["1", "1"]);
    assert_eq!(rows[3][..2], ["2", "0.5"]);
    let summary = json(&dir.join("sweep.json"));
    assert_eq!(summary["failed"], 1);
    assert!(summary["points"][0]["metrics"].is_null());
}

#[test]
fn every_limit_is_a_key_and_an_option_and_its_message_names_them() {
    let reached = "tests/data/bad/limit_max_events_reached.toml";
    let o = clutchwork(&["check", reached]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(
            "(if this is expected, raise max_events: the [simulation] key, or --max-events)"
        ),
        "{}",
        stderr(&o)
    );
    // The option sets the key over the file's.
    for (file, option, value) in [
        (reached, "--max-events", "100"),
        (
            "tests/data/bad/limit_max_steps_reached.toml",
            "--max-steps",
            "1e6",
        ),
        (
            "tests/data/bad/limit_zeno_reached.toml",
            "--zeno-window",
            "1 ms",
        ),
        (
            "tests/data/bad/limit_zeno_reached.toml",
            "--zeno-events",
            "10",
        ),
        (
            "tests/data/bad/signal_sine_fast_for_max_steps.toml",
            "--max-steps",
            "1e5",
        ),
    ] {
        let o = clutchwork(&["check", file, option, value]);
        assert!(
            o.status.success(),
            "{file} {option} {value}: {}",
            stderr(&o)
        );
    }
    // A value out of range is the command line's fault, named as given.
    let status = |args: &[&str]| {
        let o = clutchwork(args);
        (o.status.code(), stderr(&o))
    };
    let lockup = "tests/data/good/lockup.toml";
    assert_eq!(
        status(&[
            "sweep",
            lockup,
            "--vary",
            "motor.J=1:2:1",
            "--threads",
            "2000"
        ]),
        (
            Some(2),
            "error: --threads 2000: 'threads' = 2000 must be a whole number from 1 to 1024\n"
                .into()
        )
    );
    assert_eq!(
        status(&["check", lockup, "--zeno-window", "1 m"]),
        (
            Some(2),
            "error: --zeno-window 1 m: 'zeno_window' of [simulation] is in s (a time), but '1 m' \
             is a length\n"
                .into()
        )
    );
    assert_eq!(
        status(&["check", lockup, "--max-event-iterations", "1.5"]),
        (
            Some(2),
            "error: --max-event-iterations 1.5: 'max_event_iterations' = 1.5 must be a whole \
             number from 1\n"
                .into()
        )
    );
    // Each command's help lists them with their defaults.
    let help = stdout(&clutchwork(&["help", "simulate"]));
    for line in [
        "  --max-values N\n                     the output budget: the most values (samples x variables) a run records (default 10000000)\n",
        "  --max-steps N\n                     the most integration steps of a run (default 5000000)\n",
        "  --zeno-window T\n                     that window (s) (default 1e-6)\n",
    ] {
        assert!(help.contains(line), "{help}");
    }
    assert!(!help.contains("--threads"));
    assert!(stdout(&clutchwork(&["help", "sweep"])).contains("  --threads N\n"));
}

#[test]
fn a_frequency_above_what_the_samples_resolve_is_warned_of() {
    let dir = scratch_dir("aliased");
    let file = dir.join("sine.toml");
    std::fs::write(
        &file,
        "[components]\nwave = { type = \"Sine\", frequency = \"60 Hz\" }\n\
         drive = { type = \"TorqueSource\" }\nload = { type = \"Inertia\" }\n\n\
         [connections]\n\"wave.y\" = \"drive.tau\"\n\"drive.flange\" = \"load.flange_a\"\n\n\
         [simulation]\nstop = 1\ninterval = \"10 ms\"\nrecord = [\"load.w\"]\n",
    )
    .unwrap();
    let o = clutchwork(&[
        "simulate",
        file.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).starts_with(&format!(
            "warning: {}:2:25: 'frequency' = 60 Hz of Sine 'wave' is above the 50 Hz that samples \
             every 0.01 s resolve (half their rate): the recorded samples alias it; to see it, \
             sample more often ('interval')\n",
            file.display()
        )),
        "{}",
        stderr(&o)
    );
    let o = clutchwork(&[
        "simulate",
        file.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
        "--max-steps",
        "100",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "60 cycles need more than 100 steps"
    );
    // A sweep of the frequency is checked at its largest value, and the fault is --vary's.
    let sweep = |range: &str| {
        clutchwork(&[
            "sweep",
            file.to_str().unwrap(),
            "--vary",
            &format!("wave.frequency={range}"),
            "--metric",
            "max(load.w)",
            "--out",
            dir.join("sweep").to_str().unwrap(),
        ])
    };
    let o = sweep("10:1e9:1e8");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).starts_with(
            "error: --vary wave.frequency=10:1e9:1e8: 'frequency' = 900000010 Hz of Sine 'wave' \
             makes 900000010 cycles in the 1 s run"
        ),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("sweep").exists());
    let o = sweep("10:30:10");
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "30 Hz is below the samples' 50 Hz");
}

#[test]
fn names_and_paths_reach_the_terminal_escaped() {
    let dir = scratch_dir("escapes");
    let file = dir.join("named.toml");
    std::fs::write(
        &file,
        "name = \"lockup\\u001b[2J\"\n[components]\nmotor = { type = \"Inertia\" }\n",
    )
    .unwrap();
    let o = clutchwork(&["check", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("model 'lockup\\u{1b}[2J': 1 components"),
        "{}",
        stdout(&o)
    );
    let o = clutchwork(&["chek\u{1b}[31m"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o),
        "error: unknown command 'chek\\u{1b}[31m'\n(`clutchwork help` prints the usage)\n"
    );
}

#[test]
fn twenty_thousand_inertias_are_checked_on_the_main_thread() {
    // They overflowed the main thread's stack in core (issue 13); the binary no longer runs
    // its command on a thread of a larger stack. (tests/large_models.rs runs such models on
    // a 256 KiB stack.)
    let mut text = String::from("[components]\n");
    for k in 0..20_000 {
        text.push_str(&format!("j{k} = {{ type = \"Inertia\", w0 = {k} }}\n"));
    }
    text.push_str("[simulation]\nrecord = [\"j19999.w\"]\n");
    let path = scratch_dir("inertias").join("inertias.toml");
    std::fs::write(&path, text).unwrap();
    let o = clutchwork(&["check", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("\nok: 1 mode checked"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_run_that_bdf_fails_and_esdirk34_completes_warns_and_writes_its_results() {
    // The issue's RL circuit with L = 1e-12 H: BDF stopped with "step size is too small".
    let text = std::fs::read_to_string("tests/data/bad/inductance_out_of_scale.toml")
        .unwrap()
        .replace("L = 1e-30", "L = 1e-12");
    let dir = scratch_dir("retry");
    let path = dir.join("rl.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let o = clutchwork(&[
        "simulate",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).starts_with("warning: ")
            && stderr(&o).contains("rl.toml: BDF failed at t = ")
            && stderr(&o).contains("give solver = \"esdirk34\" in [simulation]"),
        "{}",
        stderr(&o)
    );
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["warnings"].as_array().map(Vec::len), Some(1));
    let rows = csv(&out.join("results.csv"));
    let i = rows[0].iter().position(|c| c == "l.i").unwrap();
    assert!((rows.last().unwrap()[i].parse::<f64>().unwrap() - 5.0).abs() < 1e-9);
    // A sweep says how many of its runs were repeated, once.
    let o = clutchwork(&[
        "sweep",
        path.to_str().unwrap(),
        "--vary",
        "l.L=1e-12:3e-12:1e-12",
        "--metric",
        "final(l.i)",
        "--out",
        dir.join("sweep").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning: ")).collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(
        warnings[0].contains("rl.toml: 3 of the 3 runs: the first, l.L = 1e-12 H: BDF failed"),
        "{}",
        warnings[0]
    );
}

/// The names of an archive's files, and the text of one of them.
fn archive(path: &Path) -> (Vec<String>, impl FnMut(&str) -> String) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut zip = zip::ZipArchive::new(file).expect("a zip archive");
    let names = zip.file_names().map(String::from).collect::<Vec<_>>();
    let read = move |name: &str| {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut zip.by_name(name).expect(name), &mut text).unwrap();
        text
    };
    (names, read)
}

#[test]
fn fmu_packages_the_description_the_library_and_the_model_with_its_includes() {
    let dir = scratch("fmu");
    std::fs::create_dir_all(&dir).unwrap();
    let library = dir.join("library.so");
    std::fs::write(&library, b"the library's bytes").unwrap();
    for (fmi, platform, token) in [
        ("2", "linux64", "guid"),
        ("3", "x86_64-linux", "instantiationToken"),
    ] {
        let fmu = dir.join(format!("driven_{fmi}.fmu"));
        let o = clutchwork(&[
            "fmu",
            "fmi/tests/data/input_driven_native.toml",
            "--out",
            fmu.to_str().unwrap(),
            "--fmi",
            fmi,
            "--library",
            library.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stdout(&o).contains("parameters, 0 inputs, 3 outputs"),
            "{}",
            stdout(&o)
        );
        let (mut names, mut read) = archive(&fmu);
        names.sort();
        assert_eq!(
            names,
            [
                format!("binaries/{platform}/input_driven_native.so"),
                "modelDescription.xml".into(),
                "resources/clutchwork.json".into(),
                "resources/model/input_driven.toml".into(),
                "resources/model/input_driven_native.toml".into(),
            ]
        );
        assert_eq!(
            read(&format!("binaries/{platform}/input_driven_native.so")),
            "the library's bytes"
        );
        let manifest = read("resources/clutchwork.json");
        let manifest: serde_json::Value = serde_json::from_str(&manifest).unwrap();
        assert_eq!(manifest["model"], "model/input_driven_native.toml");
        let description = read("modelDescription.xml");
        let guid = manifest["token"].as_str().unwrap();
        assert!(
            description.contains(&format!("{token}=\"{guid}\"")),
            "{description}"
        );
        assert!(description.contains("modelName=\"input_driven_native\""));
    }
    // The model without its drive: the voltage and the clutch command become inputs.
    let fmu = dir.join("inputs.fmu");
    let o = clutchwork(&[
        "fmu",
        "fmi/tests/data/input_driven.toml",
        "--out",
        fmu.to_str().unwrap(),
        "--library",
        library.to_str().unwrap(),
    ]);
    assert!(stdout(&o).contains("2 inputs, 3 outputs"), "{}", stdout(&o));
    let description = archive(&fmu).1("modelDescription.xml");
    assert!(
        description.contains(r#"name="engaged" valueReference="#),
        "{description}"
    );
}

#[test]
fn fmu_refuses_a_missing_library_an_include_from_elsewhere_and_writes_nothing() {
    let dir = scratch("fmu_refused");
    std::fs::create_dir_all(dir.join("model")).unwrap();
    let fmu = dir.join("x.fmu");
    let o = clutchwork(&[
        "fmu",
        VEHICLE_CLUTCH,
        "--out",
        fmu.to_str().unwrap(),
        "--library",
        "/no/such/lib.so",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot read the FMU library '/no/such/lib.so'"),
        "{}",
        stderr(&o)
    );
    assert!(!fmu.exists());
    // A model that includes a file outside its directory.
    std::fs::write(
        dir.join("axle.toml"),
        "[components]\nbody = { type = \"Inertia\" }\n",
    )
    .unwrap();
    let top = dir.join("model").join("top.toml");
    std::fs::write(&top, "[include.front]\nfile = \"../axle.toml\"\n").unwrap();
    let library = dir.join("library.so");
    std::fs::write(&library, b"").unwrap();
    let o = clutchwork(&[
        "fmu",
        top.to_str().unwrap(),
        "--out",
        fmu.to_str().unwrap(),
        "--library",
        library.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("move this included file there"),
        "{}",
        stderr(&o)
    );
    assert!(!fmu.exists());
    let o = clutchwork(&["fmu", VEHICLE_CLUTCH, "--fmi", "4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--fmi 4: use 2 or 3"), "{}", stderr(&o));
}
