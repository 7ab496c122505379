//! What every exported function does around its work: the instance found behind its
//! pointer, arrays taken from the importer's pointers only when they are valid, a refusal
//! logged and answered with `fmiError`, and a panic caught before it reaches the importer.

use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use clutchwork::fmu::ValueType;

use crate::instance::{Instance, Phase, Refusal};
use crate::log::{Logger, Status};

/// "clutchwk": marks a live instance, cleared when it is freed.
const MAGIC: u64 = 0x636c_7574_6368_776b;

struct Handle {
    magic: u64,
    instance: Instance,
}

/// The pointer the importer holds for `instance`.
pub fn into_raw(instance: Instance) -> *mut c_void {
    Box::into_raw(Box::new(Handle {
        magic: MAGIC,
        instance,
    })) as *mut c_void
}

/// The instance behind `ptr`, if it is one.
///
/// # Safety
/// `ptr` is null or a pointer [`into_raw`] returned and [`free`] has not taken.
unsafe fn handle<'a>(ptr: *mut c_void) -> Option<&'a mut Handle> {
    // SAFETY: as the caller guarantees.
    let handle = unsafe { (ptr as *mut Handle).as_mut() }?;
    (handle.magic == MAGIC).then_some(handle)
}

/// Runs `work` on the instance behind `ptr` as the call `name`: a refusal is logged and
/// gives `Error`, a panic marks the instance failed and gives `Error`.
///
/// # Safety
/// As for [`handle`].
pub unsafe fn with_instance(
    ptr: *mut c_void,
    name: &str,
    work: impl FnOnce(&mut Instance) -> Result<Status, Refusal>,
) -> Status {
    // SAFETY: as the caller guarantees.
    let Some(handle) = (unsafe { handle(ptr) }) else {
        return Status::Error;
    };
    let instance = &mut handle.instance;
    match catch_unwind(AssertUnwindSafe(|| work(instance))) {
        Ok(Ok(status)) => status,
        Ok(Err(refusal)) => {
            instance
                .log
                .error(&instance.name, &format!("{name}: {refusal}"));
            Status::Error
        }
        Err(panic) => {
            instance.fail();
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            instance.log.error(
                &instance.name,
                &format!("{name}: internal error ({what}); only reset and free remain"),
            );
            Status::Error
        }
    }
}

/// A call of the life cycle, `name`: `work` on the instance behind `ptr` if it is in one of
/// `phases`, as [`with_instance`], its status as the C API returns it.
///
/// # Safety
/// As for [`handle`].
pub unsafe fn transition(
    ptr: *mut c_void,
    name: &str,
    phases: &[Phase],
    work: impl FnOnce(&mut Instance) -> Result<(), Refusal>,
) -> c_int {
    // SAFETY: as the caller guarantees.
    let status = unsafe {
        with_instance(ptr, name, |i| {
            i.require(name, phases)?;
            work(i)?;
            Ok(Status::Ok)
        })
    };
    status as c_int
}

/// Frees the instance behind `ptr`, if it is one.
///
/// # Safety
/// As for [`handle`].
pub unsafe fn free(ptr: *mut c_void) {
    // SAFETY: as the caller guarantees.
    if let Some(handle) = unsafe { handle(ptr) } {
        handle.magic = 0;
        // SAFETY: the handle came from `Box::into_raw` in `into_raw`, and is taken once
        // (its mark is cleared).
        let boxed = unsafe { Box::from_raw(handle as *mut Handle) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
    }
}

/// The `n` values at `ptr`, or a refusal if `ptr` is null and `n` is not 0.
///
/// # Safety
/// A non-null `ptr` points to `n` valid values the importer does not change during the call.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], Refusal> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("{what} is a null pointer for {n} values"));
    }
    // SAFETY: as the caller guarantees.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// The `n` values at `ptr` to write, or a refusal if `ptr` is null and `n` is not 0.
///
/// # Safety
/// A non-null `ptr` points to `n` writable values.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Refusal> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(format!("{what} is a null pointer for {n} values"));
    }
    // SAFETY: as the caller guarantees.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// The text at `ptr`, if it is a C string.
///
/// # Safety
/// A non-null `ptr` points to a NUL-terminated string.
pub unsafe fn text<'a>(ptr: *const c_char) -> Option<&'a str> {
    if ptr.is_null() {
        return None;
    }
    // SAFETY: as the caller guarantees.
    unsafe { CStr::from_ptr(ptr) }.to_str().ok()
}

/// Reads the `n` values of type `ty` of the value references at `vr` into `values`, each
/// converted by `to`.
///
/// # Safety
/// Non-null `vr` and `values` point to `n` values each.
pub unsafe fn get_values<T>(
    instance: &mut Instance,
    (vr, values, n): (*const u32, *mut T, usize),
    ty: ValueType,
    to: impl Fn(f64) -> T,
) -> Result<Status, Refusal> {
    // SAFETY: as the caller guarantees.
    let (vrs, values) = unsafe {
        (
            slice(vr, n, "the value references")?,
            slice_mut(values, n, "the values")?,
        )
    };
    for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
        *value = to(instance.get(vr, ty)?);
    }
    Ok(Status::Ok)
}

/// Sets the `n` values of type `ty` at `values`, each converted by `from`, to the value
/// references at `vr`.
///
/// # Safety
/// Non-null `vr` and `values` point to `n` values each.
pub unsafe fn set_values<T: Copy>(
    instance: &mut Instance,
    (vr, values, n): (*const u32, *const T, usize),
    ty: ValueType,
    from: impl Fn(T) -> f64,
) -> Result<Status, Refusal> {
    // SAFETY: as the caller guarantees.
    let (vrs, values) = unsafe {
        (
            slice(vr, n, "the value references")?,
            slice(values, n, "the values")?,
        )
    };
    for (&vr, &value) in vrs.iter().zip(values) {
        instance.set(vr, ty, from(value))?;
    }
    Ok(Status::Ok)
}

/// Instantiates with `make`, which gets the importer's logger: the instance's pointer, or
/// null after logging why not (a refusal or a panic).
pub fn instantiate(
    name: &str,
    log: Logger,
    make: impl FnOnce(Logger) -> Result<Instance, Refusal>,
) -> *mut c_void {
    let (sink, env) = (log.sink, log.env);
    let report = |message: &str| {
        let log = Logger {
            sink,
            env,
            events: false,
        };
        log.error(name, message);
    };
    match catch_unwind(AssertUnwindSafe(|| make(log))) {
        Ok(Ok(instance)) => into_raw(instance),
        Ok(Err(refusal)) => {
            report(&format!("cannot instantiate: {refusal}"));
            std::ptr::null_mut()
        }
        Err(_) => {
            report("cannot instantiate: internal error");
            std::ptr::null_mut()
        }
    }
}
