//! Sweeps: one run per row of a design (values of parameters of the built model), in
//! parallel on a thread pool, each reduced to metrics as the command line's `sweep` does.
//!
//! The model is built once; each run sets its row in its own copy of the parameter vector
//! (`simulate_with`), so the compiled modes are shared by every run and thread. A run that
//! fails gives its error instead of metrics, worded as in the command line's `sweep.csv`.

use clutchwork::metric::Metric;
use clutchwork::modeling::ParamId;
use clutchwork::solvers::SimOptions;
use rayon::prelude::*;

use crate::Compiled;

/// A sweep ready to run: the parameters its rows set, its metrics, and the options with
/// what the metrics read recorded.
pub struct Plan {
    params: Vec<ParamId>,
    metrics: Vec<Metric>,
    options: SimOptions,
}

/// One run's metrics, or why it has none.
pub type Outcome = Result<Vec<f64>, String>;

impl Plan {
    /// A sweep of `model` setting the parameters `paths` in each row, measuring `metrics`
    /// (by default `final` of each variable the options record). The runs record only what
    /// the metrics read.
    pub fn new(
        model: &Compiled,
        paths: &[String],
        metrics: &[String],
        mut options: SimOptions,
    ) -> Result<Plan, String> {
        let m = model.built.system.model();
        let params = paths
            .iter()
            .map(|p| m.param_id(p).map_err(|e| e.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        let texts: Vec<String> = if metrics.is_empty() {
            options
                .record
                .iter()
                .map(|v| format!("final({v})"))
                .collect()
        } else {
            metrics.to_vec()
        };
        if texts.is_empty() {
            return Err("give metrics (the model records no variables to default to)".into());
        }
        let metrics = texts
            .iter()
            .map(|t| Metric::parse(t).map_err(|e| e.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        options.record.clear();
        for metric in &metrics {
            for v in metric.variables() {
                m.var_id(&v)
                    .map_err(|e| format!("metric '{metric}': {e}"))?;
                if !options.record.contains(&v) {
                    options.record.push(v);
                }
            }
        }
        if options.record.is_empty() {
            // Metrics of constants only: record one variable so the runs stay small.
            options
                .record
                .extend(m.vars().first().map(|v| v.path.clone()));
        }
        Ok(Plan {
            params,
            metrics,
            options,
        })
    }

    /// The metrics' texts, in order.
    pub fn metric_texts(&self) -> Vec<String> {
        self.metrics.iter().map(|m| m.text.clone()).collect()
    }

    /// Checks that every value of `rows` (one value per parameter each) is in its
    /// parameter's range and keeps the relations between the model's parameters.
    pub fn check(&self, model: &Compiled, rows: &[&[f64]]) -> Result<(), String> {
        let m = model.built.system.model();
        let mut p = m.param_values();
        for (k, row) in rows.iter().enumerate() {
            for (id, &v) in self.params.iter().zip(row.iter()) {
                p[id.index()] = v;
            }
            m.check_params(&p)
                .map_err(|e| format!("design row {k}: {e}"))?;
        }
        Ok(())
    }

    /// Runs every row on a pool of `threads` threads (every core if `None`), in order.
    pub fn run(
        &self,
        model: &Compiled,
        rows: &[&[f64]],
        threads: Option<usize>,
    ) -> Result<Vec<Outcome>, String> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| format!("threads: {e}"))?;
        let base = model.built.system.model().param_values();
        Ok(pool.install(|| {
            rows.par_iter()
                .map(|row| {
                    let mut p = base.clone();
                    for (id, &v) in self.params.iter().zip(row.iter()) {
                        p[id.index()] = v;
                    }
                    self.measure(model, &p)
                })
                .collect()
        }))
    }

    fn measure(&self, model: &Compiled, p: &[f64]) -> Outcome {
        let result = model
            .run(p, &self.options)
            .map_err(|f| f.diagnostic(&model.built, &model.path).message.clone())?;
        self.metrics
            .iter()
            .map(|m| m.evaluate(&result).map_err(|e| e.to_string()))
            .collect()
    }
}
