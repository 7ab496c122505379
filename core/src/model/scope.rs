//! The [`Scope`] through which a component builds itself into a model: every name it
//! declares is prefixed with the instance's path, and a failed build takes back what it added.

use std::sync::Arc;

use petgraph::graph::NodeIndex;

use crate::model::connector::{Causality, Domain, Port};
use crate::model::error::ModelError;
use crate::model::expr::Expr;
use crate::model::hybrid::{Condition, Transition};
use crate::model::ids::{DiscreteId, ParamId, VarId};
use crate::model::table::Table1d;
use crate::model::*;

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// A component's view of the model while it builds: every name it declares is prefixed with
/// the instance's path.
pub struct Scope<'m> {
    pub(super) model: &'m mut Model,
    pub(super) instance: InstanceId,
}

/// A component's mode variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModeVar(pub DiscreteId);

impl ModeVar {
    /// The set of modes `values`.
    pub fn is(self, values: &[u32]) -> ModeSet {
        ModeSet {
            discrete: self.0,
            values: values.to_vec(),
        }
    }

    /// `cases[mode]` as an expression.
    pub fn select(self, cases: Vec<Expr>) -> Expr {
        Expr::select(self.0, cases)
    }
}

impl<'m> Scope<'m> {
    /// The instance being built.
    pub fn instance(&self) -> InstanceId {
        self.instance
    }

    /// This instance's hierarchical path.
    pub fn path(&self) -> String {
        self.model.instance_path(self.instance)
    }

    fn full(&self, name: &str) -> Result<String, ModelError> {
        if !valid_name(name) {
            return Err(ModelError::InvalidName { name: name.into() });
        }
        let base = &self.model.instances[self.instance.0 as usize].path;
        Ok(if base.is_empty() {
            name.to_string()
        } else {
            format!("{base}.{name}")
        })
    }

    fn full_path(&self, relative: &str) -> String {
        let base = &self.model.instances[self.instance.0 as usize].path;
        if base.is_empty() {
            relative.to_string()
        } else {
            format!("{base}.{relative}")
        }
    }

    /// Declares a parameter, checking its value; returns it as an expression.
    pub fn param(
        &mut self,
        name: &str,
        value: f64,
        unit: &'static str,
        check: Check,
    ) -> Result<Expr, ModelError> {
        let path = self.full(name)?;
        if let Some(reason) = check.violation(value) {
            return Err(ModelError::InvalidParameter {
                component: self.path(),
                parameter: name.into(),
                value,
                reason,
            });
        }
        self.model.register_name(&path)?;
        let id = ParamId(self.model.params.len() as u32);
        self.model.params.push(ParamInfo {
            path,
            unit,
            value,
            check,
            owner: self.instance,
        });
        Ok(Expr::param(id))
    }

    /// States that this instance's parameter `param` keeps `order` with its parameter
    /// `other` (both declared already): checked now, and again whenever either changes.
    pub fn require(&mut self, param: &str, order: Order, other: &str) -> Result<(), ModelError> {
        let relation = ParamRelation {
            param: self.model.param_id(&self.full(param)?)?,
            order,
            other: self.model.param_id(&self.full(other)?)?,
        };
        let value = |p: ParamId| self.model.params[p.index()].value;
        (self.model).check_relation_of(&relation, value(relation.param), value(relation.other))?;
        self.model.relations.push(relation);
        Ok(())
    }

    fn new_var(
        &mut self,
        path: String,
        unit: &'static str,
        kind: VarKind,
        start: Option<Expr>,
    ) -> Result<Expr, ModelError> {
        self.model.register_name(&path)?;
        let id = VarId(self.model.vars.len() as u32);
        self.model.vars.push(VarInfo {
            path,
            unit,
            kind,
            start,
            start_is_guess: false,
            owner: self.instance,
            observed: None,
        });
        Ok(Expr::var(id))
    }

    /// Declares the variable `name` observed from `value`, an expression of this model's
    /// other variables, parameters, time and modes (not of derivatives or other observed
    /// variables): recorded, printed and plotted like any variable, computed from the
    /// solution, adding nothing to the equations (a clutch's mode code, a sensor's flag).
    pub fn observe(
        &mut self,
        name: &str,
        unit: &'static str,
        value: impl Into<Expr>,
    ) -> Result<Expr, ModelError> {
        let path = self.full(name)?;
        self.observed_var(path, unit, value.into())
    }

    fn observed_var(
        &mut self,
        path: String,
        unit: &'static str,
        value: Expr,
    ) -> Result<Expr, ModelError> {
        let reason = if !value.ders().is_empty() {
            Some("an observed variable cannot read a derivative")
        } else if value.vars().iter().any(|v| {
            self.model
                .vars
                .get(v.index())
                .is_none_or(|i| i.observed.is_some())
        }) {
            Some("an observed variable can read only this model's other, unobserved variables")
        } else {
            value
                .invalid_reason()
                .map(|_| "the expression cannot be formed")
        };
        if let Some(reason) = reason {
            return Err(ModelError::InvalidEquation {
                component: self.path(),
                equation: format!("{path} = {}", value.display(&*self.model)),
                reason: reason.into(),
            });
        }
        let var = self.new_var(path, unit, VarKind::Observed, None)?;
        if let Some(id) = var.as_var() {
            self.model.vars[id.index()].observed = Some(value);
        }
        Ok(var)
    }

    /// Declares an internal variable.
    pub fn var(&mut self, name: &str, unit: &'static str) -> Result<Expr, ModelError> {
        let path = self.full(name)?;
        self.new_var(path, unit, VarKind::Internal, None)
    }

    /// Declares an internal variable with an initial value (used when it is a state).
    pub fn var_start(
        &mut self,
        name: &str,
        unit: &'static str,
        start: impl Into<Expr>,
    ) -> Result<Expr, ModelError> {
        let path = self.full(name)?;
        let start = start.into();
        self.check_start(name, &start)?;
        self.new_var(path, unit, VarKind::Internal, Some(start))
    }

    fn check_start(&self, name: &str, start: &Expr) -> Result<(), ModelError> {
        if !start.is_parametric() {
            return Err(ModelError::InvalidEquation {
                component: self.path(),
                equation: format!("start({name})"),
                reason: "a start value must be a constant or depend on parameters only".into(),
            });
        }
        if let Some(c) = start.as_const() {
            if !c.is_finite() {
                return Err(ModelError::InvalidParameter {
                    component: self.path(),
                    parameter: format!("start({name})"),
                    value: c,
                    reason: "it must be a finite number".into(),
                });
            }
        }
        Ok(())
    }

    /// Sets the start value of a variable this instance declared: its initial value, which
    /// a variable tied to it must agree with.
    pub fn set_start(&mut self, var: &Expr, start: impl Into<Expr>) -> Result<(), ModelError> {
        self.put_start(var, start.into(), false)
    }

    /// Sets where iterations for a variable this instance declared begin, without making it
    /// an initial value: what ties it to another variable decides its value, and a guess
    /// never conflicts with that (a battery's terminal voltage starts at its open-circuit
    /// voltage, whatever source it is connected to).
    pub fn set_guess(&mut self, var: &Expr, guess: impl Into<Expr>) -> Result<(), ModelError> {
        self.put_start(var, guess.into(), true)
    }

    fn put_start(&mut self, var: &Expr, start: Expr, guess: bool) -> Result<(), ModelError> {
        let id = var.as_var().ok_or_else(|| ModelError::InvalidEquation {
            component: self.path(),
            equation: format!("{var:?}"),
            reason: "only a variable can have a start value".into(),
        })?;
        let declared = self
            .model
            .vars
            .get(id.index())
            .filter(|v| v.owner == self.instance);
        let Some(info) = declared else {
            return Err(ModelError::InvalidEquation {
                component: self.path(),
                equation: format!("start({var:?})"),
                reason: "only a variable this component declared can be given a start value here"
                    .into(),
            });
        };
        self.check_start(&info.path.clone(), &start)?;
        let info = &mut self.model.vars[id.index()];
        info.start = Some(start);
        info.start_is_guess = guess;
        Ok(())
    }

    fn new_connector(
        &mut self,
        name: &str,
        domain: Domain,
        causality: Causality,
        across: Option<Expr>,
    ) -> Result<(Expr, Option<Expr>), ModelError> {
        let path = self.full(name)?;
        let (a_name, t_name) = domain.variable_names();
        let (a_unit, t_unit) = domain.units();
        if !domain.is_signal() {
            // A signal connector's name is its variable's name, registered with the variable.
            self.model.register_name(&path)?;
        }
        let across = match across {
            Some(e) => e,
            None => {
                let kind = if domain.is_signal() {
                    VarKind::Signal
                } else {
                    VarKind::Across
                };
                let p = if domain.is_signal() {
                    path.clone()
                } else {
                    format!("{path}.{a_name}")
                };
                self.new_var(p, a_unit, kind, None)?
            }
        };
        let across_id = across.as_var().ok_or_else(|| ModelError::InvalidEquation {
            component: self.path(),
            equation: name.into(),
            reason: "a connector must be bound to a variable".into(),
        })?;
        let through = match t_name {
            Some(t) => Some(self.new_var(format!("{path}.{t}"), t_unit, VarKind::Through, None)?),
            None => None,
        };
        let id = ConnectorId(self.model.connectors.len() as u32);
        self.model.connectors.push(ConnectorInfo {
            path: path.clone(),
            domain,
            causality,
            across: across_id,
            through: through.as_ref().and_then(|t| t.as_var()),
            owner: self.instance,
        });
        self.model.connector_paths.insert(path, id);
        Ok((across, through))
    }

    /// Declares a physical connector with fresh across and through variables.
    pub fn port(&mut self, name: &str, domain: Domain) -> Result<Port, ModelError> {
        let (across, through) = self.new_connector(name, domain, Causality::Acausal, None)?;
        Ok(Port {
            across,
            through: through.unwrap_or_else(Expr::zero),
        })
    }

    /// Declares a physical connector whose across variable is `across` (already declared by
    /// this component), saving an alias.
    pub fn port_on(
        &mut self,
        name: &str,
        domain: Domain,
        across: &Expr,
    ) -> Result<Port, ModelError> {
        let (across, through) =
            self.new_connector(name, domain, Causality::Acausal, Some(across.clone()))?;
        Ok(Port {
            across,
            through: through.unwrap_or_else(Expr::zero),
        })
    }

    /// A rotational flange.
    pub fn flange(&mut self, name: &str) -> Result<Port, ModelError> {
        self.port(name, Domain::Rotational)
    }

    /// An electrical pin.
    pub fn pin(&mut self, name: &str) -> Result<Port, ModelError> {
        self.port(name, Domain::Electrical)
    }

    /// A signal input (real or boolean).
    pub fn input(&mut self, name: &str, domain: Domain) -> Result<Expr, ModelError> {
        Ok(self.new_connector(name, domain, Causality::Input, None)?.0)
    }

    /// A signal output (real or boolean).
    pub fn output(&mut self, name: &str, domain: Domain) -> Result<Expr, ModelError> {
        Ok(self.new_connector(name, domain, Causality::Output, None)?.0)
    }

    fn push_equation(
        &mut self,
        residual: Expr,
        constraint: bool,
        when: Option<ModeSet>,
    ) -> Result<(), ModelError> {
        if let Some(reason) = residual.invalid_reason() {
            return Err(ModelError::InvalidEquation {
                component: self.path(),
                equation: format!("{} = 0", residual.display(&*self.model)),
                reason,
            });
        }
        if let Some(c) = residual.as_const() {
            return Err(ModelError::InvalidEquation {
                component: self.path(),
                equation: format!("{} = 0", crate::model::expr::format_number(c)),
                reason: "the equation has no unknowns".into(),
            });
        }
        if let Some(set) = &when {
            self.check_mode_set(set)?;
        }
        if let Some(v) = residual
            .vars()
            .into_iter()
            .find(|v| self.model.vars[v.index()].observed.is_some())
        {
            return Err(ModelError::InvalidEquation {
                component: self.path(),
                equation: format!("{} = 0", residual.display(&*self.model)),
                reason: format!(
                    "'{}' is observed from other variables and cannot appear in an equation",
                    self.model.vars[v.index()].path
                ),
            });
        }
        if constraint && !residual.ders().is_empty() {
            return Err(ModelError::InvalidEquation {
                component: self.path(),
                equation: format!("{} = 0", residual.display(&*self.model)),
                reason: "a velocity-level constraint must not contain der()".into(),
            });
        }
        self.model.equations.push(Equation {
            residual,
            when,
            owner: Some(self.instance),
            release: None,
        });
        Ok(())
    }

    fn check_mode_set(&self, set: &ModeSet) -> Result<(), ModelError> {
        match self.model.discretes.get(set.discrete.index()) {
            Some(DiscreteInfo {
                kind: DiscreteKind::Mode { names, .. },
                ..
            }) => {
                if let Some(v) = set.values.iter().find(|v| **v as usize >= names.len()) {
                    return Err(ModelError::InvalidMode {
                        component: self.path(),
                        reason: format!("mode value {v} does not exist"),
                    });
                }
                Ok(())
            }
            _ => Err(ModelError::InvalidMode {
                component: self.path(),
                reason: "equations can only be conditioned on a mode".into(),
            }),
        }
    }

    /// States `lhs = rhs`.
    pub fn eq(&mut self, lhs: impl Into<Expr>, rhs: impl Into<Expr>) -> Result<(), ModelError> {
        self.push_equation(lhs.into() - rhs.into(), false, None)
    }

    /// States `lhs = rhs` in the modes `when`.
    pub fn eq_in(
        &mut self,
        when: ModeSet,
        lhs: impl Into<Expr>,
        rhs: impl Into<Expr>,
    ) -> Result<(), ModelError> {
        self.push_equation(lhs.into() - rhs.into(), false, Some(when))
    }

    /// States the kinematic constraint `g = 0` on velocities (always active): an equation
    /// without `der()`, checked to be one. Where `g` involves states the mode's DAE uses
    /// `dg/dt = 0` (index reduction), and entering a mode where it is active restores `g = 0`
    /// by an impulse.
    pub fn constraint(&mut self, g: impl Into<Expr>) -> Result<(), ModelError> {
        self.push_equation(g.into(), true, None)
    }

    /// States the kinematic constraint `g = 0` on velocities in the modes `when`.
    pub fn constraint_in(&mut self, when: ModeSet, g: impl Into<Expr>) -> Result<(), ModelError> {
        self.push_equation(g.into(), true, Some(when))
    }

    /// States a holding constraint `g = 0` in the modes `when`: a kinematic constraint kept
    /// by the bounded force `force` (static friction). Impulses do not pass through it; if
    /// one leaves `g > 0` the mode variable `mode` switches to `positive`, if `g < 0` to
    /// `negative` (the element breaks away under the impact).
    pub fn holding_constraint_in(
        &mut self,
        when: ModeSet,
        g: impl Into<Expr>,
        force: &Expr,
        mode: ModeVar,
        positive: u32,
        negative: u32,
    ) -> Result<(), ModelError> {
        let force = force.as_var().ok_or_else(|| ModelError::InvalidEquation {
            component: self.path(),
            equation: format!("{force:?}"),
            reason: "the holding force of a constraint must be a variable".into(),
        })?;
        self.check_mode_set(&mode.is(&[positive, negative]))?;
        self.push_equation(g.into(), true, Some(when))?;
        if let Some(last) = self.model.equations.last_mut() {
            last.release = Some(Release {
                discrete: mode.0,
                positive,
                negative,
                force,
            });
        }
        Ok(())
    }

    /// Declares the component's mode variable with named modes, observable as the variable
    /// of the same name whose value is the mode's index.
    pub fn modes(
        &mut self,
        name: &str,
        names: &[&str],
        initial: u32,
    ) -> Result<ModeVar, ModelError> {
        let coded: Vec<(&str, i32)> = names.iter().zip(0..).map(|(n, k)| (*n, k)).collect();
        self.coded_modes(name, &coded, initial)
    }

    /// Declares the component's mode variable with named modes, observable as the variable
    /// of the same name whose value is each mode's code (the Modelica library's numbering,
    /// where it has one: a friction element's `mode` is −1 backward, 0 stuck, 1 forward,
    /// 2 free).
    pub fn coded_modes(
        &mut self,
        name: &str,
        modes: &[(&str, i32)],
        initial: u32,
    ) -> Result<ModeVar, ModelError> {
        let path = self.full(name)?;
        let names: Vec<String> = modes.iter().map(|(n, _)| n.to_string()).collect();
        if names.is_empty() || initial as usize >= names.len() {
            return Err(ModelError::InvalidMode {
                component: self.path(),
                reason: format!("initial mode {initial} is not one of {names:?}"),
            });
        }
        let id = DiscreteId(self.model.discretes.len() as u32);
        self.model.discretes.push(DiscreteInfo {
            path: path.clone(),
            kind: DiscreteKind::Mode { names, initial },
            owner: self.instance,
        });
        // The mode and its observed code share the name (registered once, with the code).
        let codes = modes.iter().map(|(_, c)| Expr::c(f64::from(*c))).collect();
        if let Err(e) = self.observed_var(path, "1", Expr::select(id, codes)) {
            self.model.discretes.pop();
            return Err(e);
        }
        Ok(ModeVar(id))
    }

    /// A piecewise-linear function of time from a table; its breakpoints become time events.
    pub fn time_table(
        &mut self,
        name: &str,
        xs: Vec<f64>,
        ys: Vec<f64>,
    ) -> Result<Expr, ModelError> {
        let path = self.full(name)?;
        let table = Table1d::new(path, xs, ys)?;
        self.signal_of_time(table)
    }

    /// A piecewise-linear function of time repeated every `period` from its first breakpoint
    /// on (see [`Table1d::periodic`]); every copy's breakpoints are time events.
    pub fn periodic_time_table(
        &mut self,
        name: &str,
        xs: Vec<f64>,
        ys: Vec<f64>,
        period: f64,
    ) -> Result<Expr, ModelError> {
        let path = self.full(name)?;
        let table = Table1d::periodic(path, xs, ys, period)?;
        self.signal_of_time(table)
    }

    /// The value of a table of time, with the discrete variable of its segment.
    fn signal_of_time(&mut self, table: Table1d) -> Result<Expr, ModelError> {
        if let Some(c) = table.as_constant() {
            return Ok(Expr::c(c));
        }
        let path = table.name.clone();
        let table = Arc::new(table);
        self.model.register_name(&path)?;
        let id = DiscreteId(self.model.discretes.len() as u32);
        self.model.discretes.push(DiscreteInfo {
            path,
            kind: DiscreteKind::Segment(table.clone()),
            owner: self.instance,
        });
        Ok(Expr::interp(table, Expr::time(), Some(id)))
    }

    /// A piecewise-linear function of an expression (no events at its breakpoints).
    pub fn table(
        &mut self,
        name: &str,
        arg: Expr,
        xs: Vec<f64>,
        ys: Vec<f64>,
    ) -> Result<Expr, ModelError> {
        let path = self.full(name)?;
        let table = Arc::new(Table1d::new(path, xs, ys)?);
        Ok(Expr::interp(table, arg, None))
    }

    /// Declares a transition of `mode` from any of `from` to `to` when `when` holds.
    pub fn transition(
        &mut self,
        mode: ModeVar,
        from: &[u32],
        to: u32,
        when: Condition,
        label: &str,
    ) -> Result<(), ModelError> {
        self.transition_with_reinit(mode, from, to, when, Vec::new(), label)
    }

    /// Declares a transition that also re-initialises variables (e.g. a restitution law).
    pub fn transition_with_reinit(
        &mut self,
        mode: ModeVar,
        from: &[u32],
        to: u32,
        when: Condition,
        reinit: Vec<(Expr, Expr)>,
        label: &str,
    ) -> Result<(), ModelError> {
        let mut values = from.to_vec();
        values.push(to);
        self.check_mode_set(&mode.is(&values))?;
        for leaf in when.leaves() {
            if let Some(reason) = leaf.expr.invalid_reason() {
                return Err(ModelError::InvalidMode {
                    component: self.path(),
                    reason: format!("transition '{label}': {reason}"),
                });
            }
        }
        let mut re = Vec::new();
        for (target, value) in reinit {
            let v = target.as_var().ok_or_else(|| ModelError::InvalidMode {
                component: self.path(),
                reason: format!(
                    "transition '{label}' re-initialises something that is not a variable"
                ),
            })?;
            re.push((v, value));
        }
        self.model.transitions.push((
            self.instance,
            Transition {
                discrete: mode.0,
                from: from.to_vec(),
                to,
                when,
                reinit: re,
                label: label.into(),
            },
        ));
        Ok(())
    }

    /// Declares energy stored by the component (J): kinetic, magnetic, elastic. The
    /// impulses' energy loss and the run's energy ledger read it.
    pub fn energy(&mut self, e: impl Into<Expr>) {
        self.model.energies.push(EnergyTerm {
            owner: self.instance,
            energy: e.into(),
        });
    }

    /// Declares power (W) the component delivers into the model from outside it: a
    /// source's `tau·w` or `v·i` (negative while it absorbs), gravity's work.
    pub fn supply(&mut self, power: impl Into<Expr>) {
        self.power(PowerKind::Supplied, power.into());
    }

    /// Declares power (W) the component turns into heat: `R·i²`, `d·w_rel²`, a friction
    /// element's `tau·w_rel`.
    pub fn dissipation(&mut self, power: impl Into<Expr>) {
        self.power(PowerKind::Dissipated, power.into());
    }

    fn power(&mut self, kind: PowerKind, power: Expr) {
        self.model.powers.push(PowerTerm {
            owner: self.instance,
            kind,
            power,
        });
    }

    /// Adds a sub-component named `name` inside this instance.
    pub fn add(&mut self, name: &str, component: impl Component) -> Result<InstanceId, ModelError> {
        let path = self.full(name)?;
        self.model.register_name(&path)?;
        let mark = Mark::of(self.model, &path);
        let id = InstanceId(self.model.instances.len() as u32);
        let node = self.model.graph.add_node(id);
        self.model.instances.push(InstanceInfo {
            path,
            type_name: component.type_name(),
            parent: Some(self.instance),
            node,
        });
        let mut sub = Scope {
            model: self.model,
            instance: id,
        };
        if let Err(e) = component.build(&mut sub) {
            mark.restore(self.model);
            return Err(e);
        }
        Ok(id)
    }

    /// Connects two connectors given by paths relative to this instance.
    pub fn connect(&mut self, a: &str, b: &str) -> Result<(), ModelError> {
        let ca = self.model.lookup_connector(&self.full_path(a))?;
        let cb = self.model.lookup_connector(&self.full_path(b))?;
        let (ia, ib) = (
            &self.model.connectors[ca.0 as usize],
            &self.model.connectors[cb.0 as usize],
        );
        if ca == cb {
            return Err(ModelError::SelfConnection {
                connector: ia.path.clone(),
            });
        }
        if ia.domain != ib.domain {
            return Err(ModelError::DomainMismatch {
                a: ia.path.clone(),
                domain_a: ia.domain.to_string(),
                b: ib.path.clone(),
                domain_b: ib.domain.to_string(),
            });
        }
        let (na, nb) = (
            self.model.instances[ia.owner.0 as usize].node,
            self.model.instances[ib.owner.0 as usize].node,
        );
        self.model.graph.add_edge(na, nb, (ca, cb));
        self.model.connections.push((ca, cb));
        Ok(())
    }

    /// Makes the inner connector `inner` (a path relative to this instance) available as this
    /// instance's connector `name`: the way a subsystem offers its parts' connectors.
    pub fn expose(&mut self, name: &str, inner: &str) -> Result<(), ModelError> {
        let path = self.full(name)?;
        let c = self.model.lookup_connector(&self.full_path(inner))?;
        self.model.register_name(&path)?;
        // Messages name a connector by its outermost name, the one users connect to.
        self.model.connectors[c.0 as usize].path = path.clone();
        self.model.connector_paths.insert(path, c);
        Ok(())
    }

    /// Makes the parameter `inner` of a part (a path relative to this instance) settable as
    /// this instance's parameter `name` too: the way a component built from parts lets its
    /// keys be used wherever a parameter path is (`--set motor.w0`, `--vary motor.k`).
    pub fn expose_param(&mut self, name: &str, inner: &str) -> Result<(), ModelError> {
        let path = self.full(name)?;
        let id = self.model.param_id(&self.full_path(inner))?;
        self.model.register_name(&path)?;
        self.model.param_aliases.insert(path, id);
        Ok(())
    }

    /// The model being built (read-only), e.g. for printing expressions in errors.
    pub fn model(&self) -> &Model {
        self.model
    }
}

/// How much of a model existed before an instance was added, so that a failed build can
/// take back everything it added: `Scope::add` is all or nothing.
struct Mark {
    /// The path of the instance being added.
    path: String,
    vars: usize,
    params: usize,
    relations: usize,
    discretes: usize,
    equations: usize,
    transitions: usize,
    energies: usize,
    powers: usize,
    instances: usize,
    connectors: usize,
    connections: usize,
    nodes: usize,
    edges: usize,
}

impl Mark {
    /// The model as it is, before the instance at `path` is added.
    fn of(m: &Model, path: &str) -> Mark {
        Mark {
            path: path.to_string(),
            vars: m.vars.len(),
            params: m.params.len(),
            relations: m.relations.len(),
            discretes: m.discretes.len(),
            equations: m.equations.len(),
            transitions: m.transitions.len(),
            energies: m.energies.len(),
            powers: m.powers.len(),
            instances: m.instances.len(),
            connectors: m.connectors.len(),
            connections: m.connections.len(),
            nodes: m.graph.node_count(),
            edges: m.graph.edge_count(),
        }
    }

    /// Takes back what was added since. Every name the build registered lies under the
    /// instance's own path, which was new; an edge or node added last is removed without
    /// renumbering the others.
    fn restore(self, m: &mut Model) {
        m.vars.truncate(self.vars);
        m.params.truncate(self.params);
        m.relations.truncate(self.relations);
        m.discretes.truncate(self.discretes);
        m.equations.truncate(self.equations);
        m.transitions.truncate(self.transitions);
        m.energies.truncate(self.energies);
        m.powers.truncate(self.powers);
        m.instances.truncate(self.instances);
        m.connectors.truncate(self.connectors);
        m.connections.truncate(self.connections);
        while m.graph.edge_count() > self.edges {
            let last = petgraph::graph::EdgeIndex::new(m.graph.edge_count() - 1);
            m.graph.remove_edge(last);
        }
        while m.graph.node_count() > self.nodes {
            let last = NodeIndex::new(m.graph.node_count() - 1);
            m.graph.remove_node(last);
        }
        let prefix = format!("{}.", self.path);
        let added = |name: &str| name == self.path || name.starts_with(&prefix);
        m.names.retain(|name, _| !added(name));
        m.connector_paths.retain(|name, _| !added(name));
        m.param_aliases.retain(|name, _| !added(name));
    }
}
