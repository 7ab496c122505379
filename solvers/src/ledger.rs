//! The energy ledger of a run: per component, the energy stored at the start and the end,
//! the work taken in at its connectors, supplied from outside the model and dissipated, the
//! energy lost at events, and the residual of its balance.
//!
//! The powers the components declare ([`clutchwork_core::compile::ledger`]) are integrated over each
//! accepted step by two-point Gauss–Legendre quadrature on the integrator's dense output
//! (exact for cubics; three points gave the same residuals to 1 % at half again the cost),
//! so the quadrature adds nothing that matters to the integration error. An impulse `ẑ` through a connector whose across
//! variable jumps from `a⁻` to `a⁺` does the work `ẑ·(a⁻ + a⁺)/2`, which is exact for
//! inertias and masses: an inertia's stored energy changes by what its flanges' impulses
//! did, and a clutch locking absorbs the rest as its loss. A balance that closes over every
//! component is the strongest general check of a run: of the integration, the event
//! handling and each component's equations against its declarations.

use clutchwork_core::compile::ledger::{
    LedgerSpec, DISSIPATED_POWER, PORT_POWER, POWERS_PER_ELEMENT, SUPPLIED_POWER,
};
use clutchwork_core::compile::tape::{EvalError, Instant, Tape, TapeWorkspace};
use clutchwork_core::VarId;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// One component's energy over a run (J).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ComponentEnergy {
    /// The component's path.
    pub component: String,
    /// Stored at the start (after the initial event's consistent start values).
    pub stored_start: f64,
    /// Stored at the end.
    pub stored_end: f64,
    /// Taken in at its connectors, by continuous flow and by impulses (negative: given out).
    pub port_work: f64,
    /// Delivered into the model from outside it (a source's work; negative: absorbed).
    pub supplied: f64,
    /// Turned into heat while the run flowed.
    pub dissipated: f64,
    /// Lost at events beyond what its stored energy gained: absorbed by its impulses (a
    /// clutch locking) and re-initialisations. Negative: delivered at events (a prescribed
    /// speed that jumps).
    pub lost_at_events: f64,
    /// `stored_end − stored_start − (port_work + supplied − dissipated − lost_at_events)`:
    /// zero but for the integration error.
    pub residual: f64,
}

/// The energy ledger of a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// Every component with connectors or declared energies, in the model's order.
    pub components: Vec<ComponentEnergy>,
    /// The energy that flowed through the model (J): the larger of what came in (stored at
    /// the start, supplied, delivered at events, what a store holds below its zero at the
    /// end) and what went out (stored at the end, dissipated, absorbed by sources, lost at
    /// events, a store's start below its zero).
    pub throughput: f64,
    /// The sum of the components' residuals (J).
    pub residual: f64,
}

impl EnergyLedger {
    /// The entry of `component`.
    pub fn component(&self, component: &str) -> Option<&ComponentEnergy> {
        self.components.iter().find(|c| c.component == component)
    }

    /// The largest residual of any component, and of the whole, relative to the
    /// throughput (0 when no energy flowed).
    pub fn relative_residual(&self) -> f64 {
        if self.throughput == 0.0 {
            return 0.0;
        }
        self.components
            .iter()
            .map(|c| c.residual.abs())
            .fold(self.residual.abs(), f64::max)
            / self.throughput
    }

    /// The energy lost at events by all components (J): the events' `energy_lost`, summed.
    pub fn lost_at_events(&self) -> f64 {
        self.components.iter().map(|c| c.lost_at_events).sum()
    }

    /// The energy dissipated by all components while the run flowed (J).
    pub fn dissipated(&self) -> f64 {
        self.components.iter().map(|c| c.dissipated).sum()
    }

    /// The energy supplied by all components (J).
    pub fn supplied(&self) -> f64 {
        self.components.iter().map(|c| c.supplied).sum()
    }
}

/// The abscissae (on `[-1, 1]`, ±1/√3) and weights of two-point Gauss–Legendre quadrature.
const GAUSS: [(f64, f64); 2] = [
    (-0.577_350_269_189_625_8, 1.0),
    (0.577_350_269_189_625_8, 1.0),
];

/// The ledger while a run goes on.
pub(crate) struct LedgerRun<'s> {
    spec: &'s LedgerSpec,
    /// Off, every method does nothing and the ledger is empty.
    enabled: bool,
    entries: Vec<ComponentEnergy>,
    started: bool,
    stored_ws: TapeWorkspace,
    stored: Vec<f64>,
    /// Each element's stored energy at the start of the current event.
    event_start: Vec<f64>,
    /// The powers at a quadrature node.
    powers: Vec<f64>,
}

impl<'s> LedgerRun<'s> {
    pub fn new(spec: &'s LedgerSpec, enabled: bool) -> LedgerRun<'s> {
        let n = spec.elements.len();
        LedgerRun {
            spec,
            enabled,
            entries: spec
                .elements
                .iter()
                .map(|e| ComponentEnergy {
                    component: e.path.clone(),
                    ..ComponentEnergy::default()
                })
                .collect(),
            started: false,
            stored_ws: spec.workspace(),
            stored: vec![0.0; n],
            event_start: vec![0.0; n],
            powers: vec![0.0; spec.powers.len()],
        }
    }

    fn eval_stored(&mut self, at: Instant, values: &[f64]) -> Result<(), EvalError> {
        self.spec
            .stored(at, values, &mut self.stored_ws, &mut self.stored)
    }

    /// An event begins at `values` (every variable, consistent): the first one starts the
    /// ledger.
    pub fn event_begins(&mut self, at: Instant, values: &[f64]) -> Result<(), EvalError> {
        if !self.enabled {
            return Ok(());
        }
        self.eval_stored(at, values)?;
        self.event_start.copy_from_slice(&self.stored);
        if !self.started {
            self.started = true;
            for (e, &s) in self.entries.iter_mut().zip(&self.stored) {
                e.stored_start = s;
            }
        }
        Ok(())
    }

    /// An impulse took `before` to `after` (every variable; the states and their aliases
    /// jumped) with `impulses` through the connectors.
    pub fn impulse(&mut self, before: &[f64], after: &[f64], impulses: &[(VarId, f64)]) {
        if impulses.is_empty() || !self.enabled {
            return;
        }
        for (entry, element) in self.entries.iter_mut().zip(&self.spec.elements) {
            for port in &element.ports {
                if let Some((_, z)) = impulses.iter().find(|(v, _)| *v == port.through) {
                    // An impulse of heat is energy itself; any other does work at the mean
                    // of its across variable over the jump.
                    let mean = 0.5 * (before[port.across.index()] + after[port.across.index()]);
                    let work = if port.heat { *z } else { z * mean };
                    entry.port_work += work;
                    entry.lost_at_events += work;
                }
            }
        }
    }

    /// The event ended at `values`: what each component's stored energy gained there is not
    /// lost.
    pub fn event_ends(&mut self, at: Instant, values: &[f64]) -> Result<(), EvalError> {
        if !self.enabled {
            return Ok(());
        }
        self.eval_stored(at, values)?;
        for ((e, &after), &before) in self
            .entries
            .iter_mut()
            .zip(&self.stored)
            .zip(&self.event_start)
        {
            e.lost_at_events -= after - before;
        }
        Ok(())
    }

    /// Adds the powers' integrals over `(a, b]` along the trajectory; `powers(t, out)`
    /// writes them at time `t` (every element's [`POWERS_PER_ELEMENT`]).
    pub fn integrate<E>(
        &mut self,
        a: f64,
        b: f64,
        mut powers: impl FnMut(f64, &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        if b <= a || !self.enabled {
            return Ok(());
        }
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        for (node, weight) in GAUSS {
            powers(mid + half * node, &mut self.powers)?;
            let p = &self.powers;
            let w = weight * half;
            for (k, e) in self.entries.iter_mut().enumerate() {
                let at = &p[k * POWERS_PER_ELEMENT..(k + 1) * POWERS_PER_ELEMENT];
                e.port_work += w * at[PORT_POWER];
                e.supplied += w * at[SUPPLIED_POWER];
                e.dissipated += w * at[DISSIPATED_POWER];
            }
        }
        Ok(())
    }

    /// The ledger, with the stored energies at the end of the run.
    pub fn finish(mut self, at: Instant, values: &[f64]) -> Result<EnergyLedger, EvalError> {
        if !self.enabled {
            return Ok(EnergyLedger::default());
        }
        self.eval_stored(at, values)?;
        let (mut came_in, mut went_out, mut residual) = (0.0, 0.0, 0.0);
        for (e, &s) in self.entries.iter_mut().zip(&self.stored) {
            e.stored_end = s;
            e.residual = e.stored_end
                - e.stored_start
                - (e.port_work + e.supplied - e.dissipated - e.lost_at_events);
            residual += e.residual;
            // A store below its zero (a heat capacity's energy is its heat above its start
            // temperature, which cooling makes negative) gave what it holds below it.
            let (start, end) = (e.stored_start, e.stored_end);
            came_in += start.max(0.0) + (-end).max(0.0);
            came_in += e.supplied.max(0.0) + (-e.lost_at_events).max(0.0);
            went_out += end.max(0.0) + (-start).max(0.0);
            went_out += e.dissipated + (-e.supplied).max(0.0) + e.lost_at_events.max(0.0);
        }
        Ok(EnergyLedger {
            components: self.entries,
            throughput: f64::max(came_in, went_out),
            residual,
        })
    }
}

/// Evaluates the ledger's powers in one mode.
pub(crate) struct PowerProbe {
    tape: Arc<Tape>,
    ws: TapeWorkspace,
}

impl PowerProbe {
    pub fn new(tape: Arc<Tape>) -> PowerProbe {
        PowerProbe {
            ws: tape.workspace(),
            tape,
        }
    }

    /// The powers at `(at.t, x)`, into `out`.
    pub fn eval(&mut self, at: Instant, x: &[f64], out: &mut [f64]) -> Result<(), EvalError> {
        self.tape.eval_into(&at.args(x), &mut self.ws, out)
    }
}
