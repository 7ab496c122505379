//! The thermal domain (MSL `Thermal.HeatTransfer`): heat ports carry a temperature `T` (K)
//! and a heat flow `Q_flow` (W, positive into the component), and a port takes in the power
//! `Q_flow` itself. A heat capacitor stores heat, a conductor passes it on, a fixed
//! temperature or a prescribed heat flow brings it from outside the model, a sensor reads a
//! temperature. Dissipative components with a heat port (the
//! [`HeatingResistor`](crate::electrical::HeatingResistor)) send what they dissipate through
//! it, so that the energy ledger follows it into the capacitors.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Domain, ModelError, Scope};
use serde::{Deserialize, Serialize};

/// A lumped heat capacity (MSL `HeatCapacitor`): `C·der(T) = port.Q_flow`, `T(0) = T0`.
/// Stores `C·(T − T0)`, the heat taken in since the start. `C` must be positive, `T0`
/// positive (kelvin).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeatCapacitor {
    /// The heat capacity (J/K).
    #[serde(rename = "C")]
    pub c: f64,
    /// The temperature at the start (K).
    #[serde(rename = "T0")]
    pub t0: f64,
}

impl Default for HeatCapacitor {
    /// 1 kJ/K at 20 °C (293.15 K).
    fn default() -> Self {
        HeatCapacitor { c: 1e3, t0: 293.15 }
    }
}

impl Component for HeatCapacitor {
    fn type_name(&self) -> &'static str {
        "HeatCapacitor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let c = s.param("C", self.c, "J/K", Check::Positive)?;
        let t0 = s.param("T0", self.t0, "K", Check::Positive)?;
        let port = s.port("port", Domain::Thermal)?;
        let t = port.temperature().clone();
        s.set_start(&t, &t0)?;
        // What it holds above its start: C·T would count some 3e5 J per kJ/K of capacity at
        // room temperature, and the ledger's throughput with it.
        s.energy(&c * (&t - t0));
        s.eq(c * der(&t), port.heat_flow().clone())
    }
}

/// A thermal conductance between two heat ports (MSL `ThermalConductor`):
/// `Q_flow = G·(port_a.T − port_b.T)`, `port_a.Q_flow = Q_flow`, `port_b.Q_flow = −Q_flow`.
/// Passes heat on without storing or losing any. `G` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThermalConductor {
    /// The thermal conductance (W/K).
    #[serde(rename = "G")]
    pub g: f64,
}

impl Default for ThermalConductor {
    /// 1 W/K.
    fn default() -> Self {
        ThermalConductor { g: 1.0 }
    }
}

impl Component for ThermalConductor {
    fn type_name(&self) -> &'static str {
        "ThermalConductor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let g = s.param("G", self.g, "W/K", Check::Positive)?;
        let a = s.port("port_a", Domain::Thermal)?;
        let b = s.port("port_b", Domain::Thermal)?;
        let q = s.var("Q_flow", "W")?;
        s.eq(&q, g * (a.temperature() - b.temperature()))?;
        s.eq(a.heat_flow(), &q)?;
        s.eq(b.heat_flow(), -q)
    }
}

/// A heat port held at a fixed temperature (MSL `FixedTemperature`): `port.T = T`; the
/// surroundings take or give whatever heat flows, supplied from outside the model. `T` must be
/// positive (kelvin).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FixedTemperature {
    /// The temperature (K).
    #[serde(rename = "T")]
    pub t: f64,
}

impl Default for FixedTemperature {
    /// 20 °C (293.15 K).
    fn default() -> Self {
        FixedTemperature { t: 293.15 }
    }
}

impl Component for FixedTemperature {
    fn type_name(&self) -> &'static str {
        "FixedTemperature"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let t = s.param("T", self.t, "K", Check::Positive)?;
        let port = s.port("port", Domain::Thermal)?;
        s.supply(-port.heat_flow().clone());
        s.eq(port.temperature().clone(), t)
    }
}

/// Drives the real input `Q_flow` (W) into its heat port (MSL `PrescribedHeatFlow`):
/// `port.Q_flow = −Q_flow`, supplied from outside the model.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PrescribedHeatFlow;

impl Component for PrescribedHeatFlow {
    fn type_name(&self) -> &'static str {
        "PrescribedHeatFlow"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let q = s.input("Q_flow", Domain::Real)?;
        let port = s.port("port", Domain::Thermal)?;
        s.supply(q.clone());
        s.eq(port.heat_flow().clone(), -q)
    }
}

/// Measures its heat port's temperature (MSL `TemperatureSensor`): output `T` (K); takes no
/// heat.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TemperatureSensor;

impl Component for TemperatureSensor {
    fn type_name(&self) -> &'static str {
        "TemperatureSensor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let port = s.port("port", Domain::Thermal)?;
        let t = s.output("T", Domain::Real)?;
        s.eq(port.heat_flow().clone(), 0.0)?;
        s.eq(t, port.temperature().clone())
    }
}

/// Heat passed between a solid and a fluid by convection (MSL `Convection`): the real input
/// `Gc` (W/K, the convective conductance, e.g. from a fan's speed),
/// `Q_flow = Gc·(solid.T − fluid.T)`, `solid.Q_flow = Q_flow`, `fluid.Q_flow = −Q_flow`. As a
/// [`ThermalConductor`] whose conductance is a signal; keep `Gc` from going negative.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Convection;

impl Component for Convection {
    fn type_name(&self) -> &'static str {
        "Convection"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let gc = s.input("Gc", Domain::Real)?;
        let solid = s.port("solid", Domain::Thermal)?;
        let fluid = s.port("fluid", Domain::Thermal)?;
        let q = s.var("Q_flow", "W")?;
        s.eq(&q, gc * (solid.temperature() - fluid.temperature()))?;
        s.eq(solid.heat_flow(), &q)?;
        s.eq(fluid.heat_flow(), -q)
    }
}
