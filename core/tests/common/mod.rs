//! Small test components for core's tests (the real library lives in clutchwork-components).
#![allow(dead_code)]

use clutchwork_core::compile::tape::{InputLayout, Tape, TapeArgs, TapeWorkspace};
use clutchwork_core::inspect::eval;
use clutchwork_core::model::Check;
use clutchwork_core::{
    der, Component, Condition, Domain, Expr, HybridSystem, Model, ModelError, Scope,
};

/// Every variable's value in mode `d` at time `t` and states `x` (the model's parameters at
/// their defaults), then each state's derivative: the compiled mode's `values` tape.
pub fn mode_values(sys: &HybridSystem, d: &[u32], t: f64, x: &[f64]) -> Vec<f64> {
    let mode = sys.mode(d).unwrap_or_else(|e| panic!("{e}"));
    let mut out = vec![0.0; mode.values.n_outputs()];
    let args = TapeArgs {
        t,
        x,
        dx: &[],
        p: &sys.model().param_values(),
        d,
    };
    mode.values
        .eval_into(&args, &mut mode.values.workspace(), &mut out)
        .unwrap();
    out
}

/// J·der(w) = flange_a.tau + flange_b.tau.
pub struct Inertia {
    pub j: f64,
    pub w0: f64,
}

impl Component for Inertia {
    fn type_name(&self) -> &'static str {
        "Inertia"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let j = s.param("J", self.j, "kg.m2", Check::Positive)?;
        let w = s.var_start("w", "rad/s", self.w0)?;
        let a = s.port_on("flange_a", Domain::Rotational, &w)?;
        let b = s.port_on("flange_b", Domain::Rotational, &w)?;
        s.eq(&j * der(&w), a.tau() + b.tau())?;
        s.energy(0.5 * &j * &w * &w);
        Ok(())
    }
}

/// A clutch that is open or locked, switched by a parameter-free schedule: locks at `t_lock`.
pub struct Clutch {
    pub t_lock: f64,
    pub initially_locked: bool,
}

impl Component for Clutch {
    fn type_name(&self) -> &'static str {
        "Clutch"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        let tau = s.var("tau", "N.m")?;
        let mode = s.modes(
            "mode",
            &["open", "locked"],
            u32::from(self.initially_locked),
        )?;
        s.eq(b.tau(), &tau)?;
        s.eq(a.tau(), -&tau)?;
        s.eq_in(mode.is(&[0]), &tau, 0.0)?;
        s.constraint_in(mode.is(&[1]), b.w() - a.w())?;
        let cmd = s.time_table("command", vec![self.t_lock, self.t_lock], vec![0.0, 1.0])?;
        s.transition(mode, &[0], 1, Condition::gt(cmd - 0.5), "open -> locked")?;
        Ok(())
    }
}

/// A brake that is stuck (w = 0) from the start.
pub struct StuckBrake;

impl Component for StuckBrake {
    fn type_name(&self) -> &'static str {
        "StuckBrake"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        let mode = s.modes("mode", &["stuck"], 0)?;
        s.constraint_in(mode.is(&[0]), f.w().clone())?;
        Ok(())
    }
}

/// A bearing held at rest by static friction (a holding constraint on its flange's speed,
/// kept by a bounded torque): modes `stuck`, `forward`, `backward`.
pub struct HeldBearing;

impl Component for HeldBearing {
    fn type_name(&self) -> &'static str {
        "HeldBearing"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        let tau = s.var("tau", "N.m")?;
        let mode = s.modes("mode", &["stuck", "forward", "backward"], 0)?;
        s.eq(f.tau(), &tau)?;
        s.holding_constraint_in(mode.is(&[0]), f.w().clone(), &tau, mode, 1, 2)?;
        s.eq_in(mode.is(&[1]), &tau, -1.0)?;
        s.eq_in(mode.is(&[2]), &tau, 1.0)
    }
}

/// Prescribes the speed of its flange: w = w0 + slope·t.
pub struct Speed {
    pub w0: f64,
    pub slope: f64,
}

impl Component for Speed {
    fn type_name(&self) -> &'static str {
        "Speed"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        s.constraint(f.w() - (self.w0 + self.slope * Expr::time()))?;
        Ok(())
    }
}

/// Drives its flange with a constant torque: flange.tau = −tau.
pub struct Torque {
    pub tau: f64,
}

impl Component for Torque {
    fn type_name(&self) -> &'static str {
        "Torque"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let tau = s.param("tau", self.tau, "N.m", Check::Finite)?;
        let f = s.flange("flange")?;
        s.eq(f.tau(), -tau)
    }
}

/// v(p) = v(n); an electrical ground pin: v = 0.
pub struct Ground;

impl Component for Ground {
    fn type_name(&self) -> &'static str {
        "Ground"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let p = s.pin("p")?;
        s.eq(p.across.clone(), 0.0)?;
        Ok(())
    }
}

/// Two-pin helper: returns (p, n, v = p.v − n.v, i = p.i) with p.i + n.i = 0.
fn two_pin(s: &mut Scope) -> Result<(Expr, Expr), ModelError> {
    let p = s.pin("p")?;
    let n = s.pin("n")?;
    let v = s.var("v", "V")?;
    let i = s.var("i", "A")?;
    s.eq(&v, p.across.clone() - n.across.clone())?;
    s.eq(&i, p.through.clone())?;
    s.eq(p.through.clone() + n.through.clone(), 0.0)?;
    Ok((v, i))
}

pub struct Resistor {
    pub r: f64,
}

impl Component for Resistor {
    fn type_name(&self) -> &'static str {
        "Resistor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r = s.param("R", self.r, "Ohm", Check::NonNegative)?;
        let (v, i) = two_pin(s)?;
        s.eq(v, r * i)
    }
}

pub struct Inductor {
    pub l: f64,
}

impl Component for Inductor {
    fn type_name(&self) -> &'static str {
        "Inductor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let l = s.param("L", self.l, "H", Check::Positive)?;
        let (v, i) = two_pin(s)?;
        s.energy(0.5 * &l * &i * &i);
        s.eq(v, l * der(&i))
    }
}

pub struct VoltageSource {
    pub v: f64,
}

impl Component for VoltageSource {
    fn type_name(&self) -> &'static str {
        "VoltageSource"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let v0 = s.param("V", self.v, "V", Check::Finite)?;
        let (v, _) = two_pin(s)?;
        s.eq(v, v0)
    }
}

/// Electromotive force: v = k·w, flange.tau = −k·i.
pub struct Emf {
    pub k: f64,
}

impl Component for Emf {
    fn type_name(&self) -> &'static str {
        "Emf"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, "V.s/rad", Check::Positive)?;
        let (v, i) = two_pin(s)?;
        let f = s.flange("flange")?;
        s.eq(&v, &k * f.w())?;
        s.eq(f.tau(), -(k * i))
    }
}

/// Source, armature resistance and inductance, EMF, motor inertia, clutch and wheel inertia:
/// the motor–inertia–clutch–inertia drive the core tests flatten.
pub fn drive(clutch_locked: bool) -> Model {
    let mut m = Model::new("drive");
    m.add("source", VoltageSource { v: 12.0 }).unwrap();
    m.add("ra", Resistor { r: 0.05 }).unwrap();
    m.add("la", Inductor { l: 1e-3 }).unwrap();
    m.add("emf", Emf { k: 1.0 }).unwrap();
    m.add("ground", Ground).unwrap();
    m.add("motor", Inertia { j: 0.5, w0: 3.0 }).unwrap();
    m.add(
        "clutch",
        Clutch {
            t_lock: 1.0,
            initially_locked: clutch_locked,
        },
    )
    .unwrap();
    m.add("wheel", Inertia { j: 90.0, w0: 0.0 }).unwrap();
    for (a, b) in [
        ("source.p", "ra.p"),
        ("ra.n", "la.p"),
        ("la.n", "emf.p"),
        ("emf.n", "source.n"),
        ("source.n", "ground.p"),
        ("emf.flange", "motor.flange_a"),
        ("motor.flange_b", "clutch.flange_a"),
        ("clutch.flange_b", "wheel.flange_a"),
    ] {
        m.connect(a, b).unwrap();
    }
    m
}

/// A tiny deterministic random number generator for property-style tests.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// Evaluates `tape` (compiled from `outputs` against `layout`) at `args` and asserts that
/// every output equals the reference tree walk to the bit; `at` names the point in failures.
pub fn assert_tape_matches_tree(
    tape: &Tape,
    ws: &mut TapeWorkspace,
    outputs: &[Expr],
    layout: &InputLayout,
    args: &TapeArgs,
    at: &str,
) {
    let mut out = vec![0.0; outputs.len()];
    tape.eval_into(args, ws, &mut out).unwrap();
    for (k, e) in outputs.iter().enumerate() {
        let tree = eval(e, layout, args).unwrap();
        assert_eq!(
            out[k].to_bits(),
            tree.to_bits(),
            "output {k} at {at}: tape {} vs tree {tree}",
            out[k]
        );
    }
}
