//! The component types a model file can name: every type of the library, registered once.
//!
//! What a file may write for a type comes from the type itself: its keys are the fields its
//! derived `Deserialize` reads, their defaults are its `Default` value, and their units are
//! those of the parameters its `build` declares under the same names, or for keys that set
//! no parameter of their own name (a machine's ratings, a schedule's times) its
//! [`Component::key_units`]; the tests check that these and the built parameters agree.
//! Adding a type to the library is one line here.

use std::sync::OnceLock;

use clutchwork_components::{
    continuous, controllers, electrical, friction, logical, math, periodic, rotational, signals,
    thermal, translational, tyre, vehicle,
};
use clutchwork_core::model::InstanceId;
use clutchwork_core::{Component, Model, ModelError, Scope};
use serde::de::DeserializeOwned;
use serde::Serialize;

use super::de::{field_names, from_node, DeError, Numbers};
use super::node::Node;

/// A component read from a file, ready to be added to a model.
pub trait LibraryComponent {
    /// Adds (a copy of) it to `scope` under `name`.
    fn add_to(&self, scope: &mut Scope, name: &str) -> Result<InstanceId, ModelError>;
    /// Its settings as JSON (for `list` and run summaries).
    fn settings(&self) -> serde_json::Value;
}

impl<T: Component + Clone + Serialize> LibraryComponent for T {
    fn add_to(&self, scope: &mut Scope, name: &str) -> Result<InstanceId, ModelError> {
        scope.add(name, self.clone())
    }
    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}

/// A reader of one component type from its table in a file.
type ReadFn = fn(&Node, &Numbers) -> Result<Box<dyn LibraryComponent>, DeError>;

/// A library component type as model files see it.
pub struct ComponentType {
    /// Its name ([`Component::type_name`]), the file's `type = "…"`.
    pub name: &'static str,
    /// The library module that defines it.
    pub module: &'static str,
    /// The keys its table may have (its fields, as deserialized).
    pub keys: &'static [&'static str],
    /// The units of keys that set no parameter of the same name.
    pub key_units: &'static [(&'static str, &'static str)],
    read: ReadFn,
    default: fn() -> Box<dyn LibraryComponent>,
}

impl ComponentType {
    /// Reads a component of this type from its table (without the `type` key).
    pub fn read(
        &self,
        table: &Node,
        numbers: &Numbers,
    ) -> Result<Box<dyn LibraryComponent>, DeError> {
        (self.read)(table, numbers)
    }

    /// An instance with every key at its default.
    pub fn default_instance(&self) -> Box<dyn LibraryComponent> {
        (self.default)()
    }

    /// The unit of `key` for an instance added to `scratch` as `name`: that of the built
    /// parameter it names, else the one registered here.
    pub fn unit_of(&self, scratch: &Model, name: &str, key: &str) -> Option<&'static str> {
        // A key names the instance's parameter, or one of its parts' (a machine's `w0`).
        let path = format!("{name}.{key}");
        (scratch.param_id(&path).ok())
            .map(|id| scratch.params()[id.index()].unit)
            .or_else(|| self.key_unit(key))
    }

    /// The unit registered for `key` (one that sets no parameter of its own name).
    pub fn key_unit(&self, key: &str) -> Option<&'static str> {
        self.key_units
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, u)| *u)
    }
}

fn read<T>(table: &Node, numbers: &Numbers) -> Result<Box<dyn LibraryComponent>, DeError>
where
    T: Component + Clone + Serialize + DeserializeOwned + 'static,
{
    Ok(Box::new(from_node::<T>(table, numbers)?))
}

fn default_of<T: Component + Clone + Serialize + Default + 'static>() -> Box<dyn LibraryComponent> {
    Box::new(T::default())
}

/// Registers each type once, by its path in the library: everything else comes from the
/// type ([`Component::type_name`], [`Component::key_units`], its fields and defaults).
macro_rules! library {
    ($($module:ident :: $ty:ident),* $(,)?) => {
        vec![$(ComponentType {
            name: <$module::$ty as Default>::default().type_name(),
            module: stringify!($module),
            keys: field_names::<$module::$ty>(),
            key_units: <$module::$ty as Default>::default().key_units(),
            read: read::<$module::$ty>,
            default: default_of::<$module::$ty>,
        }),*]
    };
}

/// Every component type, in library order.
pub fn library() -> &'static [ComponentType] {
    static LIBRARY: OnceLock<Vec<ComponentType>> = OnceLock::new();
    LIBRARY.get_or_init(|| {
        library![
            electrical::Ground,
            electrical::Resistor,
            electrical::HeatingResistor,
            electrical::Inductor,
            electrical::Capacitor,
            electrical::VoltageSource,
            electrical::CurrentSource,
            electrical::DcDcConverter,
            electrical::CurrentSensor,
            electrical::VoltageSensor,
            electrical::IdealSwitch,
            electrical::Emf,
            electrical::AirGapDc,
            electrical::DcPmMachine,
            electrical::DcEeMachine,
            electrical::Battery,
            rotational::Inertia,
            rotational::Fixed,
            rotational::TorqueSource,
            rotational::TorqueStep,
            rotational::QuadraticSpeedDependentTorque,
            rotational::LinearSpeedDependentTorque,
            rotational::SpeedSource,
            rotational::SpeedSensor,
            rotational::AngleSensor,
            rotational::TorqueSensor,
            rotational::PowerSensor,
            rotational::Spring,
            rotational::Damper,
            rotational::SpringDamper,
            rotational::ElastoBacklash,
            rotational::IdealPlanetary,
            rotational::IdealGear,
            friction::IdealClutch,
            friction::Clutch,
            friction::Brake,
            friction::BearingFriction,
            friction::OneWayClutch,
            friction::LossyGear,
            friction::RollingResistance,
            friction::TranslationalBrake,
            friction::SupportFriction,
            friction::MassWithStopAndFriction,
            thermal::HeatCapacitor,
            thermal::ThermalConductor,
            thermal::FixedTemperature,
            thermal::PrescribedHeatFlow,
            thermal::TemperatureSensor,
            thermal::Convection,
            translational::Mass,
            translational::FixedTranslational,
            translational::ForceSource,
            translational::IdealWheel,
            translational::GradeForce,
            translational::AerodynamicDrag,
            vehicle::Vehicle,
            tyre::SlipTyre,
            signals::Constant,
            signals::Step,
            signals::Ramp,
            signals::Sine,
            signals::TimeTable,
            signals::BooleanSchedule,
            periodic::Pulse,
            periodic::Trapezoid,
            periodic::BooleanPulse,
            signals::Gain,
            signals::Add,
            signals::Feedback,
            signals::Limiter,
            math::Product,
            math::Division,
            math::Abs,
            math::Sign,
            math::Min,
            math::Max,
            math::DeadZone,
            math::LookupTable,
            logical::GreaterThreshold,
            logical::GreaterEqualThreshold,
            logical::LessThreshold,
            logical::LessEqualThreshold,
            logical::Greater,
            logical::Less,
            logical::And,
            logical::Or,
            logical::Not,
            logical::Switch,
            continuous::Integrator,
            continuous::LimIntegrator,
            continuous::SlewRateLimiter,
            continuous::FirstOrder,
            continuous::Derivative,
            controllers::PI,
            controllers::IdleSpeedController,
            controllers::DriveLimits,
        ]
    })
}

/// Types renamed since files were first written, `(old, new)`: files written with the old
/// name still read. `DcSeMachine` read as "series" (MSL's `DC_SeriesExcited`) though it is
/// the separately excited machine, MSL's `DC_ElectricalExcited`.
pub const RENAMED_TYPES: &[(&str, &str)] = &[("DcSeMachine", "DcEeMachine")];

/// The type called `name`, or renamed from it.
pub fn find(name: &str) -> Option<&'static ComponentType> {
    let name = (RENAMED_TYPES.iter())
        .find(|(old, _)| *old == name)
        .map_or(name, |(_, new)| new);
    library().iter().find(|t| t.name == name)
}
