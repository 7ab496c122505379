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

use crate::model::connector::{Causality, Domain};
use crate::model::error::{nearest, ModelError};
use crate::model::expr::{Expr, Names};
use crate::model::hybrid::Transition;
use crate::model::ids::{DiscreteId, ParamId, VarId};
use crate::model::table::Table1d;
use crate::model::{Check, Component, ParamRelation, Scope};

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
    /// Whether `start` is only where iterations begin (a guess for an algebraic variable,
    /// such as a battery's terminal voltage), not an initial value: a tie to another
    /// variable overrides a guess silently, but never an initial value.
    pub start_is_guess: bool,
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

/// Which way a declared power flows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PowerKind {
    /// Delivered into the model from outside it (a source's work, gravity's).
    Supplied,
    /// Turned into heat (never negative for a passive element).
    Dissipated,
}

/// A power stated by a component.
#[derive(Clone, Debug)]
pub struct PowerTerm {
    /// The instance.
    pub owner: InstanceId,
    /// Supplied or dissipated.
    pub kind: PowerKind,
    /// The power (W) as an expression of its variables.
    pub power: Expr,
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
    pub(super) connector_paths: HashMap<String, ConnectorId>,
    /// Other names of parameters: a component's key that sets a parameter of one of its
    /// parts (`motor.w0` for `motor.rotor.w0`, [`Scope::expose_param`]).
    pub(super) param_aliases: HashMap<String, ParamId>,
    pub(super) names: HashMap<String, ()>,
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
            param_aliases: HashMap::default(),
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

    /// The connection sets: the connectors joined directly or through others, each set in
    /// ascending order of connector id, the sets in a fixed order (of their representatives
    /// in the union of the connections, in the order connected).
    pub fn connection_sets(&self) -> Vec<Vec<ConnectorId>> {
        let mut uf = petgraph::unionfind::UnionFind::<usize>::new(self.connectors.len());
        for (a, b) in &self.connections {
            uf.union(a.0 as usize, b.0 as usize);
        }
        let mut sets: std::collections::BTreeMap<usize, Vec<ConnectorId>> = Default::default();
        for i in 0..self.connectors.len() {
            sets.entry(uf.find(i))
                .or_default()
                .push(ConnectorId(i as u32));
        }
        sets.into_values().collect()
    }

    /// The signal inputs no output drives: the first input of each connection set of
    /// signals without an output. A model with any cannot be built into a system; an FMU
    /// offers them to its importer.
    pub fn undriven_inputs(&self) -> Vec<ConnectorId> {
        let is = |c: &ConnectorId, causality: Causality| {
            self.connectors[c.0 as usize].causality == causality
        };
        self.connection_sets()
            .into_iter()
            .filter(|set| self.connectors[set[0].0 as usize].domain.is_signal())
            .filter(|set| !set.iter().any(|c| is(c, Causality::Output)))
            .filter_map(|set| set.into_iter().find(|c| is(c, Causality::Input)))
            .collect()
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
        if let Some(i) = self.params.iter().position(|p| p.path == path) {
            return Ok(ParamId(i as u32));
        }
        if let Some(&id) = self.param_aliases.get(path) {
            return Ok(id);
        }
        Err(ModelError::UnknownParameter {
            path: path.into(),
            nearest: self.nearest_param(path),
        })
    }

    /// The parameter name nearest `path`: first a key of the same instance that sets a
    /// parameter of the same name (`motor.J` finds `motor.j_r`, which sets `motor.rotor.J`),
    /// else the nearest in spelling among parameters and keys.
    fn nearest_param(&self, path: &str) -> Option<String> {
        let (instance, name) = split_path(path);
        let mut keys: Vec<&str> = (self.param_aliases.iter())
            .filter(|(alias, id)| {
                split_path(alias).0 == instance
                    && split_path(&self.params[id.index()].path).1 == name
            })
            .map(|(alias, _)| alias.as_str())
            .collect();
        keys.sort_unstable();
        if let Some(key) = keys.first() {
            return Some(key.to_string());
        }
        let names = (self.params.iter().map(|p| p.path.as_str()))
            .chain(self.param_aliases.keys().map(String::as_str));
        nearest(path, names)
    }

    /// The other names of parameters (a component's key that sets one of its parts'), with
    /// the parameter each names.
    pub fn param_aliases(&self) -> impl Iterator<Item = (&str, ParamId)> {
        self.param_aliases.iter().map(|(a, id)| (a.as_str(), *id))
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
    pub(super) fn check_relation_of(
        &self,
        r: &ParamRelation,
        a: f64,
        b: f64,
    ) -> Result<(), ModelError> {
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

    pub(super) fn lookup_connector(&self, path: &str) -> Result<ConnectorId, ModelError> {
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

    pub(super) fn register_name(&mut self, path: &str) -> Result<(), ModelError> {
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
