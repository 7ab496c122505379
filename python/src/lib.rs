//! `clutchwork._native`: the Rust side of the Python package. Models are read and built by
//! the facade's model-file reader (`clutchwork::file`), run by the engine's `simulate_with`
//! with the GIL released, and swept on a rayon pool; the Python package (`python/clutchwork`)
//! wraps what this module returns in classes of its own.

mod convert;
mod errors;
mod options;
mod sweep;

use std::path::PathBuf;
use std::time::Instant;

use clutchwork::cli::{run as run_cli, Terminal};
use clutchwork::file::library::library;
use clutchwork::file::read::read_model_text;
use clutchwork::file::{build, compile_initial, read, Built, Diagnostic, Override};
use clutchwork::solvers::{simulate_with, SimOptions, SimResult};
use numpy::{IntoPyArray, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use errors::{argument, diagnostic, guarded, Failure};

/// A model built from its text, with what it was built from (so it can be pickled and
/// rebuilt, on a Dask worker for instance).
pub struct Compiled {
    built: Built,
    /// The file it was read as (names it in messages, anchors its includes).
    path: PathBuf,
    /// Its text.
    text: String,
    /// Its `--set PATH=VALUE` overrides.
    set: Vec<String>,
}

impl Compiled {
    /// Reads `text` as the file `path` with the overrides `set`, builds it and compiles its
    /// initial mode, as the command line opens a model.
    fn new(path: PathBuf, text: String, set: Vec<String>) -> Result<Compiled, Diagnostic> {
        let overrides = set
            .iter()
            .map(|a| Override::from_argument(a))
            .collect::<Result<Vec<_>, _>>()?;
        let built = build(&read::load_str(&path, text.clone(), overrides)?)?;
        compile_initial(&built, &path)?;
        Ok(Compiled {
            built,
            path,
            text,
            set,
        })
    }

    /// One run with parameter values `p`, a panic caught as a failure.
    fn run(&self, p: &[f64], options: &SimOptions) -> Result<SimResult, Failure> {
        guarded(|| simulate_with(&self.built.system, p, options))
            .map_err(Failure::Panic)?
            .map_err(Failure::Sim)
    }
}

/// Builds a model in `py`'s absence (the GIL released), a panic caught as an error.
fn compile(py: Python<'_>, path: PathBuf, text: String, set: Vec<String>) -> PyResult<System> {
    let label = path.clone();
    let built = py.detach(|| guarded(|| Compiled::new(path, text, set)));
    match built {
        Ok(Ok(c)) => Ok(System(c)),
        Ok(Err(d)) => Err(diagnostic(py, &d)),
        Err(panic) => Err(diagnostic(py, &Diagnostic::file(&label, panic))),
    }
}

/// A model, built and ready to run: from `load`, `loads` or `Model.build`.
#[pyclass(frozen, module = "clutchwork._native")]
pub struct System(Compiled);

#[pymethods]
impl System {
    /// The model's name.
    #[getter]
    fn name(&self) -> &str {
        self.0.built.system.model().name()
    }

    /// The file it was read from (or the name given to its text).
    #[getter]
    fn path(&self) -> String {
        self.0.path.display().to_string()
    }

    /// Every variable and its unit, in the model's order.
    #[getter]
    fn variables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for v in self.0.built.system.model().vars() {
            d.set_item(&v.path, v.unit)?;
        }
        Ok(d)
    }

    /// Every parameter of the built model and its value (SI).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for p in self.0.built.system.model().params() {
            d.set_item(&p.path, p.value)?;
        }
        Ok(d)
    }

    /// The unit of a variable or parameter.
    fn unit(&self, py: Python<'_>, path: &str) -> PyResult<&'static str> {
        let m = self.0.built.system.model();
        if let Ok(id) = m.var_id(path) {
            return Ok(m.vars()[id.index()].unit);
        }
        m.param_id(path)
            .map(|id| m.params()[id.index()].unit)
            .map_err(|e| argument(py, e.to_string()))
    }

    /// The run options of the file's `[simulation]` table, by its keys.
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        options::describe(py, &self.0.built.options)
    }

    /// What the model's files give but the model does not use, as the command line warns.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.0
            .built
            .warnings
            .iter()
            .map(Diagnostic::report)
            .collect()
    }

    /// One run with the file's options changed by `options` and parameters by `params`;
    /// the result as a dict of arrays, events and statistics.
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        options: &Bound<'py, PyDict>,
        params: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let c = &self.0;
        let opts = options::apply(&c.built.options, options)?;
        let p = options::param_values(c.built.system.model(), params)?;
        // The command line's checks before a run: the output budget, signals too fast.
        let mut warned = c
            .built
            .preflight(&c.path, &opts, &p)
            .map_err(|d| diagnostic(py, &d))?;
        let result = py
            .detach(|| c.run(&p, &opts))
            .map_err(|f| f.to_py(py, &c.built, &c.path))?;
        warned.extend((result.warnings.iter()).map(|w| c.built.run_warning(w, &c.path)));
        let warnings: Vec<String> = warned.iter().map(Diagnostic::report).collect();
        convert::result(py, c.built.system.model(), result, warnings)
    }

    /// The times (s) of `repeats` runs, each measured in Rust around `simulate_with` alone:
    /// what the benchmark compares a Python call with.
    fn _time_runs(
        &self,
        py: Python<'_>,
        options: &Bound<'_, PyDict>,
        params: &Bound<'_, PyDict>,
        repeats: usize,
    ) -> PyResult<Vec<f64>> {
        let c = &self.0;
        let opts = options::apply(&c.built.options, options)?;
        let p = options::param_values(c.built.system.model(), params)?;
        py.detach(|| {
            (0..repeats)
                .map(|_| {
                    let clock = Instant::now();
                    c.run(&p, &opts).map(|_| clock.elapsed().as_secs_f64())
                })
                .collect::<Result<Vec<_>, _>>()
        })
        .map_err(|f| f.to_py(py, &c.built, &c.path))
    }

    /// Runs each row of `values` (one column per parameter of `paths`) and measures
    /// `metrics`; returns the metric texts, a runs × metrics array (NaN where a run failed)
    /// and each run's error or `None`.
    #[pyo3(signature = (paths, values, metrics, options, threads=None))]
    fn sweep<'py>(
        &self,
        py: Python<'py>,
        paths: Vec<String>,
        values: PyReadonlyArray2<'py, f64>,
        metrics: Vec<String>,
        options: &Bound<'py, PyDict>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let c = &self.0;
        let (n, columns) = (values.shape()[0], values.shape()[1]);
        if columns != paths.len() {
            return Err(argument(
                py,
                format!("{columns} columns of values for {} parameters", paths.len()),
            ));
        }
        let flat = values.as_slice().map_err(|_| {
            argument(
                py,
                "values must be a C-contiguous, aligned array of float64",
            )
        })?;
        let opts = options::apply(&c.built.options, options)?;
        let plan = sweep::Plan::new(c, &paths, &metrics, opts).map_err(|m| argument(py, m))?;
        let rows: Vec<&[f64]> = if columns == 0 {
            vec![&[]; n]
        } else {
            flat.chunks(columns).collect()
        };
        plan.check(c, &rows).map_err(|m| argument(py, m))?;
        let outcomes = py
            .detach(|| plan.run(c, &rows, threads))
            .map_err(|m| argument(py, m))?;
        let texts = plan.metric_texts();
        let mut table = Vec::with_capacity(outcomes.len() * texts.len());
        let mut failures = Vec::with_capacity(outcomes.len());
        for o in outcomes {
            match o {
                Ok(ms) => {
                    table.extend(ms);
                    failures.push(None);
                }
                Err(e) => {
                    table.extend(std::iter::repeat_n(f64::NAN, texts.len()));
                    failures.push(Some(e));
                }
            }
        }
        let table = table
            .into_pyarray(py)
            .reshape([failures.len(), texts.len()])?;
        PyTuple::new(
            py,
            [
                texts.into_pyobject(py)?.into_any(),
                table.into_any(),
                failures.into_pyobject(py)?.into_any(),
            ],
        )
    }

    /// The budget in bytes of the cache that keeps the modes runs met compiled
    /// (`set_cache_budget`).
    #[getter]
    fn cache_budget(&self) -> usize {
        self.0.built.system.cache_budget()
    }

    /// Bounds in bytes what the compiled modes (and their impulse problems) a run meets may
    /// keep, 128 MiB to start with: beyond it the least recently used are dropped, and
    /// compiled again if a run meets them again. 0 keeps only what a run is using. Results
    /// do not depend on it; a model with many modes runs faster with a larger one.
    fn set_cache_budget(&self, py: Python<'_>, bytes: i64) -> PyResult<()> {
        let bytes = usize::try_from(bytes).map_err(|_| {
            argument(
                py,
                format!("the cache budget is a number of bytes, at least 0, not {bytes}"),
            )
        })?;
        self.0.built.system.set_cache_budget(bytes);
        Ok(())
    }

    /// What the cache holds now, in bytes (estimated as its budget counts them).
    #[getter]
    fn cached_bytes(&self) -> usize {
        self.0.built.system.cached_bytes()
    }

    /// Pickled as what it was built from, with its cache budget; unpickling builds it again
    /// (`clutchwork._api._rebuild`, which counts the rebuilds of its process).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Py<PyAny>)> {
        let rebuild = py.import("clutchwork._api")?.getattr("_rebuild")?;
        let c = &self.0;
        let args = (
            c.path.display().to_string(),
            c.text.clone(),
            c.set.clone(),
            c.built.system.cache_budget(),
        );
        Ok((rebuild, args.into_pyobject(py)?.into_any().unbind()))
    }

    fn __repr__(&self) -> String {
        let m = self.0.built.system.model();
        format!(
            "<clutchwork.System '{}' from {}: {} variables, {} parameters>",
            m.name(),
            self.0.path.display(),
            m.vars().len(),
            m.params().len()
        )
    }
}

/// Reads, builds and checks the model file `path` with the overrides `set`
/// (`PATH=VALUE`, as `--set`).
#[pyfunction]
fn load(py: Python<'_>, path: PathBuf, set: Vec<String>) -> PyResult<System> {
    let text = read_model_text(&path).map_err(|d| diagnostic(py, &d))?;
    compile(py, path, text, set)
}

/// Reads, builds and checks a model given as text, as if from the file `path`.
#[pyfunction]
fn loads(py: Python<'_>, text: String, path: PathBuf, set: Vec<String>) -> PyResult<System> {
    compile(py, path, text, set)
}

/// Every component type, in library order, with its description as `clutchwork list`
/// prints it.
#[pyfunction]
fn list_types(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let mut out = Vec::new();
    run_cli(&["list".into()], &mut out, Terminal { progress: false })
        .map_err(|e| argument(py, e.to_string()))?;
    let text = String::from_utf8_lossy(&out);
    let d = PyDict::new(py);
    for ty in library() {
        let head = format!("{} ({})", ty.name, ty.module);
        let block: Vec<&str> = text
            .lines()
            .skip_while(|l| *l != head && !l.starts_with(&format!("{head}:")))
            .enumerate()
            .take_while(|(k, l)| *k == 0 || l.starts_with(' '))
            .map(|(_, l)| l)
            .collect();
        d.set_item(ty.name, block.join("\n"))?;
    }
    Ok(d)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<System>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(loads, m)?)?;
    m.add_function(wrap_pyfunction!(list_types, m)?)?;
    Ok(())
}
