//! The model graph: component instances, their variables, parameters, equations, modes and
//! the connections between their connectors.
//!
//! A [`Model`] is built by adding [`Component`]s; each component's [`Component::build`] states
//! its contents through a [`Scope`] that prefixes every name with the instance's hierarchical
//! path. Instances and connections also form a `petgraph` graph, used to find connection sets
//! and to report which components an error involves.

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use petgraph::graph::{NodeIndex, UnGraph};

use crate::connector::{Causality, Domain, Port};
use crate::error::{nearest, ModelError};
use crate::expr::{Expr, Names};
use crate::hybrid::{Condition, Transition};
use crate::ids::{DiscreteId, ParamId, VarId};
use crate::ledger::{PowerKind, PowerTerm};
use crate::table::Table1d;

/// A reusable model element: a function of its parameters that states equations on its
/// connectors (the library's components, and subsystems made of components).
pub trait Component {
    /// The library type name, e.g. `"Inertia"`.
    fn type_name(&self) -> &'static str;
    /// States the component's parameters, connectors, variables, equations, modes and
    /// sub-components.
    fn build(&self, s: &mut Scope) -> Result<(), ModelError>;
    /// The units of its settings that declare no parameter of their own name (a machine's
    /// ratings, a schedule's times), as `(field, unit)`: what a model file checks a quantity
    /// written for that field against. A setting that declares a parameter of its name has
    /// that parameter's unit, and needs no entry.
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[]
    }
}

/// A boxed component is one, so that components of different types can be listed together
/// (`Vec<(&str, Box<dyn Component>)>`) and added in a loop.
impl<C: Component + ?Sized> Component for Box<C> {
    fn type_name(&self) -> &'static str {
        (**self).type_name()
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        (**self).build(s)
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        (**self).key_units()
    }
}

/// The range a parameter value must lie in. Every check also requires a finite value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Check {
    /// Any finite value.
    Finite,
    /// `> 0`.
    Positive,
    /// `≥ 0`.
    NonNegative,
    /// `≠ 0` (a ratio whose sign means a direction).
    NonZero,
    /// `≥ bound`.
    AtLeast(f64),
    /// Within `[lo, hi]`.
    Within(f64, f64),
}

impl Check {
    /// `None` if `v` passes, else what it must satisfy.
    pub fn violation(self, v: f64) -> Option<String> {
        if !v.is_finite() {
            return Some("it must be a finite number".into());
        }
        match self {
            Check::Finite => None,
            Check::Positive => (v <= 0.0).then(|| "it must be positive".into()),
            Check::NonNegative => (v < 0.0).then(|| "it must not be negative".into()),
            Check::NonZero => (v == 0.0).then(|| "it must not be zero".into()),
            Check::AtLeast(b) => (v < b).then(|| format!("it must be at least {b}")),
            Check::Within(lo, hi) => {
                (v < lo || v > hi).then(|| format!("it must lie within [{lo}, {hi}]"))
            }
        }
    }
}

/// The role of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// The across variable of a connector.
    Across,
    /// The through variable of a connector (positive into the component).
    Through,
    /// A signal carried by a connector.
    Signal,
    /// A variable internal to a component.
    Internal,
    /// A variable observed from the others ([`Scope::observe`]): its value is an expression
    /// of them, computed from the solution; never an unknown, never in an equation.
    Observed,
}

/// What the model knows about a variable.
#[derive(Clone, Debug)]
pub struct VarInfo {
    /// The hierarchical name.
    pub path: String,
    /// The unit, for printing.
    pub unit: &'static str,
    /// Its role.
    pub kind: VarKind,
    /// The initial value (of parameters), if stated; otherwise 0.
    pub start: Option<Expr>,
    /// The instance that declares it.
    pub owner: InstanceId,
    /// For an observed variable, its value as an expression of the other variables,
    /// parameters, time and modes.
    pub observed: Option<Expr>,
}

/// What the model knows about a parameter.
#[derive(Clone, Debug)]
pub struct ParamInfo {
    /// The hierarchical name.
    pub path: String,
    /// The unit, for printing.
    pub unit: &'static str,
    /// The value.
    pub value: f64,
    /// The range checked whenever the value is set.
    pub check: Check,
    /// The instance that declares it.
    pub owner: InstanceId,
}

/// How a parameter must compare with another parameter of its component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// `≥` the other.
    AtLeast,
    /// `≤` the other.
    AtMost,
    /// `<` the other.
    Below,
}

impl Order {
    fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Order::AtLeast => a >= b,
            Order::AtMost => a <= b,
            Order::Below => a < b,
        }
    }

    fn words(self) -> &'static str {
        match self {
            Order::AtLeast => "at least",
            Order::AtMost => "at most",
            Order::Below => "below",
        }
    }
}

/// A relation two parameters keep whatever values they are given (a static friction
/// coefficient at least the kinetic one, a limiter's `min` at most its `max`): checked when it
/// is stated and on every later change of either (`Model::set_param`, a run's or a sweep's
/// values), so that a `--set` or `--vary` cannot break what the component's build checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamRelation {
    /// The parameter constrained.
    pub param: ParamId,
    /// How it compares with `other`.
    pub order: Order,
    /// The parameter it is compared with.
    pub other: ParamId,
}

/// A discrete variable: a component's mode, or the segment of a table of time.
#[derive(Clone, Debug)]
pub enum DiscreteKind {
    /// A mode: changes the equations; `initial` is the mode at the start.
    Mode {
        /// The mode names, indexed by value.
        names: Vec<String>,
        /// The initial value.
        initial: u32,
    },
    /// The segment of a table of time: changes values only, at its breakpoints (time events).
    Segment(Arc<Table1d>),
}

/// What the model knows about a discrete variable.
#[derive(Clone, Debug)]
pub struct DiscreteInfo {
    /// The hierarchical name.
    pub path: String,
    /// Its role.
    pub kind: DiscreteKind,
    /// The instance that declares it.
    pub owner: InstanceId,
}

impl DiscreteInfo {
    /// Whether it selects equations (a mode) rather than values (a segment).
    pub fn is_mode(&self) -> bool {
        matches!(self.kind, DiscreteKind::Mode { .. })
    }

    /// The printable name of a value.
    pub fn value_name(&self, v: u32) -> String {
        match &self.kind {
            DiscreteKind::Mode { names, .. } => names
                .get(v as usize)
                .cloned()
                .unwrap_or_else(|| v.to_string()),
            DiscreteKind::Segment(_) => v.to_string(),
        }
    }
}

/// The modes in which an equation is active.
#[derive(Clone, Debug)]
pub struct ModeSet {
    /// The discrete variable.
    pub discrete: DiscreteId,
    /// The values for which the equation is active.
    pub values: Vec<u32>,
}

/// How a holding constraint (static friction: a bounded force keeps `g = 0`) gives way when
/// an impulse would have to pass through it: a bounded force carries no impulse, so the
/// impulse equations leave the constraint out, and if `g ≠ 0` afterwards the component's
/// mode switches by the sign of `g`.
#[derive(Clone, Debug)]
pub struct Release {
    /// The mode variable to switch.
    pub discrete: DiscreteId,
    /// The mode to enter if the impulse leaves `g > 0`.
    pub positive: u32,
    /// The mode to enter if it leaves `g < 0`.
    pub negative: u32,
    /// The force (or torque) that holds the constraint.
    pub force: VarId,
}

/// An equation `residual = 0` stated by a component.
#[derive(Clone, Debug)]
pub struct Equation {
    /// The residual.
    pub residual: Expr,
    /// Active only in these modes, or always.
    pub when: Option<ModeSet>,
    /// The instance that states it (`None`: a connection equation).
    pub owner: Option<InstanceId>,
    /// For a holding constraint, how it gives way under an impulse.
    pub release: Option<Release>,
}

/// A component instance in the model graph.
#[derive(Clone, Debug)]
pub struct InstanceInfo {
    /// The hierarchical name (`""` for the model root).
    pub path: String,
    /// The library type name.
    pub type_name: &'static str,
    /// The enclosing instance.
    pub parent: Option<InstanceId>,
    /// Its node in the graph.
    pub node: NodeIndex,
}

/// A component instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct InstanceId(pub u32);

/// A connector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ConnectorId(pub u32);

/// What the model knows about a connector.
#[derive(Clone, Debug)]
pub struct ConnectorInfo {
    /// The hierarchical name.
    pub path: String,
    /// The domain.
    pub domain: Domain,
    /// Input, output or acausal.
    pub causality: Causality,
    /// The across variable, or the signal.
    pub across: VarId,
    /// The through variable of a physical connector.
    pub through: Option<VarId>,
    /// The instance that declares it.
    pub owner: InstanceId,
}

/// Stored energy stated by a component (kinetic, magnetic, elastic), used to report the
/// energy an impulse dissipates.
#[derive(Clone, Debug)]
pub struct EnergyTerm {
    /// The instance.
    pub owner: InstanceId,
    /// The energy as an expression of its variables.
    pub energy: Expr,
}

/// A model: the component graph and everything its components state.
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) name: String,
    pub(crate) vars: Vec<VarInfo>,
    pub(crate) params: Vec<ParamInfo>,
    pub(crate) relations: Vec<ParamRelation>,
    pub(crate) discretes: Vec<DiscreteInfo>,
    pub(crate) equations: Vec<Equation>,
    pub(crate) transitions: Vec<(InstanceId, Transition)>,
    pub(crate) energies: Vec<EnergyTerm>,
    pub(crate) powers: Vec<PowerTerm>,
    pub(crate) instances: Vec<InstanceInfo>,
    pub(crate) connectors: Vec<ConnectorInfo>,
    pub(crate) connections: Vec<(ConnectorId, ConnectorId)>,
    pub(crate) graph: UnGraph<InstanceId, (ConnectorId, ConnectorId)>,
    connector_paths: HashMap<String, ConnectorId>,
    names: HashMap<String, ()>,
}

impl Model {
    /// An empty model.
    pub fn new(name: impl Into<String>) -> Model {
        let mut graph = UnGraph::new_undirected();
        let node = graph.add_node(InstanceId(0));
        Model {
            name: name.into(),
            vars: Vec::new(),
            params: Vec::new(),
            relations: Vec::new(),
            discretes: Vec::new(),
            equations: Vec::new(),
            transitions: Vec::new(),
            energies: Vec::new(),
            powers: Vec::new(),
            instances: vec![InstanceInfo {
                path: String::new(),
                type_name: "Model",
                parent: None,
                node,
            }],
            connectors: Vec::new(),
            connections: Vec::new(),
            graph,
            connector_paths: HashMap::default(),
            names: HashMap::default(),
        }
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The root scope, for adding components and connections.
    pub fn root(&mut self) -> Scope<'_> {
        Scope {
            model: self,
            instance: InstanceId(0),
        }
    }

    /// Adds a component instance at the top level.
    pub fn add(&mut self, name: &str, component: impl Component) -> Result<InstanceId, ModelError> {
        self.root().add(name, component)
    }

    /// Connects two connectors by hierarchical path (`"motor.flange"`).
    pub fn connect(&mut self, a: &str, b: &str) -> Result<(), ModelError> {
        self.root().connect(a, b)
    }

    /// The variables, indexed by [`VarId`].
    pub fn vars(&self) -> &[VarInfo] {
        &self.vars
    }

    /// The parameters, indexed by [`ParamId`].
    pub fn params(&self) -> &[ParamInfo] {
        &self.params
    }

    /// The relations between parameters that every change of their values keeps.
    pub fn relations(&self) -> &[ParamRelation] {
        &self.relations
    }

    /// The discrete variables, indexed by [`DiscreteId`].
    pub fn discretes(&self) -> &[DiscreteInfo] {
        &self.discretes
    }

    /// The component instances (index 0 is the model root).
    pub fn instances(&self) -> &[InstanceInfo] {
        &self.instances
    }

    /// The connectors.
    pub fn connectors(&self) -> &[ConnectorInfo] {
        &self.connectors
    }

    /// The equations as stated.
    pub fn equations(&self) -> &[Equation] {
        &self.equations
    }

    /// The transitions, with the instance that declares each.
    pub fn transitions(&self) -> &[(InstanceId, Transition)] {
        &self.transitions
    }

    /// The stored-energy terms.
    pub fn energies(&self) -> &[EnergyTerm] {
        &self.energies
    }

    /// The supplied and dissipated powers the components declared.
    pub fn powers(&self) -> &[PowerTerm] {
        &self.powers
    }

    /// The connections made.
    pub fn connections(&self) -> &[(ConnectorId, ConnectorId)] {
        &self.connections
    }

    /// The component graph (nodes: instances; edges: connections).
    pub fn graph(&self) -> &UnGraph<InstanceId, (ConnectorId, ConnectorId)> {
        &self.graph
    }

    /// The hierarchical name of an instance (`"(model)"` for the root).
    pub fn instance_path(&self, id: InstanceId) -> String {
        let p = &self.instances[id.0 as usize].path;
        if p.is_empty() {
            format!("({})", self.name)
        } else {
            p.clone()
        }
    }

    /// The variable with this hierarchical name.
    pub fn var_id(&self, path: &str) -> Result<VarId, ModelError> {
        self.vars
            .iter()
            .position(|v| v.path == path)
            .map(|i| VarId(i as u32))
            .ok_or_else(|| ModelError::UnknownVariable {
                path: path.into(),
                nearest: nearest(path, self.vars.iter().map(|v| v.path.as_str())),
            })
    }

    /// The parameter with this hierarchical name.
    pub fn param_id(&self, path: &str) -> Result<ParamId, ModelError> {
        self.params
            .iter()
            .position(|p| p.path == path)
            .map(|i| ParamId(i as u32))
            .ok_or_else(|| ModelError::UnknownParameter {
                path: path.into(),
                nearest: nearest(path, self.params.iter().map(|p| p.path.as_str())),
            })
    }

    /// The current parameter values, indexed by [`ParamId`].
    pub fn param_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }

    /// Checks `value` against the parameter's range.
    pub fn check_param(&self, id: ParamId, value: f64) -> Result<(), ModelError> {
        let Some(p) = self.params.get(id.index()) else {
            return Err(ModelError::UnknownParameter {
                path: format!("#{}", id.index()),
                nearest: None,
            });
        };
        match p.check.violation(value) {
            None => Ok(()),
            Some(reason) => Err(self.invalid(id, value, reason)),
        }
    }

    /// Checks a whole set of parameter values, indexed by [`ParamId`]: each against its
    /// range and every [`ParamRelation`] among them.
    pub fn check_params(&self, values: &[f64]) -> Result<(), ModelError> {
        if values.len() != self.params.len() {
            return Err(ModelError::ParameterCount {
                given: values.len(),
                expected: self.params.len(),
            });
        }
        for (i, &v) in values.iter().enumerate() {
            self.check_param(ParamId(i as u32), v)?;
        }
        self.relations
            .iter()
            .try_for_each(|r| self.check_relation(r, values))
    }

    /// `Ok` if `r` holds for `values`, else the error naming its parameter.
    fn check_relation(&self, r: &ParamRelation, values: &[f64]) -> Result<(), ModelError> {
        self.check_relation_of(r, values[r.param.index()], values[r.other.index()])
    }

    /// `Ok` if `r` holds with `a` for its parameter and `b` for the other.
    fn check_relation_of(&self, r: &ParamRelation, a: f64, b: f64) -> Result<(), ModelError> {
        if r.order.holds(a, b) {
            return Ok(());
        }
        let (component, parameter) = split_path(&self.params[r.param.index()].path);
        let (_, other) = split_path(&self.params[r.other.index()].path);
        Err(ModelError::RelationBroken {
            component: component.into(),
            parameter: parameter.into(),
            value: a,
            order: r.order.words(),
            other: other.into(),
            other_value: b,
        })
    }

    /// The error of parameter `id` given `value`.
    fn invalid(&self, id: ParamId, value: f64, reason: String) -> ModelError {
        let (component, parameter) = split_path(&self.params[id.index()].path);
        ModelError::InvalidParameter {
            component: component.into(),
            parameter: parameter.into(),
            value,
            reason,
        }
    }

    /// Sets a parameter's default value, checked against its range and its relations with
    /// the others; on an error nothing changes.
    pub fn set_param(&mut self, path: &str, value: f64) -> Result<(), ModelError> {
        let id = self.param_id(path)?;
        self.check_param(id, value)?;
        let value_of = |p: ParamId| {
            if p == id {
                value
            } else {
                self.params[p.index()].value
            }
        };
        (self.relations.iter())
            .filter(|r| r.param == id || r.other == id)
            .try_for_each(|r| self.check_relation_of(r, value_of(r.param), value_of(r.other)))?;
        self.params[id.index()].value = value;
        Ok(())
    }

    /// The connector with this hierarchical name.
    pub fn connector(&self, path: &str) -> Result<&ConnectorInfo, ModelError> {
        self.lookup_connector(path)
            .map(|c| &self.connectors[c.0 as usize])
    }

    fn lookup_connector(&self, path: &str) -> Result<ConnectorId, ModelError> {
        if let Some(&c) = self.connector_paths.get(path) {
            return Ok(c);
        }
        // Name what the path points into, and what that component offers.
        let (owner, _) = split_path(path);
        let component = self
            .instances
            .iter()
            .position(|i| i.path == owner && !owner.is_empty());
        let available = match component {
            Some(_) => {
                let prefix = format!("{owner}.");
                let mut names: Vec<String> = self
                    .connector_paths
                    .keys()
                    .filter_map(|k| k.strip_prefix(&prefix))
                    .filter(|rest| !rest.contains('.'))
                    .map(String::from)
                    .collect();
                names.sort();
                names
            }
            None => Vec::new(),
        };
        Err(ModelError::UnknownConnector {
            connector: path.into(),
            component: component.map(|_| owner.to_string()),
            available,
        })
    }

    fn register_name(&mut self, path: &str) -> Result<(), ModelError> {
        if self.names.insert(path.to_string(), ()).is_some() {
            return Err(ModelError::DuplicateName { path: path.into() });
        }
        Ok(())
    }

    /// A printable description of a mode vector (only the modes, not segments).
    pub fn describe_mode(&self, d: &[u32]) -> String {
        let parts: Vec<String> = self
            .discretes
            .iter()
            .zip(d)
            .filter(|(info, _)| info.is_mode())
            .map(|(info, v)| format!("{}={}", info.path, info.value_name(*v)))
            .collect();
        parts.join(", ")
    }
}

impl Names for Model {
    fn var_name(&self, v: VarId) -> String {
        self.vars
            .get(v.index())
            .map_or_else(|| format!("v{}", v.0), |i| i.path.clone())
    }
    fn param_name(&self, p: ParamId) -> String {
        self.params
            .get(p.index())
            .map_or_else(|| format!("p{}", p.0), |i| i.path.clone())
    }
    fn discrete_name(&self, d: DiscreteId) -> String {
        self.discretes
            .get(d.index())
            .map_or_else(|| format!("d{}", d.0), |i| i.path.clone())
    }
}

/// Splits `a.b.c` into `("a.b", "c")`.
pub fn split_path(path: &str) -> (&str, &str) {
    match path.rfind('.') {
        Some(i) => (&path[..i], &path[i + 1..]),
        None => ("", path),
    }
}

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// A component's view of the model while it builds: every name it declares is prefixed with
/// the instance's path.
pub struct Scope<'m> {
    model: &'m mut Model,
    instance: InstanceId,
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

    /// Sets the start value of a variable this instance declared.
    pub fn set_start(&mut self, var: &Expr, start: impl Into<Expr>) -> Result<(), ModelError> {
        let start = start.into();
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
        self.model.vars[id.index()].start = Some(start);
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
                equation: format!("{} = 0", crate::expr::format_number(c)),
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
        let table = Arc::new(Table1d::new(path.clone(), xs, ys)?);
        if let Some(c) = table.as_constant() {
            return Ok(Expr::c(c));
        }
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
    }
}
