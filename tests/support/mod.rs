//! What several facade tests share.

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
#[allow(dead_code)] // Not every test that includes this module reads every choice.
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
