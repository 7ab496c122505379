//! What several facade tests share (each test crate uses some of it).
#![allow(dead_code)]

use clutchwork::solvers::{simulate, SimResult};

/// Valid values of each friction law, as `(key, value)` pairs of a model file: what a test
/// starts from to build every kind. A new law needs its values here.
pub fn law_base(kind: &str) -> Vec<(String, String)> {
    let pairs: &[(&str, &str)] = match kind {
        "coulomb" => &[("mu", "0.5")],
        "static_kinetic" => &[("mu_static", "0.6"), ("mu_kinetic", "0.4")],
        "stribeck" => &[("static", "0.6"), ("kinetic", "0.4"), ("w_s", "0.1")],
        "table" => &[("speeds", "[0, 1]"), ("values", "[0.5, 0.4]")],
        other => panic!("no valid values for the friction law '{other}': add them here"),
    };
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Valid values of each kind of a choice key: a friction element's `law` ([`law_base`]) or
/// a tyre's `curve`. A new kind needs its values here.
pub fn choice_base(key: &str, kind: &str) -> Vec<(String, String)> {
    if key == "law" {
        return law_base(kind);
    }
    let pairs: &[(&str, &str)] = match (key, kind) {
        ("curve", "linear") => &[("stiffness", "10"), ("mu_max", "1")],
        ("curve", "magic") => &[("B", "10"), ("C", "1.9"), ("D", "1"), ("E", "0.97")],
        other => panic!("no valid values for {other:?}: add them here"),
    };
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// The run of a shipped model file (`path` from the repository's root), or a panic with the
/// file's report.
pub fn run_file(path: &str) -> SimResult {
    let built = clutchwork::file::open(std::path::Path::new(path), Vec::new())
        .unwrap_or_else(|e| panic!("{}", e.report()));
    simulate(&built.system, &built.options).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Asserts that two runs have the same samples of `names`, to round-off (1e-9 of each
/// value, absolute below 1): a model file against the Rust model it writes down.
pub fn assert_same_samples(a: &SimResult, b: &SimResult, names: &[&str]) {
    for name in names {
        let (x, y) = (a.column(name).unwrap(), b.column(name).unwrap());
        assert_eq!(x.len(), y.len(), "{name}: sample counts");
        for (p, q) in x.iter().zip(y) {
            assert!(
                (p - q).abs() <= 1e-9 * q.abs().max(1.0),
                "{name}: {p} vs {q}"
            );
        }
    }
}

/// The value of `name` just before the event at `t` (the first of its two rows).
pub fn before(res: &SimResult, name: &str, t: f64) -> f64 {
    let k = (res.time.iter().position(|&s| s == t)).unwrap_or_else(|| panic!("no sample at {t}"));
    res.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))[k]
}
