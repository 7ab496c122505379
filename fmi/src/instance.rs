//! One FMU instance: its model, its settings and its run, through FMI's life cycle
//! (instantiated, initialisation, stepping, terminated), in safe Rust. The C API of either
//! FMI version is a thin layer over it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use clutchwork::file::read::load;
use clutchwork::file::{compile_initial, Built, Override};
use clutchwork::fmu::build_with_inputs;
use clutchwork::fmu::{Causality, FmiVersion, Kind, Layout, Manifest, ValueType, MANIFEST};
use clutchwork::solvers::{EventRecord, OutputGrid, Session, SimOptions};
use self_cell::self_cell;

use crate::log::Logger;

self_cell!(
    /// A built model and the session running it.
    struct Running {
        owner: Built,
        #[not_covariant]
        dependent: Session,
    }
);

/// Where an instance is in FMI's life cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Instantiated: parameters and the experiment may be set.
    Instantiated,
    /// Between entering and exiting initialisation mode.
    Initialization,
    /// Stepping.
    Stepping,
    /// Terminated: values can still be read.
    Terminated,
    /// A run failed: only reset, terminate, free and reads remain.
    Failed,
}

impl Phase {
    /// Every phase.
    pub const ANY: [Phase; 5] = [
        Phase::Instantiated,
        Phase::Initialization,
        Phase::Stepping,
        Phase::Terminated,
        Phase::Failed,
    ];
    /// Where values can be read.
    pub const READABLE: [Phase; 4] = [
        Phase::Initialization,
        Phase::Stepping,
        Phase::Terminated,
        Phase::Failed,
    ];
    /// Where values can be set (which ones, the instance decides).
    pub const SETTABLE: [Phase; 3] = [Phase::Instantiated, Phase::Initialization, Phase::Stepping];
}

/// A failed call: the message the importer's logger receives with `fmiError`.
pub type Refusal = String;

/// The model and settings of an instance, and its run once initialised.
pub struct Instance {
    /// The instance's name, for the log.
    pub name: String,
    pub fmi: FmiVersion,
    pub log: Logger,
    phase: Phase,
    file: PathBuf,
    manifest: Manifest,
    layout: Layout,
    /// The model as built from the file, when no run holds it.
    built: Option<Built>,
    running: Option<Running>,
    /// File parameters set since instantiation (SI).
    file_values: BTreeMap<String, f64>,
    /// Component parameters set since instantiation.
    param_values: BTreeMap<u32, f64>,
    start: f64,
    stop: Option<f64>,
    tolerance: Option<f64>,
}

impl Instance {
    /// Reads the model of the FMU whose `resources/` directory is `resources`, builds it and
    /// checks that its layout is the one `token` describes.
    pub fn new(
        name: &str,
        fmi: FmiVersion,
        resources: &Path,
        token: &str,
        log: Logger,
    ) -> Result<Instance, Refusal> {
        let manifest_path = resources.join(MANIFEST);
        let text = std::fs::read_to_string(&manifest_path)
            .map_err(|e| format!("cannot read {}: {e}", manifest_path.display()))?;
        let manifest: Manifest = serde_json::from_str(&text).map_err(|e| {
            format!(
                "{} is not a clutchwork manifest: {e}",
                manifest_path.display()
            )
        })?;
        if manifest.fmi != fmi {
            return Err(format!(
                "this FMU was exported for {:?}, not instantiated as one",
                manifest.fmi
            ));
        }
        let file = manifest.model_path(resources);
        let (built, layout) = load_model(&file, &manifest.set, &BTreeMap::new())?;
        if layout.token() != token || manifest.token != token {
            return Err(format!(
                "the instantiation token {token} is not this FMU's model's ({}): the \
                 description and the model disagree",
                layout.token()
            ));
        }
        Ok(Instance {
            name: name.to_string(),
            fmi,
            log,
            phase: Phase::Instantiated,
            start: built.options.start,
            stop: None,
            tolerance: None,
            file,
            manifest,
            layout,
            built: Some(built),
            running: None,
            file_values: BTreeMap::new(),
            param_values: BTreeMap::new(),
        })
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Refuses `call` unless the instance is in one of `phases`.
    pub fn require(&self, call: &str, phases: &[Phase]) -> Result<(), Refusal> {
        if phases.contains(&self.phase) {
            return Ok(());
        }
        let now = match self.phase {
            Phase::Instantiated => "before initialisation",
            Phase::Initialization => "in initialisation mode",
            Phase::Stepping => "while stepping",
            Phase::Terminated => "after terminate",
            Phase::Failed => "after an error (only reset and free remain)",
        };
        Err(format!("{call} is not allowed {now}"))
    }

    /// The experiment: the start time, the stop time if defined, the tolerance if defined.
    pub fn setup(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<(), Refusal> {
        if !start.is_finite() {
            return Err(format!("the start time {start} is not a finite number"));
        }
        if let Some(s) = stop.filter(|s| !(*s > start && s.is_finite())) {
            return Err(format!(
                "the stop time {s} must be after the start time {start}"
            ));
        }
        if let Some(t) = tolerance.filter(|t| !(*t > 0.0 && *t < 1.0)) {
            return Err(format!("the tolerance {t} must lie between 0 and 1"));
        }
        self.start = start;
        self.stop = stop;
        self.tolerance = tolerance;
        Ok(())
    }

    /// Enters initialisation mode.
    pub fn enter_initialization(&mut self) {
        self.phase = Phase::Initialization;
    }

    /// Exits initialisation mode: the run starts (the initial event) with the values set.
    pub fn exit_initialization(&mut self) -> Result<(), Refusal> {
        self.ensure_running()?;
        self.phase = Phase::Stepping;
        Ok(())
    }

    /// Sets the value of `vr`, of type `ty`: a file parameter before the run starts, a
    /// component parameter or an input at any time (while stepping, a change is an event at
    /// the current time).
    pub fn set(&mut self, vr: u32, ty: ValueType, value: f64) -> Result<(), Refusal> {
        let entry = self.entry(vr)?.clone();
        if entry.value_type != ty {
            return Err(format!("'{}' is not {} variable", entry.name, article(ty)));
        }
        if !matches!(entry.causality, Causality::Parameter | Causality::Input) {
            return Err(format!(
                "'{}' is {}: only parameters and inputs can be set",
                entry.name,
                describe(entry.causality)
            ));
        }
        if !value.is_finite() {
            return Err(format!("'{}' cannot be {value}", entry.name));
        }
        let stepping = self.phase == Phase::Stepping;
        match entry.kind {
            Kind::FileParameter(_) if stepping => {
                return Err(format!(
                    "parameter '{}' of the model file is fixed (a change builds the model \
                     again): set it before exiting initialisation mode",
                    entry.name
                ))
            }
            Kind::FileParameter(name) => {
                self.file_values.insert(name, value);
            }
            Kind::Parameter(id) | Kind::Input(id) => {
                let model = self.model_built().system.model();
                model.check_param(id, value).map_err(|e| e.to_string())?;
                if stepping {
                    self.with_session_mut(|s| s.set_input(id, value))?
                        .map_err(|e| e.to_string())?;
                }
                self.param_values.insert(id.0, value);
            }
            _ => unreachable!("only parameters and inputs can be set"),
        }
        if !stepping {
            // A run started by a read in initialisation mode starts again with the value.
            self.stop_running();
        }
        Ok(())
    }

    /// Reads the value of `vr`, of type `ty` (a Boolean as 0 or 1, a mode as its index).
    /// An output read after an input was set takes the input first.
    pub fn get(&mut self, vr: u32, ty: ValueType) -> Result<f64, Refusal> {
        let entry = self.entry(vr)?.clone();
        if entry.value_type != ty {
            return Err(format!("'{}' is not {} variable", entry.name, article(ty)));
        }
        let set_or_start = |values: &BTreeMap<u32, f64>, k: u32| {
            values
                .get(&k)
                .copied()
                .unwrap_or_else(|| entry.start.unwrap_or(f64::NAN))
        };
        match entry.kind {
            Kind::FileParameter(name) => Ok(self
                .file_values
                .get(&name)
                .copied()
                .unwrap_or_else(|| entry.start.unwrap_or(f64::NAN))),
            Kind::Parameter(id) | Kind::Input(id) => Ok(set_or_start(&self.param_values, id.0)),
            Kind::Time => Ok(self.time()),
            Kind::Variable(v) => self.with_inputs_applied(|s| s.values()[v.index()]),
            Kind::Mode(d) => self.with_inputs_applied(|s| s.discretes()[d.index()] as f64),
        }
    }

    /// Reads from the session after taking the inputs set since the last step (an event
    /// at the current time if any changed).
    fn with_inputs_applied(&mut self, read: impl FnOnce(&Session) -> f64) -> Result<f64, Refusal> {
        let stepping = self.phase == Phase::Stepping;
        let applied = self.with_session_mut(|s| {
            if stepping {
                s.apply_inputs()?;
            }
            Ok::<_, clutchwork::solvers::SimError>(read(s))
        })?;
        applied.map_err(|e| {
            let message = self.run_failed(&e);
            self.phase = Phase::Failed;
            message
        })
    }

    /// Refuses a value reference of a type the FMU has none of.
    pub fn no_such_type(&self, vr: u32, type_name: &str) -> Refusal {
        match self.entry(vr) {
            Ok(e) => format!("'{}' is not {type_name} variable", e.name),
            Err(refusal) => refusal,
        }
    }

    /// The current time: the start time until the run starts.
    pub fn time(&self) -> f64 {
        match &self.running {
            Some(r) => r.with_dependent(|_, s| s.time()),
            None => self.start,
        }
    }

    /// Integrates from `tc` by `h`: every event on the way happens inside, as in a whole run.
    /// Returns the events taken.
    pub fn do_step(&mut self, tc: f64, h: f64) -> Result<Vec<EventRecord>, Refusal> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(format!("the communication step {h} must be positive"));
        }
        let now = self.time();
        let slack = 1e-9 * tc.abs().max(1.0);
        if tc < now - slack {
            return Err(format!(
                "doStep from t = {tc}: the FMU is at t = {now} and cannot go back (it cannot \
                 get and set its state, so there is no rollback)"
            ));
        }
        if tc > now + slack {
            return Err(format!(
                "doStep from t = {tc}: the FMU is at t = {now}; a step starts where the last \
                 one ended"
            ));
        }
        let mut target = (tc + h).max(now);
        if let Some(stop) = self.stop {
            if target > stop + slack {
                return Err(format!(
                    "doStep to t = {} goes past the stop time {stop}",
                    tc + h
                ));
            }
            target = target.min(stop);
        }
        let result = self.with_session_mut(|s| s.advance_to(target).map(<[_]>::to_vec));
        match result {
            Ok(Ok(events)) => Ok(events),
            Ok(Err(e)) => {
                let message = self.run_failed(&e);
                self.phase = Phase::Failed;
                Err(message)
            }
            Err(refusal) => Err(refusal),
        }
    }

    /// Marks the instance failed after an internal error: only reset and free remain.
    pub fn fail(&mut self) {
        self.phase = Phase::Failed;
    }

    /// Terminates the run; values can still be read.
    pub fn terminate(&mut self) {
        self.phase = Phase::Terminated;
    }

    /// Back to the state after instantiation: the defaults, no run.
    pub fn reset(&mut self) -> Result<(), Refusal> {
        self.stop_running();
        if !self.file_values.is_empty() {
            self.built = Some(load_model(&self.file, &self.manifest.set, &BTreeMap::new())?.0);
        }
        self.file_values.clear();
        self.param_values.clear();
        self.start = self.model_built().options.start;
        self.stop = None;
        self.tolerance = None;
        self.phase = Phase::Instantiated;
        Ok(())
    }

    fn entry(&self, vr: u32) -> Result<&clutchwork::fmu::Entry, Refusal> {
        self.layout
            .get(vr)
            .filter(|e| e.kind != Kind::Time || self.fmi == FmiVersion::V3)
            .ok_or_else(|| unknown(vr))
    }

    /// The built model, whether a run holds it or not.
    fn model_built(&self) -> &Built {
        match (&self.built, &self.running) {
            (Some(b), _) => b,
            (None, Some(r)) => r.borrow_owner(),
            (None, None) => unreachable!("an instance always has its model"),
        }
    }

    /// Ends the run, if one was started, keeping the model.
    fn stop_running(&mut self) {
        if let Some(r) = self.running.take() {
            self.built = Some(r.into_owner());
        }
    }

    /// Starts the run if it has not started: rebuilds the model if a file parameter was set,
    /// then the session with the parameters and experiment set.
    fn ensure_running(&mut self) -> Result<(), Refusal> {
        if self.running.is_some() {
            return Ok(());
        }
        let built = match self.built.take() {
            Some(b) if self.file_values.is_empty() => b,
            Some(b) => {
                let rebuilt = load_model(&self.file, &self.manifest.set, &self.file_values);
                match rebuilt {
                    Ok((r, layout)) if layout.token() == self.layout.token() => r,
                    Ok(_) => {
                        self.built = Some(b);
                        return Err("the file parameters set change the model's variables, \
                                    which an FMU cannot: set them in the model file and \
                                    export it again"
                            .into());
                    }
                    Err(e) => {
                        self.built = Some(b);
                        return Err(e);
                    }
                }
            }
            None => unreachable!("an instance without a run has its model"),
        };
        let mut p = built.system.model().param_values();
        for (&k, &v) in &self.param_values {
            p[k as usize] = v;
        }
        let options = self.options(&built.options);
        let file = self.file.clone();
        let running = Running::try_new(built, |b| Session::start(&b.system, p, options));
        match running {
            Ok(r) => {
                self.running = Some(r);
                Ok(())
            }
            Err(e) => {
                // The model is lost with the failed session's owner: build it again.
                let message = e.to_string();
                self.built = Some(load_model(&file, &self.manifest.set, &self.file_values)?.0);
                Err(format!("the run could not start: {message}"))
            }
        }
    }

    /// The run's options: the file's, from the experiment's start to its stop (or without
    /// end), at its tolerance (the absolute one scaled with it), without samples.
    fn options(&self, file: &SimOptions) -> SimOptions {
        let rtol = self.tolerance.unwrap_or(file.rtol);
        SimOptions {
            start: self.start,
            stop: self.stop.unwrap_or(f64::MAX),
            rtol,
            atol: file.atol * rtol / file.rtol,
            output: OutputGrid::EventsOnly,
            energy_ledger: false,
            ..file.clone()
        }
    }

    fn with_session_mut<T>(&mut self, f: impl FnOnce(&mut Session) -> T) -> Result<T, Refusal> {
        self.ensure_running()?;
        let running = self.running.as_mut().expect("started");
        Ok(running.with_dependent_mut(|_, s| f(s)))
    }

    /// A run's error in the words of the command line, with the place in the model file.
    fn run_failed(&self, e: &clutchwork::solvers::SimError) -> Refusal {
        self.model_built().run_failed(e, &self.file).report()
    }
}

fn unknown(vr: u32) -> Refusal {
    format!("value reference {vr} is not a variable of this FMU")
}

/// The type with its article, as messages name it.
fn article(ty: ValueType) -> &'static str {
    match ty {
        ValueType::Real => "a real",
        ValueType::Integer => "an integer",
        ValueType::Boolean => "a Boolean",
    }
}

fn describe(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "a parameter",
        Causality::Input => "an input",
        Causality::Output => "an output",
        Causality::Local => "a local variable",
        Causality::Independent => "time",
    }
}

/// Loads and builds the model file with the export's settings and the file parameters set,
/// its undriven inputs driven from outside; its layout.
fn load_model(
    file: &Path,
    set: &[String],
    file_values: &BTreeMap<String, f64>,
) -> Result<(Built, Layout), Refusal> {
    let arguments = set
        .iter()
        .cloned()
        .chain(file_values.iter().map(|(k, v)| format!("{k}={v:?}")));
    let overrides = arguments
        .map(|a| Override::from_argument(&a))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|d| d.report())?;
    let (built, inputs) = load(file, overrides)
        .and_then(|l| build_with_inputs(&l))
        .map_err(|d| d.report())?;
    compile_initial(&built, file).map_err(|d| d.report())?;
    let layout = Layout::of(&built, &inputs);
    Ok((built, layout))
}
