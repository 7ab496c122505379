//! The FMI 2.0 C API, Co-Simulation: all 44 functions an importer may look up, the ones
//! Co-Simulation does not need (Model Exchange, FMU states, derivatives) answered with
//! `fmi2Error` and a logged message.

#![allow(non_snake_case)]

use std::ffi::{c_char, c_int, c_uint, c_void};
use std::path::PathBuf;

use clutchwork::fmu::{FmiVersion, ValueType};

use crate::call::{get_values, set_values, slice, slice_mut, text, transition, with_instance};
use crate::instance::{Instance, Phase};
use crate::log::log_events;
use crate::log::{Fmi2Logger, Logger, Sink, Status};

type Component = *mut c_void;
type Boolean = c_int;
type ValueReference = c_uint;

const CO_SIMULATION: c_int = 1;

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<Fmi2Logger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// `c` is an instance; `categories` holds `n` C strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: Boolean,
    n: usize,
    categories: *const *const c_char,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2SetDebugLogging", |i| {
            let categories = slice(categories, n, "categories")?;
            i.log.events = crate::log::logs_events(logging_on != 0, categories)?;
            Ok(Status::Ok)
        }) as c_int
    }
}

/// # Safety
/// The strings are NUL-terminated or null; `functions` is null or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    // SAFETY: as the importer guarantees.
    let (name, guid, location) =
        unsafe { (text(instance_name), text(guid), text(resource_location)) };
    // SAFETY: as the importer guarantees.
    let functions = unsafe { functions.as_ref() };
    let log = Logger {
        sink: functions
            .and_then(|f| f.logger)
            .map_or(Sink::None, Sink::Fmi2),
        env: functions.map_or(std::ptr::null_mut(), |f| f.component_environment),
        events: logging_on != 0,
    };
    let name = name.unwrap_or("").to_string();
    crate::call::instantiate(&name, log, |log| {
        if fmu_type != CO_SIMULATION {
            return Err("this FMU is for Co-Simulation only (fmi2CoSimulation)".into());
        }
        let guid = guid.ok_or("the GUID is missing")?;
        let resources = location
            .and_then(resource_directory)
            .ok_or("the resource location is not a file URI")?;
        Instance::new(&name, FmiVersion::V2, &resources, guid, log)
    })
}

/// The directory of a `file:` URI (`file:///dir`, `file:/dir`, `file://localhost/dir`),
/// percent-decoded.
fn resource_directory(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(r) = rest.strip_prefix("//") {
        let slash = r.find('/')?;
        let host = &r[..slash];
        if !(host.is_empty() || host == "localhost") {
            return None;
        }
        &r[slash..]
    } else {
        rest
    };
    let bytes = path.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        if bytes[k] == b'%' && k + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[k + 1..k + 3]).ok()?;
            decoded.push(u8::from_str_radix(hex, 16).ok()?);
            k += 3;
        } else {
            decoded.push(bytes[k]);
            k += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(decoded).ok()?))
}

/// # Safety
/// `c` is an instance or null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    // SAFETY: as the importer guarantees.
    unsafe { crate::call::free(c) }
}

/// # Safety
/// `c` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    tolerance_defined: Boolean,
    tolerance: f64,
    start: f64,
    stop_defined: Boolean,
    stop: f64,
) -> c_int {
    let stop = (stop_defined != 0).then_some(stop);
    let tolerance = (tolerance_defined != 0).then_some(tolerance);
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(c, "fmi2SetupExperiment", &[Phase::Instantiated], |i| {
            i.setup(start, stop, tolerance)
        })
    }
}

/// # Safety
/// `c` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(
            c,
            "fmi2EnterInitializationMode",
            &[Phase::Instantiated],
            |i| {
                i.enter_initialization();
                Ok(())
            },
        )
    }
}

/// # Safety
/// `c` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(
            c,
            "fmi2ExitInitializationMode",
            &[Phase::Initialization],
            |i| i.exit_initialization(),
        )
    }
}

/// # Safety
/// `c` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(c, "fmi2Terminate", &[Phase::Stepping], |i| {
            i.terminate();
            Ok(())
        })
    }
}

/// # Safety
/// `c` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe { transition(c, "fmi2Reset", &Phase::ANY, |i| i.reset()) }
}

/// The Get and Set of a type this FMU has variables of: the values of `vr`, converted from
/// and to the engine's `f64`, read while the instance is readable and set while it is
/// settable.
macro_rules! variables_of {
    ($($get:ident, $set:ident: $ty:ty, $kind:expr, $out:expr, $into:expr;)*) => {
        $(
            /// # Safety
            /// `c` is an instance; `vr` and `value` hold `n` values.
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $get(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                value: *mut $ty,
            ) -> c_int {
                // SAFETY: as the importer guarantees.
                unsafe {
                    with_instance(c, stringify!($get), |i| {
                        i.require(stringify!($get), &Phase::READABLE)?;
                        get_values(i, (vr, value, n), $kind, $out)
                    }) as c_int
                }
            }

            /// # Safety
            /// `c` is an instance; `vr` and `value` hold `n` values.
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $set(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                value: *const $ty,
            ) -> c_int {
                // SAFETY: as the importer guarantees.
                unsafe {
                    with_instance(c, stringify!($set), |i| {
                        i.require(stringify!($set), &Phase::SETTABLE)?;
                        set_values(i, (vr, value, n), $kind, $into)
                    }) as c_int
                }
            }
        )*
    };
}

variables_of! {
    fmi2GetReal, fmi2SetReal: f64, ValueType::Real, |v| v, |v| v;
    fmi2GetInteger, fmi2SetInteger: c_int, ValueType::Integer, |v| v as c_int, f64::from;
    fmi2GetBoolean, fmi2SetBoolean: Boolean, ValueType::Boolean, |v| Boolean::from(v != 0.0), |v: Boolean| f64::from(u8::from(v != 0));
}

/// # Safety
/// `c` is an instance; `vr` and `value` hold `n` values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *mut *const c_char,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2GetString", |i| {
            i.require("fmi2GetString", &Phase::READABLE)?;
            let _ = slice_mut(value, n, "the values")?;
            match slice(vr, n, "the value references")?.first() {
                Some(&vr) => Err(i.no_such_type(vr, "a string")),
                None => Ok(Status::Ok),
            }
        }) as c_int
    }
}

/// # Safety
/// `c` is an instance; `vr` and `value` hold `n` values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *const *const c_char,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2SetString", |i| {
            i.require("fmi2SetString", &Phase::SETTABLE)?;
            let _ = slice(value, n, "the values")?;
            match slice(vr, n, "the value references")?.first() {
                Some(&vr) => Err(i.no_such_type(vr, "a string")),
                None => Ok(Status::Ok),
            }
        }) as c_int
    }
}

/// # Safety
/// `c` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Component,
    current: f64,
    step: f64,
    _no_set_fmu_state_prior: Boolean,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(c, "fmi2DoStep", &[Phase::Stepping], |i| {
            let events = i.do_step(current, step)?;
            log_events(i, &events);
            Ok(())
        })
    }
}

/// `fmi2LastSuccessfulTime`.
const LAST_SUCCESSFUL_TIME: c_int = 2;
/// `fmi2Terminated`.
const TERMINATED: c_int = 3;

/// # Safety
/// `c` is an instance; `value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, _kind: c_int, _value: *mut c_int) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2GetStatus", |_| {
            Err("no step runs asynchronously: there is no pending status".into())
        }) as c_int
    }
}

/// # Safety
/// `c` is an instance; `value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut f64) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2GetRealStatus", |i| {
            let out = slice_mut(value, 1, "the value")?;
            if kind != LAST_SUCCESSFUL_TIME {
                return Err(format!("status kind {kind} has no real value"));
            }
            out[0] = i.time();
            Ok(Status::Ok)
        }) as c_int
    }
}

/// # Safety
/// `c` is an instance; `value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    kind: c_int,
    _value: *mut c_int,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2GetIntegerStatus", |_| {
            Err(format!("status kind {kind} has no integer value"))
        }) as c_int
    }
}

/// # Safety
/// `c` is an instance; `value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Component,
    kind: c_int,
    value: *mut Boolean,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2GetBooleanStatus", |_| {
            let out = slice_mut(value, 1, "the value")?;
            if kind != TERMINATED {
                return Err(format!("status kind {kind} has no Boolean value"));
            }
            out[0] = 0;
            Ok(Status::Ok)
        }) as c_int
    }
}

/// # Safety
/// `c` is an instance; `value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Component,
    kind: c_int,
    _value: *mut *const c_char,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(c, "fmi2GetStringStatus", |_| {
            Err(format!("status kind {kind} has no string value"))
        }) as c_int
    }
}

/// The functions an FMU for Co-Simulation without FMU states does not provide: each logs
/// why and returns `fmi2Error`.
macro_rules! unsupported {
    ($($name:ident ( $($arg:ident : $ty:ty),* ) => $why:literal;)*) => {
        $(
            /// Not supported: logs why and returns `fmi2Error`.
            ///
            /// # Safety
            /// `c` is an instance or null.
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $name(c: Component $(, $arg: $ty)*) -> c_int {
                $(let _ = $arg;)*
                // SAFETY: as the importer guarantees.
                unsafe {
                    with_instance(c, stringify!($name), |_| Err($why.into())) as c_int
                }
            }
        )*
    };
}

unsupported! {
    fmi2GetFMUstate(state: *mut *mut c_void) => "cannot get the FMU state (canGetAndSetFMUstate is false)";
    fmi2SetFMUstate(state: *mut c_void) => "cannot set the FMU state (canGetAndSetFMUstate is false)";
    fmi2FreeFMUstate(state: *mut *mut c_void) => "there is no FMU state to free (canGetAndSetFMUstate is false)";
    fmi2SerializedFMUstateSize(state: *mut c_void, size: *mut usize) => "cannot serialise the FMU state (canSerializeFMUstate is false)";
    fmi2SerializeFMUstate(state: *mut c_void, bytes: *mut c_char, size: usize) => "cannot serialise the FMU state (canSerializeFMUstate is false)";
    fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, state: *mut *mut c_void) => "cannot deserialise an FMU state (canSerializeFMUstate is false)";
    fmi2GetDirectionalDerivative(unknowns: *const ValueReference, n_unknowns: usize, knowns: *const ValueReference, n_knowns: usize, seed: *const f64, sensitivity: *mut f64) => "directional derivatives are not provided";
    fmi2SetRealInputDerivatives(vr: *const ValueReference, n: usize, order: *const c_int, value: *const f64) => "input derivatives are not used (canInterpolateInputs is false)";
    fmi2GetRealOutputDerivatives(vr: *const ValueReference, n: usize, order: *const c_int, value: *mut f64) => "output derivatives are not provided (maxOutputDerivativeOrder is 0)";
    fmi2CancelStep() => "no step runs asynchronously, so none can be cancelled";
    fmi2EnterEventMode() => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2NewDiscreteStates(info: *mut c_void) => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2EnterContinuousTimeMode() => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2CompletedIntegratorStep(no_set_prior: Boolean, enter_event_mode: *mut Boolean, terminate: *mut Boolean) => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2SetTime(time: f64) => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2SetContinuousStates(x: *const f64, n: usize) => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2GetDerivatives(dx: *mut f64, n: usize) => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2GetEventIndicators(indicators: *mut f64, n: usize) => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2GetContinuousStates(x: *mut f64, n: usize) => "this FMU is for Co-Simulation only, not Model Exchange";
    fmi2GetNominalsOfContinuousStates(nominals: *mut f64, n: usize) => "this FMU is for Co-Simulation only, not Model Exchange";
}
