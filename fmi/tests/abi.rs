//! The C API called in process, as an importer that misbehaves would: null pointers, arrays
//! of the wrong length, a missing token or resource directory. Each is `fmiError` (or a null
//! instance) with a message to the logger, never a crash. FMPy runs the rest
//! (fmi/tests/python).

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use clutchwork::fmu::{export, ExportOptions, FmiVersion, Layout};
use clutchwork_fmi::fmi2::fmi2Instantiate;
use clutchwork_fmi::fmi3::*;

const ERROR: c_int = 3;
const OK: c_int = 0;

/// The messages an instance logged, through FMI 3's callback and its environment pointer.
#[derive(Default)]
struct Log(Mutex<Vec<(c_int, String, String)>>);

unsafe extern "C" fn log_message(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the tests pass a `Log` as the environment, and C strings.
    let (log, category, message) = unsafe {
        (
            &*(env as *const Log),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    log.0.lock().unwrap().push((status, category, message));
}

impl Log {
    fn last(&self) -> String {
        self.0
            .lock()
            .unwrap()
            .last()
            .map(|m| m.2.clone())
            .unwrap_or_default()
    }
}

/// The vehicle's FMU for FMI 3, unpacked: its resource directory (with a separator at the
/// end, as FMI 3 passes it) and its layout.
fn unpacked(name: &str) -> (String, Layout) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("abi")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let library = dir.join("library.so");
    std::fs::write(&library, b"").unwrap();
    let fmu = dir.join("vehicle.fmu");
    let model =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/data/models/vehicle_clutch.toml");
    let options = ExportOptions {
        fmi: FmiVersion::V3,
        set: Vec::new(),
        library: Some(library),
    };
    let (layout, _) = export(&model, &fmu, &options).unwrap_or_else(|e| panic!("{}", e.report()));
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    zip.extract(&dir).unwrap();
    (format!("{}/", dir.join("resources").display()), layout)
}

fn instantiate(resources: &str, token: &str, log: &Log) -> *mut c_void {
    instantiate_with(Some(resources), Some(token), false, log)
}

/// `fmi3InstantiateCoSimulation` with the strings given (null if `None`) and a logger.
fn instantiate_with(
    resources: Option<&str>,
    token: Option<&str>,
    event_mode: bool,
    log: &Log,
) -> *mut c_void {
    let text = |s: Option<&str>| s.map(|s| CString::new(s).unwrap());
    let (token, resources) = (text(token), text(resources));
    let pointer = |s: &Option<CString>| s.as_ref().map_or(std::ptr::null(), |s| s.as_ptr());
    // SAFETY: valid or null strings, and a logger with its environment that outlive the
    // instance.
    unsafe {
        fmi3InstantiateCoSimulation(
            c"abi".as_ptr(),
            pointer(&token),
            pointer(&resources),
            false,
            false,
            event_mode,
            false,
            std::ptr::null(),
            0,
            log as *const Log as *mut c_void,
            Some(log_message),
            std::ptr::null_mut(),
        )
    }
}

fn vr(layout: &Layout, name: &str) -> u32 {
    layout
        .iter()
        .find(|(_, e)| e.name == name)
        .map(|(vr, _)| vr)
        .unwrap()
}

#[test]
fn bad_pointers_and_lengths_are_errors_with_a_message() {
    let (resources, layout) = unpacked("pointers");
    let log = Log::default();
    let i = instantiate(&resources, &layout.token(), &log);
    assert!(!i.is_null(), "{}", log.last());
    // SAFETY: `i` is an instance; the pointers given are null or valid for their lengths.
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(i, true, 1e-8, 0.0, true, 3.0),
            OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), OK);
        let mut values = [0.0; 2];
        assert_eq!(
            fmi3GetFloat64(i, std::ptr::null(), 1, values.as_mut_ptr(), 1),
            ERROR
        );
        assert!(
            log.last()
                .contains("the value references is a null pointer for 1 values"),
            "{}",
            log.last()
        );
        let w = vr(&layout, "motor.rotor.w");
        assert_eq!(fmi3GetFloat64(i, &w, 1, std::ptr::null_mut(), 1), ERROR);
        assert!(
            log.last().contains("the values is a null pointer"),
            "{}",
            log.last()
        );
        assert_eq!(fmi3GetFloat64(i, &w, 1, values.as_mut_ptr(), 2), ERROR);
        assert!(
            log.last().contains("1 value references and 2 values"),
            "{}",
            log.last()
        );
        // Nothing to read is fine, whatever the pointers.
        assert_eq!(
            fmi3GetFloat64(i, std::ptr::null(), 0, std::ptr::null_mut(), 0),
            OK
        );
        assert_eq!(
            fmi3GetInt8(i, std::ptr::null(), 0, std::ptr::null_mut(), 0),
            OK
        );
        assert_eq!(fmi3GetInt8(i, &w, 1, std::ptr::null_mut(), 1), ERROR);
        assert!(
            log.last()
                .contains("'motor.rotor.w' is not an Int8 variable"),
            "{}",
            log.last()
        );
        // A step, then the value the step reached.
        let (mut event, mut terminate, mut early, mut last) = (true, true, true, 0.0);
        assert_eq!(
            fmi3DoStep(
                i,
                0.0,
                1.5,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last
            ),
            OK
        );
        assert_eq!((event, terminate, early, last), (false, false, false, 1.5));
        assert_eq!(
            fmi3DoStep(
                i,
                1.5,
                0.5,
                true,
                std::ptr::null_mut(),
                &mut terminate,
                &mut early,
                &mut last
            ),
            ERROR
        );
        assert!(
            log.last().contains("eventHandlingNeeded is a null pointer"),
            "{}",
            log.last()
        );
        assert_eq!(fmi3GetFloat64(i, &w, 1, values.as_mut_ptr(), 1), OK);
        assert!(values[0] > 0.0 && values[0] < 0.5, "{}", values[0]);
        assert_eq!(fmi3Terminate(i), OK);
        fmi3FreeInstance(i);
        // A null instance is refused without a log to write to.
        assert_eq!(fmi3ExitInitializationMode(std::ptr::null_mut()), ERROR);
        assert_eq!(fmi3Reset(std::ptr::null_mut()), ERROR);
        fmi3FreeInstance(std::ptr::null_mut());
    }
}

#[test]
fn an_instance_without_its_token_or_resources_is_null_and_says_why() {
    let (resources, layout) = unpacked("instantiate");
    let log = Log::default();
    assert!(instantiate(&resources, "{not-the-token}", &log).is_null());
    assert!(
        log.last()
            .contains("the description and the model disagree"),
        "{}",
        log.last()
    );
    assert!(instantiate("/no/such/resources/", &layout.token(), &log).is_null());
    assert!(
        log.last()
            .contains("cannot read /no/such/resources/clutchwork.json"),
        "{}",
        log.last()
    );
    assert!(instantiate_with(None, None, false, &log).is_null());
    assert!(
        log.last().contains("the instantiation token is missing"),
        "{}",
        log.last()
    );
    // Event mode, which the FMU does not have.
    let token = layout.token();
    assert!(instantiate_with(Some(&resources), Some(&token), true, &log).is_null());
    assert!(log.last().contains("no event mode"), "{}", log.last());
    let token = CString::new(token).unwrap();
    // FMI 2 without callbacks, as Model Exchange: null, and nothing to log to.
    // SAFETY: null or valid strings, null callbacks.
    let i = unsafe {
        fmi2Instantiate(
            c"abi".as_ptr(),
            0,
            token.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        )
    };
    assert!(i.is_null());
}
