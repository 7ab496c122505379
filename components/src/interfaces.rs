//! The partial models components extend, as the Modelica library's `Interfaces` packages
//! hold them: each declares the connectors and the equations every component of its kind
//! shares, and returns the variables the component's own equations use. Also the checks of
//! parameter values that are not a [`Check`] on one parameter.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Domain, Expr, ModelError, Scope};

/// The voltage across and the current through a two-pin component.
pub(crate) struct OnePort {
    pub v: Expr,
    pub i: Expr,
}

/// Declares the pins `p`, `n` of a one-port whose voltage and current are `v` and `i`:
/// `v = p.v − n.v`, `i = p.i`, `p.i + n.i = 0` (MSL `OnePort`, with its pins named).
pub(crate) fn pins(
    s: &mut Scope,
    p: &str,
    n: &str,
    v: Expr,
    i: Expr,
) -> Result<OnePort, ModelError> {
    let pin_p = s.pin(p)?;
    let pin_n = s.pin(n)?;
    s.eq(&v, pin_p.v() - pin_n.v())?;
    s.eq(&i, pin_p.i())?;
    s.eq(pin_p.i() + pin_n.i(), 0.0)?;
    Ok(OnePort { v, i })
}

/// A one-port on pins `p`, `n` with fresh variables `v` and `i`.
pub(crate) fn one_port(s: &mut Scope) -> Result<OnePort, ModelError> {
    let v = s.var("v", "V")?;
    let i = s.var("i", "A")?;
    pins(s, "p", "n", v, i)
}

/// The relative motion of a two-flange element and the torque `tau` it transmits.
pub(crate) struct Compliant {
    /// `flange_b.w − flange_a.w` in flange speeds (a friction element's constraint while
    /// stuck).
    pub slip: Expr,
    /// The variable `w_rel`.
    pub w_rel: Expr,
    /// The variable `tau`.
    pub tau: Expr,
}

/// Declares `flange_a`, `flange_b`, `w_rel` and `tau` with `w_rel = flange_b.w −
/// flange_a.w`, `flange_b.tau = tau`, `flange_a.tau = −tau` (MSL `PartialCompliant`: `tau`
/// acts on the element at `flange_b`, so a positive `tau` resists a positive `w_rel` and
/// drags `flange_a` forwards).
pub(crate) fn compliant(s: &mut Scope) -> Result<Compliant, ModelError> {
    let a = s.flange("flange_a")?;
    let b = s.flange("flange_b")?;
    let w_rel = s.var("w_rel", "rad/s")?;
    let tau = s.var("tau", "N.m")?;
    let slip = b.w() - a.w();
    s.eq(&w_rel, &slip)?;
    s.eq(b.tau(), &tau)?;
    s.eq(a.tau(), -&tau)?;
    Ok(Compliant { slip, w_rel, tau })
}

/// What an element loses, `loss` (W): dissipated, or with `heat_port` (MSL's
/// `useHeatPort`) leaving through the thermal connector `heat_port` as its heat flow,
/// `heat_port.Q_flow = −loss`, so that it warms what the port is connected to (the port
/// must be connected: its temperature is the network's).
pub(crate) fn lose(s: &mut Scope, loss: Expr, heat_port: bool) -> Result<(), ModelError> {
    if !heat_port {
        s.dissipation(loss);
        return Ok(());
    }
    let port = s.port("heat_port", Domain::Thermal)?;
    s.eq(port.heat_flow().clone(), -loss)
}

/// A [`compliant`] element whose torque is friction (MSL `PartialCompliantWithRelativeStates`
/// with `PartialFriction`): also the relative angle `phi_rel` (a state from 0,
/// `der(phi_rel) = w_rel`), and `tau·w_rel` lost ([`lose`]).
pub(crate) fn relative_flanges(s: &mut Scope, heat_port: bool) -> Result<Compliant, ModelError> {
    let r = compliant(s)?;
    let phi_rel = s.var_start("phi_rel", "rad", 0.0)?;
    s.eq(der(&phi_rel), &r.w_rel)?;
    lose(s, &r.tau * &r.w_rel, heat_port)?;
    Ok(r)
}

/// Declares `flange_a` and `flange_b` (one rigid shaft of speed `w`), `support`, `w_rel`
/// and `tau` with `w_rel = w − support.w`, `flange_a.tau + flange_b.tau = tau`,
/// `support.tau = −tau`, and `tau·w_rel` lost ([`lose`]; MSL
/// `PartialElementaryTwoFlangesAndSupport2` with `PartialFriction`: bearing friction, a
/// brake). Its `slip` is `w − support.w`.
pub(crate) fn supported_shaft(s: &mut Scope, heat_port: bool) -> Result<Compliant, ModelError> {
    let w = s.var("w", "rad/s")?;
    let a = s.port_on("flange_a", Domain::Rotational, &w)?;
    let b = s.port_on("flange_b", Domain::Rotational, &w)?;
    let support = s.flange("support")?;
    let w_rel = s.var("w_rel", "rad/s")?;
    let tau = s.var("tau", "N.m")?;
    let slip = &w - support.w();
    s.eq(&w_rel, &slip)?;
    s.eq(a.tau() + b.tau(), &tau)?;
    s.eq(support.tau(), -&tau)?;
    lose(s, &tau * &w_rel, heat_port)?;
    Ok(Compliant { slip, w_rel, tau })
}

/// [`supported_shaft`]'s translational twin (MSL `PartialElementaryTwoFlangesAndSupport2` of
/// `Translational`): `flange_a` and `flange_b` one rigid body of velocity `v`, `support`,
/// `v_rel = v − support.v` and the friction force `f` with `flange_a.f + flange_b.f = f`,
/// `support.f = −f`, `f·v_rel` lost ([`lose`]). Returned as a [`Compliant`] whose `w_rel` is
/// `v_rel` and whose `tau` is `f`.
pub(crate) fn supported_slider(s: &mut Scope, heat_port: bool) -> Result<Compliant, ModelError> {
    let v = s.var("v", "m/s")?;
    let a = s.port_on("flange_a", Domain::Translational, &v)?;
    let b = s.port_on("flange_b", Domain::Translational, &v)?;
    let support = s.port("support", Domain::Translational)?;
    let v_rel = s.var("v_rel", "m/s")?;
    let f = s.var("f", "N")?;
    let slip = &v - support.v();
    s.eq(&v_rel, &slip)?;
    s.eq(a.f() + b.f(), &f)?;
    s.eq(support.f(), -&f)?;
    lose(s, &f * &v_rel, heat_port)?;
    Ok(Compliant {
        slip,
        w_rel: v_rel,
        tau: f,
    })
}

/// An invalid-parameter error for the component being built.
pub(crate) fn invalid(s: &Scope, parameter: &str, value: f64, reason: &str) -> ModelError {
    ModelError::InvalidParameter {
        component: s.path(),
        parameter: parameter.into(),
        value,
        reason: reason.into(),
    }
}

/// Rejects a non-finite time.
pub(crate) fn check_time(s: &Scope, name: &str, t: f64) -> Result<(), ModelError> {
    match Check::Finite.violation(t) {
        None => Ok(()),
        Some(reason) => Err(invalid(s, name, t, &reason)),
    }
}

/// Checks a value that a subsystem hands on to its parts, so that a bad value is reported
/// under the subsystem's own parameter name rather than a part's.
pub(crate) fn checked(s: &Scope, name: &str, value: f64, check: Check) -> Result<f64, ModelError> {
    match check.violation(value) {
        None => Ok(value),
        Some(reason) => Err(invalid(s, name, value, &reason)),
    }
}
