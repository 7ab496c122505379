//! The paper's figures from our results: Fig. 5, 6, 7 (simulation) and 11–14 (rig).

use crate::metrics::{acceleration, heating, jerk, resample, JERK_BASE, SAMPLE_INTERVAL};
use crate::plot::{Figure, Marker, Panel, Series};

use super::params::to_rpm;
use super::run::{Paths, StartRun};
use super::strategy::Search;
use super::study::{RigStudy, Study, VehicleStudy};
use super::{rig, vehicle};

/// A recorded variable of a run, transformed, over `[from, to]` (every sample, events too).
fn trace(
    run: &StartRun,
    path: &str,
    from: f64,
    to: f64,
    f: impl Fn(f64) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    let t = &run.result.time;
    let y = run.result.column(path).unwrap_or(&[]);
    t.iter()
        .zip(y)
        .filter(|(&s, _)| s >= from && s <= to)
        .map(|(&s, &v)| (s, f(v)))
        .unzip()
}

/// The load's linear speed (× `radius`) resampled at 100 Hz over `[from, to]`.
fn sampled_speed(
    run: &StartRun,
    paths: &Paths,
    radius: f64,
    from: f64,
    to: f64,
) -> (Vec<f64>, Vec<f64>) {
    let (t, w) = trace(run, &paths.load_speed, 0.0, f64::INFINITY, |w| w * radius);
    resample(&t, &w, from, to, SAMPLE_INTERVAL)
}

/// Jerk at 100 Hz, divided by `base`.
fn jerk_series(
    run: &StartRun,
    paths: &Paths,
    radius: f64,
    from: f64,
    to: f64,
    base: f64,
) -> Series {
    let (t, v) = sampled_speed(run, paths, radius, from, to);
    let j: Vec<f64> = jerk(&v, SAMPLE_INTERVAL).iter().map(|x| x / base).collect();
    Series::new(label(run), &t, &j)
}

/// `Q*(t)` from the start on.
fn heating_series(run: &StartRun, paths: &Paths, base: f64, from: f64, to: f64) -> Series {
    let (t, i) = trace(run, &paths.current, from, to, |i| i);
    Series::new(label(run), &t, &heating(&t, &i, base))
}

fn label(run: &StartRun) -> String {
    match run.start {
        super::run::Start::Direct => "direct start".into(),
        super::run::Start::Clutch { idle_rpm } => format!("clutch start ({idle_rpm} r/min)"),
    }
}

fn current_series(run: &StartRun, paths: &Paths, base: f64, from: f64, to: f64) -> Series {
    let (t, i) = trace(run, &paths.current, from, to, |i| i / base);
    Series::new(label(run), &t, &i)
}

fn speed_series(run: &StartRun, path: &str, what: &str, from: f64, to: f64) -> Series {
    let (t, n) = trace(run, path, from, to, to_rpm);
    Series::new(format!("{what}, {}", label(run)), &t, &n)
}

fn panel(title: &str, x: &str, y: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
        markers: Vec::new(),
    }
}

const TIME: &str = "t (s)";

/// A four-panel comparison of a direct and a clutch start (Figs. 5 and 14).
struct Comparison<'a> {
    name: &'a str,
    title: &'a str,
    runs: [&'a StartRun; 2],
    paths: &'a Paths,
    /// The load speed's lever to the speed whose jerk is shown.
    radius: f64,
    rated_current: f64,
    /// What jerk is shown per (the recommended limit for the vehicle, 1 for the rig).
    jerk_base: f64,
    window: (f64, f64),
    /// The speeds of panel (a): `(path, what)`.
    speeds: &'a [(&'a str, &'a str)],
}

impl Comparison<'_> {
    fn figure(&self) -> Figure {
        let (from, to) = self.window;
        let speed = self
            .runs
            .iter()
            .flat_map(|r| {
                self.speeds
                    .iter()
                    .map(|(path, what)| speed_series(r, path, what, from, to))
            })
            .collect();
        let jerk_unit = if self.jerk_base == JERK_BASE {
            "jerk (p.u. of 10 m/s³)"
        } else {
            "jerk (rad/s³)"
        };
        let each = |f: &dyn Fn(&StartRun) -> Series| self.runs.iter().map(|r| f(r)).collect();
        Figure {
            name: self.name.into(),
            title: self.title.into(),
            columns: 2,
            panels: vec![
                panel("(a) angular speed", TIME, "n (r/min)", speed),
                panel(
                    "(b) armature current",
                    TIME,
                    "i* (p.u.)",
                    each(&|r| current_series(r, self.paths, self.rated_current, from, to)),
                ),
                panel(
                    "(c) equivalent armature heating",
                    TIME,
                    "Q* (p.u.·s)",
                    each(&|r| heating_series(r, self.paths, self.rated_current, from, to)),
                ),
                panel(
                    "(d) jerk level",
                    TIME,
                    jerk_unit,
                    each(&|r| jerk_series(r, self.paths, self.radius, from, to, self.jerk_base)),
                ),
            ],
        }
    }
}

/// Fig. 5: direct vs clutch start of the vehicle.
pub fn fig5(v: &VehicleStudy) -> Figure {
    let paths = vehicle::paths(vehicle::Form::Composed);
    let p = &v.params;
    Comparison {
        name: "fig5",
        title: "Fig. 5: direct start vs clutch start of the vehicle (same load)",
        runs: [&v.direct, &v.clutch],
        paths: &paths,
        radius: p.wheel_radius,
        rated_current: p.rated_current,
        jerk_base: JERK_BASE,
        window: (0.0, p.stop),
        speeds: &[(&paths.motor_speed, "motor"), (&paths.load_speed, "wheel")],
    }
    .figure()
}

/// Fig. 6: the wheel's acceleration in the clutch start.
pub fn fig6(v: &VehicleStudy) -> Figure {
    let paths = vehicle::paths(vehicle::Form::Composed);
    let p = &v.params;
    let (from, to) = (p.start - 0.2, p.start + 3.0);
    let mut series = Vec::new();
    for run in [&v.clutch, &v.clutch_slipping] {
        let (t, s) = sampled_speed(run, &paths, p.wheel_radius, from, to);
        let name = if std::ptr::eq(run, &v.clutch) {
            "ideal clutch"
        } else {
            "finite engagement"
        };
        series.push(Series::new(
            format!("{}, {name}", label(run)),
            &t,
            &acceleration(&s, SAMPLE_INTERVAL),
        ));
    }
    Figure {
        name: "fig6".into(),
        title: format!(
            "Fig. 6: wheel acceleration, clutch engaging at {} r/min",
            p.idle_rpm
        ),
        columns: 1,
        panels: vec![panel(
            "wheel acceleration (100 Hz differences)",
            TIME,
            "a (m/s²)",
            series,
        )],
    }
}

/// The sweep panels of Figs. 7 and 11: a metric of each search against the idle speed, with
/// the creep threshold marked.
fn sweep_panel(
    title: &str,
    y: &str,
    searches: [(&str, &Search); 2],
    metric: impl Fn(&super::run::StartMetrics) -> f64,
) -> Panel {
    let mut p = panel(title, "idle speed (r/min)", y, Vec::new());
    for (name, s) in searches {
        let xs: Vec<f64> = s.points.iter().map(|q| q.idle_rpm).collect();
        let ys: Vec<f64> = s.points.iter().map(|q| metric(&q.metrics)).collect();
        p.series.push(Series::new(name, &xs, &ys));
        if let Some(knee) = s.creep_from {
            if let Some(q) = s.points.iter().find(|q| q.idle_rpm == knee) {
                p.markers.push(Marker {
                    at: (knee, metric(&q.metrics)),
                    note: format!("creeps from {knee} r/min ({name})"),
                });
            }
        }
    }
    p
}

/// Fig. 7: lock-up current and max jerk against the idle speed (vehicle).
pub fn fig7(v: &VehicleStudy) -> Figure {
    let searches = [
        ("ideal clutch", &v.sweep),
        ("finite engagement", &v.sweep_slipping),
    ];
    Figure {
        name: "fig7".into(),
        title: "Fig. 7: current at lock-up and max jerk against the idle speed (vehicle)".into(),
        columns: 2,
        panels: vec![
            sweep_panel(
                "(a) armature current at lock-up",
                "i* (p.u.)",
                searches,
                |m| m.lockup_current_pu.unwrap_or(0.0),
            ),
            sweep_panel("(b) max jerk", "jerk (p.u. of 10 m/s³)", searches, |m| {
                m.max_jerk / JERK_BASE
            }),
            sweep_panel("(c) peak armature current", "i* (p.u.)", searches, |m| {
                m.peak_current_pu
            }),
        ],
    }
}

/// Fig. 11: peak current and max jerk against the idle speed (rig).
pub fn fig11(r: &RigStudy) -> Figure {
    let searches = [
        ("ideal clutch", &r.sweep),
        ("finite engagement", &r.sweep_slipping),
    ];
    Figure {
        name: "fig11".into(),
        title: "Fig. 11: peak current and max jerk against the idle speed (rig)".into(),
        columns: 2,
        panels: vec![
            sweep_panel("(a) peak armature current", "i* (p.u.)", searches, |m| {
                m.peak_current_pu
            }),
            sweep_panel("(b) max jerk", "jerk (rad/s³)", searches, |m| m.max_jerk),
        ],
    }
}

/// Figs. 12 and 13: one clutch start of the rig.
fn rig_start_figure(name: &str, title: &str, r: &RigStudy, run: &StartRun) -> Figure {
    let paths = rig::paths();
    let p = &r.params;
    let (from, to) = (0.0, p.stop);
    Figure {
        name: name.into(),
        title: title.into(),
        columns: 2,
        panels: vec![
            panel(
                "(a) angular speed",
                TIME,
                "n (r/min)",
                vec![
                    speed_series(run, &paths.motor_speed, "driving motor", from, to),
                    speed_series(run, &paths.load_speed, "loading motor", from, to),
                ],
            ),
            panel(
                "(b) armature current",
                TIME,
                "i* (p.u.)",
                vec![current_series(run, &paths, p.rated_current, from, to)],
            ),
        ],
    }
}

/// Fig. 12: idling at 22 r/min, the load falls back to rest.
pub fn fig12(r: &RigStudy) -> Figure {
    rig_start_figure(
        "fig12",
        "Fig. 12: rig, clutch start idling at 22 r/min (steady load 6 N·m)",
        r,
        &r.idle_22,
    )
}

/// Fig. 13: idling at 32 r/min, the load creeps.
pub fn fig13(r: &RigStudy) -> Figure {
    rig_start_figure(
        "fig13",
        "Fig. 13: rig, clutch start idling at 32 r/min",
        r,
        &r.idle_32,
    )
}

/// Fig. 14: direct vs clutch start of the rig.
pub fn fig14(r: &RigStudy) -> Figure {
    let paths = rig::paths();
    let p = &r.params;
    Comparison {
        name: "fig14",
        title: "Fig. 14: rig, direct start vs clutch start at 32 r/min (same load)",
        runs: [&r.direct, &r.idle_32],
        paths: &paths,
        radius: 1.0,
        rated_current: p.rated_current,
        jerk_base: 1.0,
        window: (0.0, p.stop),
        speeds: &[(&paths.load_speed, "load")],
    }
    .figure()
}

/// Every figure of the study.
pub fn all(s: &Study) -> Vec<Figure> {
    vec![
        fig5(&s.vehicle),
        fig6(&s.vehicle),
        fig7(&s.vehicle),
        fig11(&s.rig),
        fig12(&s.rig),
        fig13(&s.rig),
        fig14(&s.rig),
    ]
}
