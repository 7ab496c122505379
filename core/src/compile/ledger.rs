//! What the components state about energy, gathered for a run's energy ledger.
//!
//! Each component may declare the energy it stores ([`Scope::energy`](crate::Scope::energy)),
//! the power it supplies from outside the model ([`Scope::supply`](crate::Scope::supply):
//! sources, gravity) and the power it turns into heat
//! ([`Scope::dissipation`](crate::Scope::dissipation): resistors, dampers, friction). The
//! power it takes in at its ports is `Σ across·through` over its physical connectors (the
//! through variable is positive into the component; a heat port's heat flow is its power).
//! Over a run, each component's stored energy must change by what its ports took in, plus
//! what it supplied, less what it dissipated: a component that forgets a declaration, or
//! whose equations break the balance, shows a residual. The integration over the run is the
//! engine's.

use crate::compile::tape::{EvalError, InputLayout, Instant, Tape, TapeWorkspace};
use crate::model::connector::Domain;
use crate::model::error::ModelError;
use crate::model::expr::Expr;
use crate::model::ids::VarId;
use crate::model::{InstanceId, Model, PowerKind};

/// A physical connector of a ledger element: its across and through variables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PortVars {
    /// `w`, `v` (translational), the potential or the temperature.
    pub across: VarId,
    /// `tau`, `f`, `i` or `Q_flow`, positive into the component.
    pub through: VarId,
    /// Whether it is a heat port, whose through variable is the power it takes in.
    pub heat: bool,
}

impl PortVars {
    /// The power the port takes in: `across·through`, or a heat port's heat flow.
    pub fn power(&self) -> Expr {
        if self.heat {
            Expr::var(self.through)
        } else {
            Expr::var(self.across) * Expr::var(self.through)
        }
    }
}

/// A component with a balance of its own: one that has physical connectors or declares
/// stored energy or power.
#[derive(Clone, Debug)]
pub struct LedgerElement {
    /// The instance.
    pub instance: InstanceId,
    /// Its path in the model.
    pub path: String,
    /// Its physical connectors.
    pub ports: Vec<PortVars>,
}

/// The powers of one element, in the order of [`LedgerSpec::powers`].
pub const POWERS_PER_ELEMENT: usize = 3;
/// The index of the power taken in at the ports.
pub const PORT_POWER: usize = 0;
/// The index of the supplied power.
pub const SUPPLIED_POWER: usize = 1;
/// The index of the dissipated power.
pub const DISSIPATED_POWER: usize = 2;

/// The ledger's elements with their power and stored-energy expressions.
#[derive(Debug)]
pub struct LedgerSpec {
    /// The elements, in instance order.
    pub elements: Vec<LedgerElement>,
    /// For each element, [`POWERS_PER_ELEMENT`] expressions: the power taken in at its
    /// ports, the power it supplies and the power it dissipates.
    pub powers: Vec<Expr>,
    /// Each element's stored energy, over every model variable.
    stored: Tape,
}

impl LedgerSpec {
    /// Gathers the elements of `model`; `unbound` names the component whose stored energy
    /// cannot be evaluated from values (it reads a derivative).
    pub(crate) fn new(
        model: &Model,
        unbound: impl Fn(InstanceId, &crate::compile::tape::UnboundInput) -> ModelError,
    ) -> Result<LedgerSpec, ModelError> {
        let n = model.instances().len();
        let mut ports: Vec<Vec<PortVars>> = vec![Vec::new(); n];
        for c in model.connectors() {
            if let Some(through) = c.through {
                ports[c.owner.0 as usize].push(PortVars {
                    across: c.across,
                    through,
                    heat: c.domain == Domain::Thermal,
                });
            }
        }
        let mut stored = vec![Expr::zero(); n];
        let mut declares = vec![false; n];
        for term in model.energies() {
            let k = term.owner.0 as usize;
            stored[k] = &stored[k] + &term.energy;
            declares[k] = true;
        }
        let mut supplied = vec![Expr::zero(); n];
        let mut dissipated = vec![Expr::zero(); n];
        for term in model.powers() {
            let k = term.owner.0 as usize;
            let sum = match term.kind {
                PowerKind::Supplied => &mut supplied[k],
                PowerKind::Dissipated => &mut dissipated[k],
            };
            *sum = &*sum + &term.power;
            declares[k] = true;
        }
        let mut elements = Vec::new();
        let mut powers = Vec::new();
        let mut stored_exprs = Vec::new();
        for k in 0..n {
            if ports[k].is_empty() && !declares[k] {
                continue;
            }
            let port_power = (ports[k].iter()).fold(Expr::zero(), |acc, p| acc + p.power());
            powers.push(port_power);
            powers.push(supplied[k].clone());
            powers.push(dissipated[k].clone());
            stored_exprs.push(stored[k].clone());
            let instance = InstanceId(k as u32);
            elements.push(LedgerElement {
                instance,
                path: model.instance_path(instance),
                ports: std::mem::take(&mut ports[k]),
            });
        }
        let all: Vec<VarId> = (0..model.vars().len() as u32).map(VarId).collect();
        let stored = Tape::compile(
            &stored_exprs,
            &InputLayout::from_vars(&all),
            "stored energy",
        )
        .map_err(|e| {
            let k = stored_exprs
                .iter()
                .position(|s| s.vars().contains(&e.var) || s.ders().contains(&e.var))
                .unwrap_or(0);
            unbound(elements[k].instance, &e)
        })?;
        Ok(LedgerSpec {
            elements,
            powers,
            stored,
        })
    }

    /// Buffers for [`LedgerSpec::stored`].
    pub fn workspace(&self) -> TapeWorkspace {
        self.stored.workspace()
    }

    /// Each element's stored energy for `values` (every variable), into `out`.
    pub fn stored(
        &self,
        at: Instant,
        values: &[f64],
        ws: &mut TapeWorkspace,
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.stored.eval_into(&at.args(values), ws, out)
    }

    /// The total stored energy for `values`; NaN where it cannot be evaluated.
    pub(crate) fn total_stored(&self, at: Instant, values: &[f64], ws: &mut TapeWorkspace) -> f64 {
        match self.stored.eval(&at.args(values), ws) {
            Ok(()) => (0..self.stored.n_outputs())
                .map(|k| self.stored.output(ws, k))
                .sum(),
            Err(_) => f64::NAN,
        }
    }
}
