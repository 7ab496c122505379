//! Messages to the importer's logger, through FMI 2's variadic callback or FMI 3's.

use std::ffi::{c_char, c_int, c_void, CString};

use clutchwork::modeling::model::error::number;
use clutchwork::solvers::EventRecord;

use crate::call::text;
use crate::instance::{Instance, Refusal};

/// FMI 2's `fmi2CallbackLogger`: `(env, instanceName, status, category, message, ...)`, the
/// message a `printf` format.
pub type Fmi2Logger = unsafe extern "C" fn(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// FMI 3's `fmi3LogMessageCallback`: `(env, status, category, message)`.
pub type Fmi3Logger = unsafe extern "C" fn(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
);

/// The status of a call, as both versions number it (FMI 2's `fmi2Pending`, 5, is never
/// returned).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// The importer's logger.
#[derive(Clone, Copy)]
pub enum Sink {
    None,
    Fmi2(Fmi2Logger),
    Fmi3(Fmi3Logger),
}

/// Where an instance's messages go, and which it sends.
pub struct Logger {
    pub sink: Sink,
    /// The importer's environment pointer, handed back with each message.
    pub env: *mut c_void,
    /// Whether events are logged (`loggingOn`, and the category `logEvents` if categories
    /// were given); errors always are.
    pub events: bool,
}

impl Logger {
    /// Sends `message` under `category`.
    pub fn send(&self, instance: &str, status: Status, category: &str, message: &str) {
        let text = |s: &str| CString::new(s.replace('\0', " ")).unwrap_or_default();
        let (name, category) = (text(instance), text(category));
        match self.sink {
            Sink::None => {}
            // SAFETY: the importer gave this callback for this purpose; every string is a
            // NUL-terminated C string that outlives the call, and the message is a format
            // without conversions (each '%' doubled), so no variadic argument is read.
            Sink::Fmi2(logger) => unsafe {
                let message = text(&message.replace('%', "%%"));
                logger(
                    self.env,
                    name.as_ptr(),
                    status as c_int,
                    category.as_ptr(),
                    message.as_ptr(),
                )
            },
            // SAFETY: as above; FMI 3's message is plain text.
            Sink::Fmi3(logger) => unsafe {
                let message = text(message);
                logger(
                    self.env,
                    status as c_int,
                    category.as_ptr(),
                    message.as_ptr(),
                )
            },
        }
    }

    /// Logs an error.
    pub fn error(&self, instance: &str, message: &str) {
        self.send(instance, Status::Error, "logStatusError", message);
    }
}

/// Whether events are logged after `fmiSetDebugLogging(loggingOn, categories)`: with logging
/// on, when no category is given or `logEvents` is among them. An unknown category is
/// refused.
pub fn logs_events(on: bool, categories: &[*const c_char]) -> Result<bool, Refusal> {
    let mut events = categories.is_empty();
    for &c in categories {
        // SAFETY: the importer passes NUL-terminated strings (or null, refused).
        let name = unsafe { text(c) }.ok_or("a log category is not a string")?;
        match name {
            "logEvents" => events = true,
            "logStatusError" => {}
            other => {
                return Err(format!(
                    "'{other}' is not a log category of this FMU (logEvents, logStatusError)"
                ))
            }
        }
    }
    Ok(on && events)
}

/// Logs each of `events` under `logEvents`, if the instance logs events.
pub fn log_events(instance: &Instance, events: &[EventRecord]) {
    if !instance.log.events {
        return;
    }
    for e in events {
        let mut message = format!("t = {} s: {} event", number(e.time), e.kind.as_str());
        for t in &e.transitions {
            message.push_str(&format!("; {}: {} -> {}", t.component, t.from, t.to));
        }
        if e.energy_lost != 0.0 {
            message.push_str(&format!("; {} J lost", number(e.energy_lost)));
        }
        instance
            .log
            .send(&instance.name, Status::Ok, "logEvents", &message);
    }
}
