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
