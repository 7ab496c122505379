//! Electrical (analog) components and DC machines.
//!
//! Sign conventions as in the Modelica Standard Library: a pin's current `i` is positive into
//! the component. A two-pin component (a one-port) has pins `p` and `n`, voltage
//! `v = p.v − n.v` and current `i = p.i = −n.i` flowing from `p` through it to `n`, so `v·i`
//! is the power it takes in. Connecting pins makes their potentials equal and their currents
//! sum to zero; every circuit needs a [`Ground`].
//!
//! The machines are subsystems built from the parts here and in
//! [`rotational`](crate::rotational), so their inner variables have paths such as
//! `motor.la.i` (armature current), `motor.emf.tau` (electrical torque) and `motor.rotor.w`.

use clutchwork_core::model::table::Table1d;
use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Condition, Domain, Expr, ModelError, Order, Scope};
use serde::{Deserialize, Serialize};

use crate::interfaces::{checked, one_port, pins, OnePort};
use crate::rotational::Inertia;

/// The electromechanical coupling of a DC air gap with flux linkage `flux` (V·s/rad) on the
/// armature one-port: `v = flux·w`, `tau = flux·i`, `flange.tau = −tau` (the stator is the
/// fixed support). Declares the flange `flange` and the electrical torque `tau`.
fn air_gap(s: &mut Scope, flux: &Expr, armature: &OnePort) -> Result<(), ModelError> {
    let flange = s.flange("flange")?;
    let tau = s.var("tau", "N.m")?;
    s.eq(&armature.v, flux * flange.w())?;
    s.eq(&tau, flux * &armature.i)?;
    s.eq(flange.tau(), -tau)
}

/// The reference potential: `p.v = 0` (its pin takes whatever current the circuit returns).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Ground;

impl Component for Ground {
    fn type_name(&self) -> &'static str {
        "Ground"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let p = s.pin("p")?;
        s.eq(p.v().clone(), 0.0)
    }
}

/// An ideal linear resistor: `v = R·i`. `r` must be positive (a short circuit is a plain
/// connection).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Resistor {
    /// Resistance (Ω).
    #[serde(rename = "R")]
    pub r: f64,
}

impl Default for Resistor {
    /// `R = 1 Ω` (the Modelica library's default).
    fn default() -> Self {
        Resistor { r: 1.0 }
    }
}

impl Component for Resistor {
    fn type_name(&self) -> &'static str {
        "Resistor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r = s.param("R", self.r, "Ohm", Check::Positive)?;
        let port = one_port(s)?;
        s.dissipation(&port.v * &port.i);
        s.eq(port.v, r * port.i)
    }
}

/// A resistor that heats up (MSL `HeatingResistor`): `v = R·i` with
/// `R = R_ref·(1 + alpha·(heat_port.T − T_ref))`, and what it dissipates, `v·i`, leaves
/// through its heat port: `heat_port.Q_flow = −v·i`. Connect the heat port to a
/// [`HeatCapacitor`](crate::thermal::HeatCapacitor) (a winding) and on through a conductor to
/// the surroundings. `R_ref` must be positive and `T_ref` positive (K); the resistance
/// itself is not checked during a run, so keep `alpha·(T − T_ref)` above −1.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeatingResistor {
    /// The resistance at the reference temperature (Ω).
    #[serde(rename = "R_ref")]
    pub r_ref: f64,
    /// The reference temperature (K).
    #[serde(rename = "T_ref")]
    pub t_ref: f64,
    /// The temperature coefficient of the resistance (1/K): copper's is 3.9e-3.
    pub alpha: f64,
}

impl Default for HeatingResistor {
    /// 1 Ω at 20 °C (293.15 K), copper's coefficient.
    fn default() -> Self {
        HeatingResistor {
            r_ref: 1.0,
            t_ref: 293.15,
            alpha: 3.9e-3,
        }
    }
}

impl Component for HeatingResistor {
    fn type_name(&self) -> &'static str {
        "HeatingResistor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r_ref = s.param("R_ref", self.r_ref, "Ohm", Check::Positive)?;
        let t_ref = s.param("T_ref", self.t_ref, "K", Check::Positive)?;
        let alpha = s.param("alpha", self.alpha, "1/K", Check::Finite)?;
        let port = one_port(s)?;
        let heat = s.port("heat_port", Domain::Thermal)?;
        let r = s.var("R", "Ohm")?;
        s.eq(&r, r_ref * (1.0 + alpha * (heat.temperature() - t_ref)))?;
        s.eq(heat.heat_flow().clone(), -(&port.v * &port.i))?;
        s.eq(port.v, r * port.i)
    }
}

/// An ideal linear inductor: `v = L·der(i)`, `i(0) = i0`. Stores `½·L·i²`. `l` must be
/// positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Inductor {
    /// Inductance (H).
    #[serde(rename = "L")]
    pub l: f64,
    /// Initial current (A).
    pub i0: f64,
}

impl Default for Inductor {
    /// `L = 1 H` (the Modelica library's default), starting without current.
    fn default() -> Self {
        Inductor { l: 1.0, i0: 0.0 }
    }
}

impl Component for Inductor {
    fn type_name(&self) -> &'static str {
        "Inductor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let l = s.param("L", self.l, "H", Check::Positive)?;
        let i0 = s.param("i0", self.i0, "A", Check::Finite)?;
        let port = one_port(s)?;
        s.set_start(&port.i, i0)?;
        s.energy(0.5 * &l * &port.i * &port.i);
        s.eq(port.v, l * der(&port.i))
    }
}

/// An ideal linear capacitor: `i = C·der(v)`, `v(0) = v0`. Stores `½·C·v²`. `c` must be
/// positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Capacitor {
    /// Capacitance (F).
    #[serde(rename = "C")]
    pub c: f64,
    /// Initial voltage (V).
    pub v0: f64,
}

impl Default for Capacitor {
    /// `C = 1 F` (the Modelica library's default), starting uncharged.
    fn default() -> Self {
        Capacitor { c: 1.0, v0: 0.0 }
    }
}

impl Component for Capacitor {
    fn type_name(&self) -> &'static str {
        "Capacitor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let c = s.param("C", self.c, "F", Check::Positive)?;
        let v0 = s.param("v0", self.v0, "V", Check::Finite)?;
        let port = one_port(s)?;
        s.set_start(&port.v, v0)?;
        s.energy(0.5 * &c * &port.v * &port.v);
        s.eq(port.i, c * der(&port.v))
    }
}

/// Imposes the real input `v` as its voltage: `p.v − n.v = v`; `i` is the current through it
/// from `p` to `n` (negative while it delivers power).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct VoltageSource;

impl Component for VoltageSource {
    fn type_name(&self) -> &'static str {
        "VoltageSource"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let v = s.input("v", Domain::Real)?;
        let i = s.var("i", "A")?;
        s.supply(-(&v * &i));
        pins(s, "p", "n", v, i).map(drop)
    }
}

/// Imposes the real input `i` as the current through it from `p` to `n`: `p.i = i`; `v` is
/// its voltage `p.v − n.v`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CurrentSource;

impl Component for CurrentSource {
    fn type_name(&self) -> &'static str {
        "CurrentSource"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let i = s.input("i", Domain::Real)?;
        let v = s.var("v", "V")?;
        s.supply(-(&v * &i));
        pins(s, "p", "n", v, i).map(drop)
    }
}

/// An ideal DC/DC converter, averaged over its switching and lossless (what an inverter's
/// DC link does to a DC motor): the output voltage follows the input `v_ref`, and the input
/// side draws what the output delivers.
///
/// Pins `p1`, `n1` (input, from a battery) and `p2`, `n2` (output, to the load), input
/// `v_ref` (V). Equations, with `v1 = p1.v − n1.v`, `i1 = p1.i`, `v2 = p2.v − n2.v`,
/// `i2 = p2.i` (currents into the converter): `p1.i + n1.i = 0`, `p2.i + n2.i = 0`,
/// `v2 = v_ref`, `v1·i1 + v2·i2 = 0`. It steps up or down alike; a real converter's limit
/// (`v2` within the battery's voltage for a step-down chopper) is the controller's to keep.
/// An input voltage of 0 leaves `i1` undetermined (the run stops there). Stores and loses
/// nothing.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct DcDcConverter;

impl Component for DcDcConverter {
    fn type_name(&self) -> &'static str {
        "DcDcConverter"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let v_ref = s.input("v_ref", Domain::Real)?;
        let (v1, i1) = (s.var("v1", "V")?, s.var("i1", "A")?);
        let (v2, i2) = (s.var("v2", "V")?, s.var("i2", "A")?);
        let input = pins(s, "p1", "n1", v1, i1)?;
        let output = pins(s, "p2", "n2", v2, i2)?;
        s.eq(&output.v, v_ref)?;
        s.eq(&input.v * &input.i + &output.v * &output.i, 0.0)
    }
}

/// Measures the current through it from `p` to `n` (MSL `CurrentSensor`): output `i`,
/// `p.i = i`, no voltage across it (`p.v = n.v`); put it in series.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CurrentSensor;

impl Component for CurrentSensor {
    fn type_name(&self) -> &'static str {
        "CurrentSensor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let p = s.pin("p")?;
        let n = s.pin("n")?;
        let i = s.output("i", Domain::Real)?;
        s.eq(p.v() - n.v(), 0.0)?;
        s.eq(p.i() + n.i(), 0.0)?;
        s.eq(i, p.i().clone())
    }
}

/// Measures the voltage `p.v − n.v` across it (MSL `VoltageSensor`): output `v`, no current
/// through it; put it in parallel.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct VoltageSensor;

impl Component for VoltageSensor {
    fn type_name(&self) -> &'static str {
        "VoltageSensor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let p = s.pin("p")?;
        let n = s.pin("n")?;
        let v = s.output("v", Domain::Real)?;
        s.eq(p.i(), 0.0)?;
        s.eq(n.i(), 0.0)?;
        s.eq(v, p.v() - n.v())
    }
}

/// A switch commanded by the boolean input `closed`, as MSL's `IdealClosingSwitch`: closed,
/// `v = R_on·i`; open, `i = G_off·v`. Stated as the one equation
/// `closed·(v − R_on·i) + (1 − closed)·(i − G_off·v) = 0`, so a switching is a change of
/// values, not of modes. `r_on` and `g_off` must be positive (they keep an open switch in
/// series with an inductor, or a closed one across a capacitor, solvable).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdealSwitch {
    /// Resistance when closed (Ω).
    #[serde(rename = "R_on")]
    pub r_on: f64,
    /// Conductance when open (S).
    #[serde(rename = "G_off")]
    pub g_off: f64,
}

impl Default for IdealSwitch {
    /// MSL's defaults: `R_on = 1e-5 Ω`, `G_off = 1e-5 S`.
    fn default() -> Self {
        IdealSwitch {
            r_on: 1e-5,
            g_off: 1e-5,
        }
    }
}

impl Component for IdealSwitch {
    fn type_name(&self) -> &'static str {
        "IdealSwitch"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r_on = s.param("R_on", self.r_on, "Ohm", Check::Positive)?;
        let g_off = s.param("G_off", self.g_off, "S", Check::Positive)?;
        let closed = s.input("closed", Domain::Boolean)?;
        let port = one_port(s)?;
        s.dissipation(&port.v * &port.i);
        let on = &closed * (&port.v - r_on * &port.i);
        let off = (1.0 - &closed) * (&port.i - g_off * &port.v);
        s.eq(on + off, 0.0)
    }
}

/// An electromotive force (ideal DC machine without losses): `v = k·w`, `tau = k·i`,
/// `flange.tau = −tau`, with K_e = K_T = `k`. Pins `p`, `n`; rotational flange `flange`; the
/// stator is fixed. Positive current from `p` to `n` drives the flange forwards. `k` must be
/// positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Emf {
    /// EMF (= torque) constant (V·s/rad = N·m/A).
    pub k: f64,
}

impl Default for Emf {
    /// `k = 1 V·s/rad` (the Modelica library's default).
    fn default() -> Self {
        Emf { k: 1.0 }
    }
}

impl Component for Emf {
    fn type_name(&self) -> &'static str {
        "Emf"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, "V.s/rad", Check::Positive)?;
        let armature = one_port(s)?;
        air_gap(s, &k, &armature)
    }
}

/// The air gap of a separately excited DC machine: the field current `i_f` through the field
/// pins `fp` → `fn` (no voltage across them: `v_f = 0`; the winding's resistance and
/// inductance are outside) sets the flux `psi = k_f·i_f`, and the armature pins `p`, `n` and
/// the flange `flange` couple as an [`Emf`] with `k = psi`: `v = psi·w`, `tau = psi·i`,
/// `flange.tau = −tau`. `k_f` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AirGapDc {
    /// Mutual inductance between field and armature (H): `K = k_f·i_f`.
    pub k_f: f64,
}

impl Default for AirGapDc {
    /// `k_f = 1 H`.
    fn default() -> Self {
        AirGapDc { k_f: 1.0 }
    }
}

impl Component for AirGapDc {
    fn type_name(&self) -> &'static str {
        "AirGapDc"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k_f = s.param("k_f", self.k_f, "H", Check::Positive)?;
        let v_f = s.var("v_f", "V")?;
        let i_f = s.var("i_f", "A")?;
        let field = pins(s, "fp", "fn", v_f, i_f)?;
        s.eq(&field.v, 0.0)?;
        let psi = s.var("psi", "V.s/rad")?;
        s.eq(&psi, k_f * &field.i)?;
        let armature = one_port(s)?;
        air_gap(s, &psi, &armature)
    }
}

/// `(U_N − I_N·R_a)/ω_N`: the EMF constant that gives rated speed at rated voltage and current.
/// The speed converts as a model file's `rpm` does (times π/30), so that a file's rating
/// gives this constant to the last bit.
fn rated_emf_constant(u_n: f64, i_n: f64, n_n_rpm: f64, r_a: f64) -> f64 {
    (u_n - i_n * r_a) / (n_n_rpm * (std::f64::consts::PI / 30.0))
}

/// A winding's resistance `name` (R at 20 °C): a [`Resistor`], or with `heating` (its
/// temperature coefficient) a [`HeatingResistor`] whose heat port is the machine's `port`.
/// Returns the path of its resistance parameter.
fn winding(
    s: &mut Scope,
    name: &str,
    r: f64,
    heating: Option<f64>,
    port: &str,
) -> Result<String, ModelError> {
    let Some(alpha) = heating else {
        s.add(name, Resistor { r })?;
        return Ok(format!("{name}.R"));
    };
    let resistor = HeatingResistor {
        r_ref: r,
        alpha,
        ..HeatingResistor::default()
    };
    s.add(name, resistor)?;
    s.expose(port, &format!("{name}.heat_port"))?;
    Ok(format!("{name}.R_ref"))
}

/// The armature path and rotor common to the DC machines: pins `p` → `ra` (R_a) → `la`
/// (L_a, starting without current) → the air gap `gap` (already added under that name) → `n`;
/// the gap's flange drives `rotor` (J_r, starting at `w0`), whose far flange is the machine's
/// `flange`. The machine's keys `r_a`, `l_a`, `j_r` and `w0` name its parts' parameters. With
/// `heating` (the winding's temperature coefficient) `ra` is a [`HeatingResistor`] (R_a at
/// 20 °C) whose heat port is the machine's `heat_port`.
fn armature_and_rotor(
    s: &mut Scope,
    gap: &str,
    r_a: f64,
    l_a: f64,
    j_r: f64,
    w0: f64,
    heating: Option<f64>,
) -> Result<(), ModelError> {
    let resistance = winding(s, "ra", r_a, heating, "heat_port")?;
    if heating.is_some() {
        s.expose_param("alpha", "ra.alpha")?;
    }
    s.add("la", Inductor { l: l_a, i0: 0.0 })?;
    s.add("rotor", Inertia::spinning(j_r, w0))?;
    s.expose("p", "ra.p")?;
    s.connect("ra.n", "la.p")?;
    s.connect("la.n", &format!("{gap}.p"))?;
    s.expose("n", &format!("{gap}.n"))?;
    s.connect(&format!("{gap}.flange"), "rotor.flange_a")?;
    s.expose("flange", "rotor.flange_b")?;
    for (key, part) in [
        ("r_a", resistance.as_str()),
        ("l_a", "la.L"),
        ("j_r", "rotor.J"),
        ("w0", "rotor.w0"),
    ] {
        s.expose_param(key, part)?;
    }
    Ok(())
}

/// A permanent-magnet DC machine (MSL `DC_PermanentMagnet` without losses other than the
/// armature resistance):
/// `v = R_a·i + L_a·der(i) + k·w`, `J_r·der(w) = k·i + flange.tau`.
///
/// Armature pins `p`, `n` (motoring current flows in at `p`), shaft flange `flange`. Inside:
/// `ra` ([`Resistor`]), `la` ([`Inductor`], armature current `la.i`, starting at 0), `emf`
/// ([`Emf`], electrical torque `emf.tau`), `rotor` ([`Inertia`], `rotor.w`, `rotor.phi`).
/// With `use_heat_port`, `ra` is a [`HeatingResistor`] (`r_a` at 20 °C, growing with
/// `alpha`) and the armature's losses leave through the machine's `heat_port`: connect it
/// to a [`HeatCapacitor`](crate::thermal::HeatCapacitor) for the winding's temperature.
/// `r_a`, `l_a`, `k`, `j_r` must be positive and `w0` finite; errors name the machine and
/// these fields.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DcPmMachine {
    /// Armature resistance R_a (Ω).
    pub r_a: f64,
    /// Armature inductance L_a (H).
    pub l_a: f64,
    /// EMF and torque constant k = K_e = K_T (V·s/rad).
    pub k: f64,
    /// Rotor inertia J_r (kg·m²).
    pub j_r: f64,
    /// Initial rotor speed (rad/s).
    pub w0: f64,
    /// Whether the armature winding has a heat port, `heat_port`, through which its losses
    /// leave (its resistance `r_a` then holds at 20 °C and grows with `alpha`).
    pub use_heat_port: bool,
    /// The winding's temperature coefficient (1/K), with `use_heat_port`: copper's 3.9e-3.
    pub alpha: f64,
}

impl Default for DcPmMachine {
    /// The Modelica library's `DC_PermanentMagnet` defaults, at rest: 100 V, 100 A,
    /// 1425 r/min, `R_a = 0.05 Ω`, `L_a = 1.5 mH`, `J_r = 0.15 kg·m²` (so `k ≈ 0.637 V·s/rad`).
    fn default() -> Self {
        DcPmMachine::from_rating(100.0, 100.0, 1425.0, 0.05, 1.5e-3, 0.15)
    }
}

impl DcPmMachine {
    /// A machine at rest from its rating: rated voltage `u_n` (V), current `i_n` (A) and speed
    /// `n_n_rpm` (r/min), with `k = (U_N − I_N·R_a)/ω_N` (so rated voltage and current give
    /// rated speed). Values that give no positive finite `k` are reported when the machine is
    /// added to a model, as an invalid `k`.
    pub fn from_rating(u_n: f64, i_n: f64, n_n_rpm: f64, r_a: f64, l_a: f64, j_r: f64) -> Self {
        DcPmMachine {
            r_a,
            l_a,
            k: rated_emf_constant(u_n, i_n, n_n_rpm, r_a),
            j_r,
            w0: 0.0,
            use_heat_port: false,
            alpha: HeatingResistor::default().alpha,
        }
    }
}

impl Component for DcPmMachine {
    fn type_name(&self) -> &'static str {
        "DcPmMachine"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        // A parameter of the winding only with its heat port.
        &[("alpha", "1/K")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r_a = checked(s, "r_a", self.r_a, Check::Positive)?;
        let l_a = checked(s, "l_a", self.l_a, Check::Positive)?;
        let k = checked(s, "k", self.k, Check::Positive)?;
        let j_r = checked(s, "j_r", self.j_r, Check::Positive)?;
        let w0 = checked(s, "w0", self.w0, Check::Finite)?;
        let heating = self.use_heat_port.then_some(self.alpha);
        s.add("emf", Emf { k })?;
        armature_and_rotor(s, "emf", r_a, l_a, j_r, w0, heating)?;
        s.expose_param("k", "emf.k")
    }
}

/// The rated field of a separately excited machine, for [`DcEeMachine::from_rating`].
#[derive(Clone, Copy, Debug)]
pub struct DcField {
    /// Rated field voltage U_f (V).
    pub u_f: f64,
    /// Rated field current I_f (A).
    pub i_f: f64,
    /// Field inductance L_f (H).
    pub l_f: f64,
}

/// A separately excited DC machine: the armature as in [`DcPmMachine`] with the flux set by
/// the field current, `K = k_f·i_f`:
/// `v = R_a·i + L_a·der(i) + K·w`, `v_f = R_f·i_f + L_f·der(i_f)`, `J_r·der(w) = K·i + flange.tau`.
///
/// Armature pins `p`, `n`; field pins `fp`, `fn` (the field circuit needs its own source and
/// ground, or shares the armature's); shaft flange `flange`. Inside: `ra`, `la` (armature
/// current `la.i`, starting at 0), `rf`, `lf` (field current `lf.i`, starting at `i_f0`),
/// `airgap` ([`AirGapDc`]: flux `airgap.psi`, torque `airgap.tau`), `rotor` ([`Inertia`]).
/// With `use_heat_port`, both windings' resistances are [`HeatingResistor`]s (at 20 °C,
/// growing with `alpha` and `alpha_f`) and their losses leave through `heat_port` (the armature's) and
/// `field_heat_port` (the field's), as MSL's thermal port separates them.
/// `r_a`, `l_a`, `r_f`, `l_f`, `k_f`, `j_r` must be positive, `w0` and `i_f0` finite.
///
/// MSL's `DC_ElectricalExcited` writes the flux as `psi_e = Le·ie` and the EMF as
/// `turnsRatio·psi_e·w`: `k_f = turnsRatio·Le` (without a stray field inductance). This type
/// was called `DcSeMachine` (files naming it still read), a name that read as MSL's series
/// machine.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DcEeMachine {
    /// Armature resistance R_a (Ω).
    pub r_a: f64,
    /// Armature inductance L_a (H).
    pub l_a: f64,
    /// Field resistance R_f (Ω).
    pub r_f: f64,
    /// Field inductance L_f (H).
    pub l_f: f64,
    /// Field-armature mutual inductance k_f (H): `K = k_f·i_f`.
    pub k_f: f64,
    /// Rotor inertia J_r (kg·m²).
    pub j_r: f64,
    /// Initial rotor speed (rad/s).
    pub w0: f64,
    /// Initial field current (A).
    pub i_f0: f64,
    /// Whether the windings have heat ports, `heat_port` (armature) and `field_heat_port`,
    /// through which their losses leave (their resistances then hold at 20 °C and grow with
    /// `alpha`).
    pub use_heat_port: bool,
    /// The armature winding's temperature coefficient (1/K), with `use_heat_port`: copper's
    /// 3.9e-3.
    pub alpha: f64,
    /// The field winding's (1/K), with `use_heat_port`.
    pub alpha_f: f64,
}

impl Default for DcEeMachine {
    /// The Modelica library's `DC_ElectricalExcited` defaults, at rest and excited: 100 V,
    /// 100 A, 1425 r/min, `R_a = 0.05 Ω`, `L_a = 1.5 mH`, `J_r = 0.15 kg·m²`, field 100 V,
    /// 1 A, `L_f = 1 H`.
    fn default() -> Self {
        let field = DcField {
            u_f: 100.0,
            i_f: 1.0,
            l_f: 1.0,
        };
        DcEeMachine::from_rating(100.0, 100.0, 1425.0, 0.05, 1.5e-3, 0.15, field)
    }
}

impl DcEeMachine {
    /// A machine at rest, already excited, from its rating: rated armature voltage `u_n` (V),
    /// current `i_n` (A), speed `n_n_rpm` (r/min) and the rated field. `R_f = U_f/I_f`,
    /// `k_f = (U_N − I_N·R_a)/(ω_N·I_f)` (rated speed at rated voltage, current and field),
    /// and the field current starts at `I_f`. The paper's rig motor (Table 2): 110 V, 35 A,
    /// 750 r/min, R_a = 0.412 Ω, U_f = 220 V, I_f = 1.36 A. Values that give no positive
    /// finite `r_f`, `k_f` are reported when the machine is added to a model.
    pub fn from_rating(
        u_n: f64,
        i_n: f64,
        n_n_rpm: f64,
        r_a: f64,
        l_a: f64,
        j_r: f64,
        field: DcField,
    ) -> Self {
        DcEeMachine {
            r_a,
            l_a,
            r_f: field.u_f / field.i_f,
            l_f: field.l_f,
            k_f: rated_emf_constant(u_n, i_n, n_n_rpm, r_a) / field.i_f,
            j_r,
            w0: 0.0,
            i_f0: field.i_f,
            use_heat_port: false,
            alpha: HeatingResistor::default().alpha,
            alpha_f: HeatingResistor::default().alpha,
        }
    }
}

impl Component for DcEeMachine {
    fn type_name(&self) -> &'static str {
        "DcEeMachine"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        // Parameters of the windings only with their heat ports.
        &[("alpha", "1/K"), ("alpha_f", "1/K")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r_a = checked(s, "r_a", self.r_a, Check::Positive)?;
        let l_a = checked(s, "l_a", self.l_a, Check::Positive)?;
        let r_f = checked(s, "r_f", self.r_f, Check::Positive)?;
        let l_f = checked(s, "l_f", self.l_f, Check::Positive)?;
        let k_f = checked(s, "k_f", self.k_f, Check::Positive)?;
        let j_r = checked(s, "j_r", self.j_r, Check::Positive)?;
        let w0 = checked(s, "w0", self.w0, Check::Finite)?;
        let i_f0 = checked(s, "i_f0", self.i_f0, Check::Finite)?;
        let field_heating = self.use_heat_port.then_some(self.alpha_f);
        s.add("airgap", AirGapDc { k_f })?;
        let field_resistance = winding(s, "rf", r_f, field_heating, "field_heat_port")?;
        s.add("lf", Inductor { l: l_f, i0: i_f0 })?;
        s.expose("fp", "rf.p")?;
        s.connect("rf.n", "lf.p")?;
        s.connect("lf.n", "airgap.fp")?;
        s.expose("fn", "airgap.fn")?;
        let heating = self.use_heat_port.then_some(self.alpha);
        armature_and_rotor(s, "airgap", r_a, l_a, j_r, w0, heating)?;
        if field_heating.is_some() {
            s.expose_param("alpha_f", "rf.alpha")?;
        }
        for (key, part) in [
            ("r_f", field_resistance.as_str()),
            ("l_f", "lf.L"),
            ("k_f", "airgap.k_f"),
            ("i_f0", "lf.i0"),
        ] {
            s.expose_param(key, part)?;
        }
        Ok(())
    }
}

/// A battery (a cell stack) with an open-circuit voltage that depends on its state of
/// charge, an internal resistance and a capacity; pins `p` (positive) and `n`.
///
/// Equations, with `v = p.v − n.v` and `i` the current into `p` (positive while charging):
/// `v = ocv(soc) + R·i`, `der(soc) = i/capacity`, `soc(0) = soc0`; `ocv` is linear between
/// the points `(soc_points[k], ocv_values[k])` and held at the end values outside them.
///
/// Modes (variable `charge`): `normal`, `empty`, `full`, so that the limits are events in the
/// run's log: normal → empty when `soc` falls to `soc_min`, normal → full when it rises to
/// `soc_max`, back to normal when it leaves them. The limits only report: the equations
/// stay the same (a protection that opens the circuit is a switch on this signal).
///
/// Energy: the cells supply `−ocv·i`, the resistance dissipates `R·i²`.
///
/// Parameters: `R ≥ 0` (Ω), `capacity > 0` (A·s: "40 A.h" in a file), `0 ≤ soc_min <
/// soc_max ≤ 1`, `soc0` within `[0, 1]`; `soc_points` increasing within `[0, 1]`, as many
/// open-circuit voltages, each positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Battery {
    /// The states of charge of the open-circuit voltage's points, increasing within [0, 1].
    pub soc_points: Vec<f64>,
    /// The open-circuit voltage at each point (V).
    pub ocv_values: Vec<f64>,
    /// The internal resistance (Ω).
    #[serde(rename = "R")]
    pub r: f64,
    /// The charge it holds from empty to full (A·s).
    pub capacity: f64,
    /// The state of charge at the start.
    pub soc0: f64,
    /// The state of charge reported as empty.
    pub soc_min: f64,
    /// The state of charge reported as full.
    pub soc_max: f64,
}

impl Default for Battery {
    /// A 96 V pack of 40 A·h: 84 V empty to 100.8 V full, linear, with 50 mΩ, at 80 %.
    fn default() -> Self {
        Battery {
            soc_points: vec![0.0, 1.0],
            ocv_values: vec![84.0, 100.8],
            r: 0.05,
            capacity: 40.0 * 3600.0,
            soc0: 0.8,
            soc_min: 0.0,
            soc_max: 1.0,
        }
    }
}

impl Battery {
    /// The open-circuit voltage points checked: as many as the states of charge, those
    /// increasing within [0, 1], each voltage positive and finite.
    fn check_table(&self, s: &Scope) -> Result<(), ModelError> {
        let bad = |key: String, value: f64, reason: String| ModelError::InvalidParameter {
            component: s.path(),
            parameter: key,
            value,
            reason,
        };
        let (xs, ys) = (&self.soc_points, &self.ocv_values);
        if xs.is_empty() || xs.len() != ys.len() {
            return Err(bad(
                "ocv_values".into(),
                ys.len() as f64,
                format!(
                    "it needs one voltage for each of the {} soc_points",
                    xs.len()
                ),
            ));
        }
        for (k, &x) in xs.iter().enumerate() {
            if !(0.0..=1.0).contains(&x) || (k > 0 && x <= xs[k - 1]) {
                return Err(bad(
                    format!("soc_points[{k}]"),
                    x,
                    "the states of charge must increase within [0, 1]".into(),
                ));
            }
        }
        if let Some(k) = ys.iter().position(|y| !(y.is_finite() && *y > 0.0)) {
            return Err(bad(
                format!("ocv_values[{k}]"),
                ys[k],
                "an open-circuit voltage must be positive".into(),
            ));
        }
        Ok(())
    }
}

impl Component for Battery {
    fn type_name(&self) -> &'static str {
        "Battery"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("soc_points", "1"), ("ocv_values", "V")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        self.check_table(s)?;
        let r = s.param("R", self.r, "Ohm", Check::NonNegative)?;
        let capacity = s.param("capacity", self.capacity, "A.s", Check::Positive)?;
        let soc0 = s.param("soc0", self.soc0, "1", Check::Within(0.0, 1.0))?;
        let lo = s.param("soc_min", self.soc_min, "1", Check::Within(0.0, 1.0))?;
        let hi = s.param("soc_max", self.soc_max, "1", Check::Within(0.0, 1.0))?;
        s.require("soc_min", Order::Below, "soc_max")?;
        let port = one_port(s)?;
        // A nonlinear loop through the terminals (a converter drawing a power) starts its
        // Newton iteration at the open-circuit voltage, on the side of the root that is
        // the pack's, not at 0 V, where a power's Jacobian is singular.
        let (first, last) = (
            self.soc_points[0],
            self.soc_points[self.soc_points.len() - 1],
        );
        let at_start = Table1d::new("ocv", self.soc_points.clone(), self.ocv_values.clone())?
            .value_at(self.soc0.clamp(first, last));
        s.set_guess(&port.v, at_start)?;
        let soc = s.var_start("soc", "1", soc0)?;
        let ocv = s.var("ocv", "V")?;
        let table = s.table(
            "ocv_table",
            soc.clone(),
            self.soc_points.clone(),
            self.ocv_values.clone(),
        )?;
        s.eq(&ocv, table)?;
        s.eq(der(&soc), &port.i / capacity)?;
        s.eq(&port.v, &ocv + &r * &port.i)?;
        s.supply(-(&ocv * &port.i));
        s.dissipation(r * &port.i * &port.i);
        let charge = s.modes("charge", &["normal", "empty", "full"], 0)?;
        let (normal, empty, full) = (0, 1, 2);
        s.transition(
            charge,
            &[normal],
            empty,
            Condition::le(&soc - &lo),
            "normal -> empty (soc reaches soc_min)",
        )?;
        s.transition(
            charge,
            &[normal],
            full,
            Condition::ge(&soc - &hi),
            "normal -> full (soc reaches soc_max)",
        )?;
        s.transition(
            charge,
            &[empty],
            normal,
            Condition::gt(&soc - lo),
            "empty -> normal (charged)",
        )?;
        s.transition(
            charge,
            &[full],
            normal,
            Condition::lt(soc - hi),
            "full -> normal (discharged)",
        )
    }
}
