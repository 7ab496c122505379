//! No panic on any wiring of the library: random instances of the library's components, with
//! random and invalid parameter values (NaN, ±∞, negative, 0, extreme), wired at random
//! connectors (or as random drivetrains, so that more of them are complete), either fail to
//! build with a typed error or build; every model that builds is simulated for a short time
//! (sometimes with a parameter set anew, or another output grid) and either runs or stops with
//! a typed error. Every error has a message. Deterministic (a fixed xorshift seed); should a
//! model panic, the test prints how it was built.

use std::fmt::Write as _;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};

use clutchwork_components::controllers::{IdleSpeedController, PI};
use clutchwork_components::electrical::{
    AirGapDc, Capacitor, CurrentSource, DcPmMachine, DcSeMachine, Emf, Ground, IdealSwitch,
    Inductor, Resistor, VoltageSource,
};
use clutchwork_components::friction::{
    BearingFriction, Brake, Clutch, FrictionLaw, IdealClutch, OneWayClutch, RollingResistance,
};
use clutchwork_components::rotational::{
    AngleSensor, Damper, Fixed, IdealGear, Inertia, PowerSensor, SpeedSensor, SpeedSource, Spring,
    SpringDamper, TorqueSensor, TorqueSource,
};
use clutchwork_components::signals::{
    Add, BooleanSchedule, Constant, Gain, Limiter, Ramp, Sine, Step, TimeTable,
};
use clutchwork_components::translational::{
    AerodynamicDrag, FixedTranslational, ForceSource, GradeForce, IdealWheel, Mass,
};
use clutchwork_core::{Causality, Component, Domain, HybridSystem, Model};
use clutchwork_solvers::{simulate_with, Method, OutputGrid, SimOptions};

/// xorshift64.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n - 1)
    }
    fn chance(&mut self, p: f64) -> bool {
        self.next_f64() < p
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
    /// A parameter value: mostly an ordinary positive one; one in eight is invalid for most
    /// parameters (NaN, ±∞, negative, 0), one in twenty extreme.
    fn value(&mut self) -> f64 {
        match self.below(40) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => -self.range(0.1, 10.0),
            4 => 0.0,
            5 => 1e-9,
            6 => 1e9,
            _ => self.range(0.1, 10.0),
        }
    }
    /// A value whose sign is free (speeds, offsets, times): mostly finite of either sign.
    fn signed(&mut self) -> f64 {
        if self.chance(0.1) {
            self.value()
        } else {
            self.range(-5.0, 5.0)
        }
    }
    fn values(&mut self, max_len: usize) -> Vec<f64> {
        let n = self.below(max_len + 1);
        let mut v: Vec<f64> = (0..n).map(|_| self.signed()).collect();
        if self.chance(0.7) {
            v.sort_by(f64::total_cmp);
        }
        v
    }
    fn law(&mut self) -> FrictionLaw {
        match self.below(4) {
            0 => FrictionLaw::Coulomb { mu: self.value() },
            1 => FrictionLaw::StaticKinetic {
                mu_static: self.value(),
                mu_kinetic: self.value(),
            },
            2 => FrictionLaw::Stribeck {
                static_: self.value(),
                kinetic: self.value(),
                w_s: self.value(),
                delta: if self.chance(0.8) { 1.0 } else { self.value() },
                viscous: if self.chance(0.7) { 0.0 } else { self.value() },
            },
            _ => {
                let n = 1 + self.below(3);
                let mut speeds: Vec<f64> =
                    (0..n).map(|k| k as f64 * self.range(0.5, 2.0)).collect();
                if self.chance(0.2) {
                    speeds[0] = self.value();
                }
                let values = (0..n + usize::from(self.chance(0.1)))
                    .map(|_| self.value())
                    .collect();
                FrictionLaw::Table { speeds, values }
            }
        }
    }
    fn peak(&mut self) -> f64 {
        if self.chance(0.7) {
            1.0
        } else {
            self.value()
        }
    }
}

const FLANGES_AB: &[&str] = &["flange_a", "flange_b"];
const ONE_PORT: &[&str] = &["p", "n"];

/// How many kinds [`add_kind`] knows.
const KINDS: usize = 43;
/// Kinds with two rotational flanges `flange_a`, `flange_b`: inertia, spring, damper,
/// spring-damper, gear, clutch, brake, ideal clutch, bearing friction, one-way clutch, torque
/// and power sensors.
const TWO_FLANGE: &[usize] = &[0, 4, 5, 6, 7, 8, 9, 10, 11, 12, 20, 21];
/// Kinds that drive a drivetrain at `flange` (or an inertia's `flange_b`): inertia, torque
/// source, speed source, DC machine.
const DRIVERS: &[usize] = &[0, 13, 15, 31];

/// Adds a library component of kind `kind` (`0..KINDS`) under `name`, with random
/// parameters; returns its description (type and parameters) and its connectors.
fn add_kind(
    m: &mut Model,
    name: &str,
    kind: usize,
    rng: &mut Rng,
) -> (String, &'static [&'static str], Result<(), String>) {
    fn go(
        m: &mut Model,
        name: &str,
        c: impl Component + std::fmt::Debug,
        connectors: &'static [&'static str],
    ) -> (String, &'static [&'static str], Result<(), String>) {
        let desc = format!("{c:?}");
        let r = m.add(name, c).map(drop).map_err(|e| e.to_string());
        (desc, connectors, r)
    }
    match kind {
        0..=3 => go(
            m,
            name,
            Inertia {
                j: rng.value(),
                w0: rng.signed(),
                phi0: rng.signed(),
            },
            FLANGES_AB,
        ),
        4 => go(
            m,
            name,
            Spring {
                c: rng.value(),
                phi_rel0: rng.signed(),
            },
            FLANGES_AB,
        ),
        5 => go(m, name, Damper { d: rng.value() }, FLANGES_AB),
        6 => go(
            m,
            name,
            SpringDamper {
                c: rng.value(),
                d: rng.value(),
                phi_rel0: rng.signed(),
            },
            FLANGES_AB,
        ),
        7 => go(
            m,
            name,
            IdealGear {
                ratio: rng.signed(),
            },
            FLANGES_AB,
        ),
        8 => go(
            m,
            name,
            Clutch {
                fn_max: rng.value(),
                cgeo: rng.value(),
                peak: rng.peak(),
                law: rng.law(),
            },
            &["flange_a", "flange_b", "f_normalized"],
        ),
        9 => go(
            m,
            name,
            Brake {
                fn_max: rng.value(),
                cgeo: rng.value(),
                peak: rng.peak(),
                law: rng.law(),
            },
            &["flange_a", "flange_b", "support", "f_normalized"],
        ),
        10 => go(
            m,
            name,
            IdealClutch {
                capacity: rng.chance(0.5).then(|| rng.value()),
            },
            &["flange_a", "flange_b", "engaged"],
        ),
        11 => go(
            m,
            name,
            BearingFriction {
                peak: rng.peak(),
                law: rng.law(),
            },
            &["flange_a", "flange_b", "support"],
        ),
        12 => go(
            m,
            name,
            OneWayClutch {
                fn_max: rng.value(),
                cgeo: rng.value(),
                peak: rng.peak(),
                law: rng.law(),
            },
            &["flange_a", "flange_b", "f_normalized"],
        ),
        13 | 14 => go(m, name, TorqueSource, &["flange", "tau"]),
        15 => go(m, name, SpeedSource, &["flange", "w_ref"]),
        16 | 17 => go(m, name, Fixed, &["flange"]),
        18 => go(m, name, SpeedSensor, &["flange", "w"]),
        19 => go(
            m,
            name,
            AngleSensor { phi0: rng.signed() },
            &["flange", "phi"],
        ),
        20 => go(m, name, TorqueSensor, &["flange_a", "flange_b", "tau"]),
        21 => go(m, name, PowerSensor, &["flange_a", "flange_b", "power"]),
        22 => go(m, name, Resistor { r: rng.value() }, ONE_PORT),
        23 => go(
            m,
            name,
            Inductor {
                l: rng.value(),
                i0: rng.signed(),
            },
            ONE_PORT,
        ),
        24 => go(
            m,
            name,
            Capacitor {
                c: rng.value(),
                v0: rng.signed(),
            },
            ONE_PORT,
        ),
        25 | 26 => go(m, name, Ground, &["p"]),
        27 => go(m, name, VoltageSource, &["p", "n", "v"]),
        28 => go(m, name, CurrentSource, &["p", "n", "i"]),
        29 => go(
            m,
            name,
            IdealSwitch {
                r_on: rng.value(),
                g_off: rng.value(),
            },
            &["p", "n", "closed"],
        ),
        30 => go(m, name, Emf { k: rng.value() }, &["p", "n", "flange"]),
        31 => go(
            m,
            name,
            DcPmMachine {
                r_a: rng.value(),
                l_a: rng.value(),
                k: rng.value(),
                j_r: rng.value(),
                w0: rng.signed(),
            },
            &["p", "n", "flange"],
        ),
        32 => go(
            m,
            name,
            DcSeMachine {
                r_a: rng.value(),
                l_a: rng.value(),
                r_f: rng.value(),
                l_f: rng.value(),
                k_f: rng.value(),
                j_r: rng.value(),
                w0: rng.signed(),
                i_f0: rng.signed(),
            },
            &["p", "n", "fp", "fn", "flange"],
        ),
        33 => go(
            m,
            name,
            AirGapDc { k_f: rng.value() },
            &["p", "n", "fp", "fn", "flange"],
        ),
        34 | 35 => go(m, name, Constant { k: rng.signed() }, &["y"]),
        36 => go(
            m,
            name,
            Step {
                height: rng.signed(),
                offset: rng.signed(),
                start: rng.signed() * 0.01,
            },
            &["y"],
        ),
        37 => match rng.below(3) {
            0 => go(
                m,
                name,
                Ramp {
                    height: rng.signed(),
                    duration: rng.signed() * 0.01,
                    offset: rng.signed(),
                    start: rng.signed() * 0.01,
                },
                &["y"],
            ),
            1 => go(
                m,
                name,
                Sine {
                    amplitude: rng.signed(),
                    frequency: rng.signed() * 10.0,
                    phase: rng.signed(),
                    offset: rng.signed(),
                    start: rng.signed() * 0.01,
                },
                &["y"],
            ),
            _ => {
                let times: Vec<f64> = rng.values(4).iter().map(|t| t * 0.01).collect();
                let values = if rng.chance(0.8) {
                    (0..times.len()).map(|_| rng.signed()).collect()
                } else {
                    rng.values(4)
                };
                go(m, name, TimeTable { times, values }, &["y"])
            }
        },
        38 => {
            let times = rng.values(3).iter().map(|t| t.abs() * 0.01).collect();
            go(
                m,
                name,
                BooleanSchedule {
                    initial: rng.chance(0.5),
                    times,
                },
                &["y"],
            )
        }
        39 => match rng.below(3) {
            0 => go(m, name, Gain { k: rng.signed() }, &["u", "y"]),
            1 => go(
                m,
                name,
                Add {
                    k1: rng.signed(),
                    k2: rng.signed(),
                },
                &["u1", "u2", "y"],
            ),
            _ => go(
                m,
                name,
                Limiter {
                    min: rng.signed(),
                    max: rng.signed(),
                },
                &["u", "y"],
            ),
        },
        40 => {
            if rng.chance(0.5) {
                go(
                    m,
                    name,
                    PI {
                        kp: rng.value(),
                        ti: rng.value(),
                        y_min: rng.signed(),
                        y_max: rng.signed(),
                        y0: rng.signed(),
                    },
                    &["u_s", "u_m", "y"],
                )
            } else {
                go(
                    m,
                    name,
                    IdleSpeedController {
                        w_set: rng.value(),
                        kp: rng.value(),
                        ti: rng.value(),
                        u_max: rng.value(),
                    },
                    &["w", "u"],
                )
            }
        }
        41 => match rng.below(3) {
            0 => go(
                m,
                name,
                Mass {
                    m: rng.value(),
                    v0: rng.signed(),
                    s0: rng.signed(),
                },
                FLANGES_AB,
            ),
            1 => go(m, name, FixedTranslational, &["flange"]),
            _ => go(m, name, ForceSource, &["flange", "f"]),
        },
        _ => match rng.below(4) {
            0 => go(
                m,
                name,
                IdealWheel {
                    radius: rng.value(),
                },
                FLANGES_AB,
            ),
            1 => go(
                m,
                name,
                RollingResistance {
                    mass: rng.value(),
                    g: rng.value(),
                    f_static: rng.value(),
                    f_dynamic: rng.value(),
                    grade: rng.signed() * 0.1,
                },
                &["flange"],
            ),
            2 => go(
                m,
                name,
                GradeForce {
                    mass: rng.value(),
                    grade: rng.signed() * 0.1,
                    g: rng.value(),
                },
                &["flange"],
            ),
            _ => go(
                m,
                name,
                AerodynamicDrag {
                    rho: rng.value(),
                    cd: rng.value(),
                    area: rng.value(),
                },
                &["flange"],
            ),
        },
    }
}

/// Connector names no component has, or that are malformed.
const WRONG_CONNECTORS: &[&str] = &["flange_c", "pin", "x", "", "y.z", "flange_a "];

fn check_message(what: &str, message: &str, model: &str) {
    assert!(
        !message.trim().is_empty(),
        "{what} with an empty message; model:\n{model}"
    );
}

#[derive(Default, Debug)]
struct Tally {
    add_errors: usize,
    connect_errors: usize,
    build_errors: usize,
    run_errors: usize,
    runs: usize,
    events: usize,
}

/// A random model being built, with the log that describes it should anything panic.
struct Builder<'a> {
    m: Model,
    rng: &'a mut Rng,
    tally: &'a mut Tally,
    desc: &'a mut String,
    /// The parts added, with their connectors.
    parts: Vec<(String, &'static [&'static str])>,
    /// Connectors joined so far.
    connected: Vec<String>,
}

impl Builder<'_> {
    fn add(&mut self, name: &str, kind: usize) -> bool {
        let (what, connectors, r) = add_kind(&mut self.m, name, kind, self.rng);
        let _ = writeln!(self.desc, "add {name:?} {what} -> {r:?}");
        match r {
            Ok(()) => {
                self.parts.push((name.to_string(), connectors));
                true
            }
            Err(e) => {
                check_message("an add error", &e, self.desc);
                self.tally.add_errors += 1;
                false
            }
        }
    }

    fn connect(&mut self, a: &str, b: &str) {
        let r = self.m.connect(a, b).map_err(|e| e.to_string());
        let _ = writeln!(self.desc, "connect {a:?} {b:?} -> {r:?}");
        match r {
            Ok(()) => self.connected.extend([a.to_string(), b.to_string()]),
            Err(e) => {
                check_message("a connect error", &e, self.desc);
                self.tally.connect_errors += 1;
            }
        }
    }

    /// Every connector of the parts, with its domain and causality.
    fn connectors(&self) -> Vec<(String, Domain, Causality)> {
        let mut all = Vec::new();
        for (name, connectors) in &self.parts {
            for c in connectors.iter() {
                let path = format!("{name}.{c}");
                let info = self
                    .m
                    .connector(&path)
                    .unwrap_or_else(|e| panic!("the test's list of connectors is wrong: {e}"));
                all.push((path, info.domain, info.causality));
            }
        }
        all
    }

    /// Random parts of any kind, joined at random: half the time as a chain (each part to
    /// the next at a pair of physical connectors of one domain), then at random connectors,
    /// mostly of one domain (signals from an output to an input), sometimes anything,
    /// across domains or to a connector that does not exist.
    fn random(&mut self) {
        let n = 1 + self.rng.below(7);
        for k in 0..n {
            let name = match self.rng.below(40) {
                0 => "bad name".to_string(),
                1 => String::new(),
                2 => "c0".to_string(), // possibly a duplicate
                _ => format!("c{k}"),
            };
            let kind = self.rng.below(KINDS);
            self.add(&name, kind);
        }
        let all = self.connectors();
        if all.is_empty() {
            return;
        }
        if self.rng.chance(0.5) {
            let names: Vec<String> = self.parts.iter().map(|(n, _)| n.clone()).collect();
            for w in names.windows(2) {
                let side = |name: &str| {
                    all.iter()
                        .filter(|(p, _, c)| {
                            *c == Causality::Acausal && p.split('.').next() == Some(name)
                        })
                        .collect::<Vec<_>>()
                };
                let (left, right) = (side(&w[0]), side(&w[1]));
                let pairs: Vec<(String, String)> = left
                    .iter()
                    .flat_map(|(a, da, _)| {
                        right
                            .iter()
                            .filter(move |(_, db, _)| db == da)
                            .map(move |(b, _, _)| (a.clone(), b.clone()))
                    })
                    .collect();
                if !pairs.is_empty() {
                    let (a, b) = self.rng.pick(&pairs).clone();
                    self.connect(&a, &b);
                }
            }
        }
        for _ in 0..self.rng.below(2 * n + 2) {
            let (a, domain, causality) = self.rng.pick(&all).clone();
            let b = if self.rng.chance(0.8) {
                let wanted = match causality {
                    Causality::Acausal => Causality::Acausal,
                    Causality::Input => Causality::Output,
                    Causality::Output => Causality::Input,
                };
                let same: Vec<&String> = all
                    .iter()
                    .filter(|(p, d, c)| *d == domain && *p != a && *c == wanted)
                    .map(|(p, _, _)| p)
                    .collect();
                if same.is_empty() {
                    continue;
                }
                self.rng.pick(&same).to_string()
            } else if self.rng.chance(0.7) {
                self.rng.pick(&all).0.clone()
            } else {
                let name = self.rng.pick(&self.parts).0.clone();
                format!("{name}.{}", self.rng.pick(WRONG_CONNECTORS))
            };
            self.connect(&a, &b);
        }
    }

    /// A drivetrain: a driver (an inertia, a torque or speed source, or a DC machine on a
    /// voltage source), up to four two-flange elements in series (brakes and bearings held
    /// by a support of their own), and an inertia, a fixed flange or nothing at the end.
    /// Parameters stay random, so many are still invalid or ill-posed.
    fn drivetrain(&mut self) {
        let driver = *self.rng.pick(DRIVERS);
        let mut end = if self.add("driver", driver) {
            Some(
                if driver == 0 {
                    "driver.flange_b"
                } else {
                    "driver.flange"
                }
                .to_string(),
            )
        } else {
            None
        };
        if driver == 31 {
            self.add("supply", 27);
            self.add("ground", 25);
            self.connect("supply.p", "driver.p");
            self.connect("driver.n", "ground.p");
            self.connect("supply.n", "ground.p");
        }
        for k in 0..self.rng.below(5) {
            let kind = *self.rng.pick(TWO_FLANGE);
            let name = format!("e{k}");
            if !self.add(&name, kind) {
                continue;
            }
            if let Some(prev) = &end {
                let prev = prev.clone();
                self.connect(&prev, &format!("{name}.flange_a"));
            }
            if kind == 9 || kind == 11 {
                let support = format!("support{k}");
                if self.add(&support, 16) {
                    self.connect(&format!("{name}.support"), &format!("{support}.flange"));
                }
            }
            end = Some(format!("{name}.flange_b"));
        }
        let load = match self.rng.below(3) {
            0 => Some(0),
            1 => Some(16),
            _ => None,
        };
        if let (Some(kind), Some(prev)) = (load, end) {
            if self.add("load", kind) {
                let at = if kind == 0 {
                    "load.flange_a"
                } else {
                    "load.flange"
                };
                self.connect(&prev, at);
            }
        }
    }

    /// Feeds most open inputs from a source of their own, and a few connected ones (which
    /// makes a signal with two sources).
    fn feed(&mut self) {
        let inputs: Vec<(String, bool)> = self
            .connectors()
            .into_iter()
            .filter(|(_, _, c)| *c == Causality::Input)
            .map(|(p, d, _)| (p, d == Domain::Boolean))
            .collect();
        for (k, (input, boolean)) in inputs.into_iter().enumerate() {
            let open = !self.connected.contains(&input);
            if !self.rng.chance(if open { 0.95 } else { 0.1 }) {
                continue;
            }
            let rng = &mut *self.rng;
            let source = format!("src{k}");
            let added = if boolean {
                let times = vec![rng.range(0.0, 0.05)];
                self.m.add(
                    &source,
                    BooleanSchedule {
                        initial: rng.chance(0.5),
                        times,
                    },
                )
            } else if rng.chance(0.5) {
                self.m.add(
                    &source,
                    Constant {
                        k: rng.range(-2.0, 2.0),
                    },
                )
            } else {
                self.m.add(
                    &source,
                    Step {
                        height: rng.range(-2.0, 2.0),
                        offset: rng.range(-2.0, 2.0),
                        start: rng.range(0.0, 0.05),
                    },
                )
            };
            let r = added
                .and_then(|_| self.m.connect(&format!("{source}.y"), &input))
                .map_err(|e| e.to_string());
            let _ = writeln!(self.desc, "feed {input} from {source} -> {r:?}");
            if let Err(e) = r {
                check_message("a feed error", &e, self.desc);
            }
        }
    }
}

/// Builds, and if it builds simulates, one random model, logging it to `desc`.
fn one_model(rng: &mut Rng, tally: &mut Tally, desc: &mut String) {
    let mut b = Builder {
        m: Model::new("random"),
        rng,
        tally,
        desc,
        parts: Vec::new(),
        connected: Vec::new(),
    };
    if b.rng.chance(0.4) {
        b.drivetrain();
    } else {
        b.random();
    }
    b.feed();
    let Builder {
        m,
        rng,
        tally,
        desc,
        ..
    } = b;
    finish(m, rng, tally, desc)
}

/// Builds the model and, if it builds, simulates it.
fn finish(m: Model, rng: &mut Rng, tally: &mut Tally, desc: &mut String) {
    let sys = match HybridSystem::new(m) {
        Ok(sys) => sys,
        Err(e) => {
            let _ = writeln!(desc, "build: {e}");
            check_message("a build error", &e.to_string(), desc);
            tally.build_errors += 1;
            return;
        }
    };
    let method = *rng.pick(&[Method::Bdf, Method::Esdirk34, Method::TrBdf2]);
    let mut opts = SimOptions::until(0.05).every(0.01).method(method);
    // A budget keeps the stiff random models (1e9 stiffness against 1e-9 inertia) fast.
    opts.max_steps = 3000;
    opts.max_events = 200;
    // Sometimes other output grids, possibly invalid.
    match rng.below(10) {
        0 => opts.output = OutputGrid::EventsOnly,
        1 => opts.output = OutputGrid::Times(rng.values(4).iter().map(|t| t * 0.01).collect()),
        _ => {}
    }
    // Sometimes a parameter set anew for the run, possibly to an invalid value.
    let mut p = sys.model().param_values();
    if !p.is_empty() && rng.chance(0.25) {
        let i = rng.below(p.len());
        p[i] = rng.value();
        let _ = writeln!(desc, "set {} = {}", sys.model().params()[i].path, p[i]);
    }
    let _ = writeln!(desc, "simulate with {method:?}, output {:?}", opts.output);
    match simulate_with(&sys, &p, &opts) {
        Ok(res) => {
            tally.runs += 1;
            tally.events += res.events.len();
            assert!(
                res.time.windows(2).all(|w| w[0] <= w[1]),
                "unordered output times; model:\n{desc}"
            );
            assert!(
                res.columns.iter().all(|c| c.len() == res.time.len()),
                "ragged columns; model:\n{desc}"
            );
        }
        Err(e) => {
            let _ = writeln!(desc, "run: {e}");
            check_message("a simulation error", &e.to_string(), desc);
            tally.run_errors += 1;
        }
    }
}

/// How many random models (about 0.1 ms each with the dev profile).
const MODELS: usize = 3000;

#[test]
fn random_library_models_never_panic() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut tally = Tally::default();
    for k in 0..MODELS {
        let mut desc = String::new();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            one_model(&mut rng, &mut tally, &mut desc)
        }));
        if let Err(panic) = outcome {
            eprintln!("model {k} panicked:\n{desc}");
            resume_unwind(panic);
        }
    }
    eprintln!("{tally:?}");
    // Every outcome occurs, so neither the errors nor the runs are vacuous.
    assert!(
        tally.add_errors > 0
            && tally.connect_errors > 0
            && tally.build_errors > 0
            && tally.run_errors > 0
            && tally.runs > 0
            && tally.events > 0,
        "{tally:?}"
    );
}
