//! The FMI 3.0 C API, Co-Simulation: all 75 functions an importer may look up (FMPy looks
//! up every one when it loads the library). Those Co-Simulation without event mode does not
//! need (Model Exchange, Scheduled Execution, clocks, FMU states, derivatives) log why and
//! return `fmi3Error`; the Get and Set of a type the FMU has no variables of accept only an
//! empty list.

#![allow(non_snake_case)]

use std::ffi::{c_char, c_int, c_void};
use std::path::PathBuf;

use clutchwork::fmu::{FmiVersion, ValueType};

use crate::call::{
    get_values, instantiate, set_values, slice, slice_mut, text, transition, with_instance,
};
use crate::instance::{Instance, Phase, Refusal};
use crate::log::{log_events, logs_events, Fmi3Logger, Logger, Sink, Status};

type Inst = *mut c_void;
type Vr = u32;

/// Refuses a Get or Set with other than one value per value reference.
fn scalars(n: usize, n_values: usize) -> Result<(), Refusal> {
    if n == n_values {
        return Ok(());
    }
    Err(format!(
        "{n} value references and {n_values} values: every variable of this FMU is a scalar"
    ))
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// # Safety
/// `i` is an instance; `categories` holds `n` C strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    i: Inst,
    logging_on: bool,
    n: usize,
    categories: *const *const c_char,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(i, "fmi3SetDebugLogging", |i| {
            let categories = slice(categories, n, "categories")?;
            i.log.events = logs_events(logging_on, categories)?;
            Ok(Status::Ok)
        }) as c_int
    }
}

/// # Safety
/// The strings are NUL-terminated or null.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate: *const Vr,
    _n_required_intermediate: usize,
    environment: *mut c_void,
    log_message: Option<Fmi3Logger>,
    _intermediate_update: *mut c_void,
) -> Inst {
    // SAFETY: as the importer guarantees.
    let (name, token, resources) =
        unsafe { (text(instance_name), text(token), text(resource_path)) };
    let log = Logger {
        sink: log_message.map_or(Sink::None, Sink::Fmi3),
        env: environment,
        events: logging_on,
    };
    let name = name.unwrap_or("").to_string();
    instantiate(&name, log, |log| {
        if event_mode_used {
            return Err("this FMU has no event mode (hasEventMode is false)".into());
        }
        let token = token.ok_or("the instantiation token is missing")?;
        let resources = resources.ok_or("the resource path is missing")?;
        Instance::new(&name, FmiVersion::V3, &PathBuf::from(resources), token, log)
    })
}

/// Refuses an instantiation of another kind than Co-Simulation, logging `why` if the
/// importer gave a logger.
///
/// # Safety
/// `instance_name` is NUL-terminated or null.
unsafe fn refuse(
    instance_name: *const c_char,
    environment: *mut c_void,
    log_message: Option<Fmi3Logger>,
    why: &str,
) -> Inst {
    // SAFETY: as the caller guarantees.
    let name = unsafe { text(instance_name) }.unwrap_or("");
    let log = Logger {
        sink: log_message.map_or(Sink::None, Sink::Fmi3),
        env: environment,
        events: false,
    };
    instantiate(name, log, |_| Err(why.into()))
}

/// Not supported: logs why (if it can) and returns null.
///
/// # Safety
/// The strings are NUL-terminated or null.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    environment: *mut c_void,
    log_message: Option<Fmi3Logger>,
) -> Inst {
    // SAFETY: as the importer guarantees.
    unsafe { refuse(instance_name, environment, log_message, ME) }
}

/// Not supported: logs why (if it can) and returns null.
///
/// # Safety
/// The strings are NUL-terminated or null.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    environment: *mut c_void,
    log_message: Option<Fmi3Logger>,
    _clock_update: *mut c_void,
    _lock_preemption: *mut c_void,
    _unlock_preemption: *mut c_void,
) -> Inst {
    // SAFETY: as the importer guarantees.
    unsafe { refuse(instance_name, environment, log_message, SE) }
}

/// # Safety
/// `i` is an instance or null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(i: Inst) {
    // SAFETY: as the importer guarantees.
    unsafe { crate::call::free(i) }
}

/// # Safety
/// `i` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    i: Inst,
    tolerance_defined: bool,
    tolerance: f64,
    start: f64,
    stop_defined: bool,
    stop: f64,
) -> c_int {
    let (stop, tolerance) = (
        stop_defined.then_some(stop),
        tolerance_defined.then_some(tolerance),
    );
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(
            i,
            "fmi3EnterInitializationMode",
            &[Phase::Instantiated],
            |i| {
                i.setup(start, stop, tolerance)?;
                i.enter_initialization();
                Ok(())
            },
        )
    }
}

/// # Safety
/// `i` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(i: Inst) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(
            i,
            "fmi3ExitInitializationMode",
            &[Phase::Initialization],
            |i| i.exit_initialization(),
        )
    }
}

/// # Safety
/// `i` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(i: Inst) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        transition(i, "fmi3Terminate", &[Phase::Stepping], |i| {
            i.terminate();
            Ok(())
        })
    }
}

/// # Safety
/// `i` is an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(i: Inst) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe { transition(i, "fmi3Reset", &Phase::ANY, |i| i.reset()) }
}

/// One typed Get or Set export, `fmi3<Get|Set><Type>(instance, vr, n, values, n_values)`:
/// checks the instance's phase and that every variable is a scalar, then runs `$body`.
macro_rules! access {
    ($(#[$doc:meta])* $name:ident($i:ident, $vr:ident, $n:ident, $values:ident: $ptr:ty),
     $phase:expr, $body:expr) => {
        $(#[$doc])*
        /// # Safety
        /// `i` is an instance; `vr` and `values` hold `n` values.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            i: Inst,
            $vr: *const Vr,
            $n: usize,
            $values: $ptr,
            n_values: usize,
        ) -> c_int {
            // SAFETY: as the importer guarantees.
            unsafe {
                with_instance(i, stringify!($name), |$i| {
                    $i.require(stringify!($name), &$phase)?;
                    scalars($n, n_values)?;
                    $body
                }) as c_int
            }
        }
    };
}

/// The Get and Set of a type this FMU has variables of: the values of `vr`, converted from
/// and to the engine's `f64`, read while the instance is readable and set while it is
/// settable.
macro_rules! variables_of {
    ($($get:ident, $set:ident: $ty:ty, $kind:expr, $out:expr, $into:expr;)*) => {
        $(
            access!($get(i, vr, n, values: *mut $ty), Phase::READABLE, {
                get_values(i, (vr, values, n), $kind, $out)
            });
            access!($set(i, vr, n, values: *const $ty), Phase::SETTABLE, {
                set_values(i, (vr, values, n), $kind, $into)
            });
        )*
    };
}

variables_of! {
    fmi3GetFloat64, fmi3SetFloat64: f64, ValueType::Real, |v| v, |v| v;
    fmi3GetInt32, fmi3SetInt32: i32, ValueType::Integer, |v| v as i32, f64::from;
    fmi3GetBoolean, fmi3SetBoolean: bool, ValueType::Boolean, |v| v != 0.0, |v: bool| f64::from(u8::from(v));
}

/// The Get and Set of a type this FMU has no variables of: an empty list is fine, any value
/// reference is refused, naming what it is.
macro_rules! no_variables_of {
    ($($get:ident, $set:ident: $ty:ty, $what:literal;)*) => {
        $(
            access!(
                /// Gets nothing: this FMU has no variables of the type.
                ///
                $get(i, vr, n, _values: *mut $ty), Phase::READABLE, {
                    match slice(vr, n, "the value references")?.first() {
                        Some(&vr) => Err(i.no_such_type(vr, $what)),
                        None => Ok(Status::Ok),
                    }
                }
            );
            access!(
                /// Sets nothing: this FMU has no variables of the type.
                ///
                $set(i, vr, n, _values: *const $ty), Phase::SETTABLE, {
                    match slice(vr, n, "the value references")?.first() {
                        Some(&vr) => Err(i.no_such_type(vr, $what)),
                        None => Ok(Status::Ok),
                    }
                }
            );
        )*
    };
}

no_variables_of! {
    fmi3GetFloat32, fmi3SetFloat32: f32, "a Float32";
    fmi3GetInt8, fmi3SetInt8: i8, "an Int8";
    fmi3GetUInt8, fmi3SetUInt8: u8, "a UInt8";
    fmi3GetInt16, fmi3SetInt16: i16, "an Int16";
    fmi3GetUInt16, fmi3SetUInt16: u16, "a UInt16";
    fmi3GetUInt32, fmi3SetUInt32: u32, "a UInt32";
    fmi3GetInt64, fmi3SetInt64: i64, "an Int64";
    fmi3GetUInt64, fmi3SetUInt64: u64, "a UInt64";
    fmi3GetString, fmi3SetString: *const c_char, "a String";
}

/// # Safety
/// `i` is an instance; the pointers are valid for one value each.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3DoStep(
    i: Inst,
    current: f64,
    step: f64,
    _no_set_fmu_state_prior: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> c_int {
    // SAFETY: as the importer guarantees.
    unsafe {
        with_instance(i, "fmi3DoStep", |i| {
            i.require("fmi3DoStep", &[Phase::Stepping])?;
            let flags = [
                slice_mut(event_handling_needed, 1, "eventHandlingNeeded")?,
                slice_mut(terminate_simulation, 1, "terminateSimulation")?,
                slice_mut(early_return, 1, "earlyReturn")?,
            ];
            let last = slice_mut(last_successful_time, 1, "lastSuccessfulTime")?;
            for f in flags {
                f[0] = false;
            }
            let result = i.do_step(current, step);
            last[0] = i.time();
            log_events(i, &result?);
            Ok(Status::Ok)
        }) as c_int
    }
}

/// The functions an FMU for Co-Simulation without event mode, clocks or FMU states does not
/// provide: each logs why and returns `fmi3Error`.
macro_rules! unsupported {
    ($($name:ident ( $($arg:ident : $ty:ty),* ) => $why:expr;)*) => {
        $(
            /// Not supported: logs why and returns `fmi3Error`.
            ///
            /// # Safety
            /// `i` is an instance or null.
            #[unsafe(no_mangle)]
            #[allow(clippy::too_many_arguments)]
            pub unsafe extern "C" fn $name(i: Inst $(, $arg: $ty)*) -> c_int {
                $(let _ = $arg;)*
                // SAFETY: as the importer guarantees.
                unsafe {
                    with_instance(i, stringify!($name), |_| Err(String::from($why))) as c_int
                }
            }
        )*
    };
}

const ME: &str = "this FMU is for Co-Simulation only, not Model Exchange";
const SE: &str = "this FMU is for Co-Simulation only, not Scheduled Execution";
const EVENT_MODE: &str = "this FMU has no event mode (hasEventMode is false)";
const CLOCKS: &str = "this FMU has no clocks";
const STATE: &str = "this FMU cannot get and set its state (canGetAndSetFMUState is false)";
const SERIALIZE: &str = "this FMU cannot serialise its state (canSerializeFMUState is false)";

unsupported! {
    fmi3EnterEventMode() => EVENT_MODE;
    fmi3EnterStepMode() => "the FMU is in step mode from exiting initialisation (it has no event mode)";
    fmi3EvaluateDiscreteStates() => EVENT_MODE;
    fmi3UpdateDiscreteStates(need_update: *mut bool, terminate: *mut bool, nominals_changed: *mut bool, values_changed: *mut bool, next_defined: *mut bool, next: *mut f64) => EVENT_MODE;
    fmi3GetBinary(vr: *const Vr, n: usize, sizes: *mut usize, values: *mut *const u8, n_values: usize) => "this FMU has no Binary variables";
    fmi3SetBinary(vr: *const Vr, n: usize, sizes: *const usize, values: *const *const u8, n_values: usize) => "this FMU has no Binary variables";
    fmi3GetClock(vr: *const Vr, n: usize, values: *mut bool) => CLOCKS;
    fmi3SetClock(vr: *const Vr, n: usize, values: *const bool) => CLOCKS;
    fmi3GetNumberOfVariableDependencies(vr: Vr, n: *mut usize) => "variable dependencies are not provided";
    fmi3GetVariableDependencies(dependent: Vr, element_dependent: *mut usize, independents: *mut Vr, element_independents: *mut usize, kinds: *mut c_int, n: usize) => "variable dependencies are not provided";
    fmi3GetFMUState(state: *mut *mut c_void) => STATE;
    fmi3SetFMUState(state: *mut c_void) => STATE;
    fmi3FreeFMUState(state: *mut *mut c_void) => STATE;
    fmi3SerializedFMUStateSize(state: *mut c_void, size: *mut usize) => SERIALIZE;
    fmi3SerializeFMUState(state: *mut c_void, bytes: *mut u8, size: usize) => SERIALIZE;
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut *mut c_void) => SERIALIZE;
    fmi3GetDirectionalDerivative(unknowns: *const Vr, n_unknowns: usize, knowns: *const Vr, n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize) => "directional derivatives are not provided";
    fmi3GetAdjointDerivative(unknowns: *const Vr, n_unknowns: usize, knowns: *const Vr, n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize) => "adjoint derivatives are not provided";
    fmi3EnterConfigurationMode() => "this FMU has no structural parameters to configure";
    fmi3ExitConfigurationMode() => "this FMU has no structural parameters to configure";
    fmi3GetIntervalDecimal(vr: *const Vr, n: usize, intervals: *mut f64, qualifiers: *mut c_int) => CLOCKS;
    fmi3GetIntervalFraction(vr: *const Vr, n: usize, counters: *mut u64, resolutions: *mut u64, qualifiers: *mut c_int) => CLOCKS;
    fmi3GetShiftDecimal(vr: *const Vr, n: usize, shifts: *mut f64) => CLOCKS;
    fmi3GetShiftFraction(vr: *const Vr, n: usize, counters: *mut u64, resolutions: *mut u64) => CLOCKS;
    fmi3SetIntervalDecimal(vr: *const Vr, n: usize, intervals: *const f64) => CLOCKS;
    fmi3SetIntervalFraction(vr: *const Vr, n: usize, counters: *const u64, resolutions: *const u64) => CLOCKS;
    fmi3SetShiftDecimal(vr: *const Vr, n: usize, shifts: *const f64) => CLOCKS;
    fmi3SetShiftFraction(vr: *const Vr, n: usize, counters: *const u64, resolutions: *const u64) => CLOCKS;
    fmi3EnterContinuousTimeMode() => ME;
    fmi3CompletedIntegratorStep(no_set_prior: bool, enter_event_mode: *mut bool, terminate: *mut bool) => ME;
    fmi3SetTime(time: f64) => ME;
    fmi3SetContinuousStates(x: *const f64, n: usize) => ME;
    fmi3GetContinuousStateDerivatives(dx: *mut f64, n: usize) => ME;
    fmi3GetEventIndicators(indicators: *mut f64, n: usize) => ME;
    fmi3GetContinuousStates(x: *mut f64, n: usize) => ME;
    fmi3GetNominalsOfContinuousStates(nominals: *mut f64, n: usize) => ME;
    fmi3GetNumberOfEventIndicators(n: *mut usize) => ME;
    fmi3GetNumberOfContinuousStates(n: *mut usize) => ME;
    fmi3GetOutputDerivatives(vr: *const Vr, n: usize, orders: *const i32, values: *mut f64, n_values: usize) => "output derivatives are not provided (maxOutputDerivativeOrder is 0)";
    fmi3ActivateModelPartition(clock: Vr, time: f64) => SE;
}
