//! Random bytes, random edits of good files and random model documents never make the
//! reader panic: each is a model or an error. (The cargo-fuzz target in `fuzz/` explores
//! the same entry point without bounds.) Nor do random metric expressions of `sweep`, parsed
//! and evaluated.

use std::path::Path;

use clutchwork::cli::metric::Metric;
use clutchwork::file::check_text;
use clutchwork::file::library::library;
use clutchwork::solvers::SimResult;

/// xorshift64*: a small deterministic generator, so that a failure reproduces.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

fn check_both(text: &str) {
    for name in ["random.toml", "random.json"] {
        let _ = check_text(Path::new(name), text.to_string());
    }
}

#[test]
fn random_bytes_never_panic() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for _ in 0..2000 {
        let len = rng.below(160);
        let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
        check_both(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn random_edits_of_good_files_never_panic() {
    const PIECES: [&str; 20] = [
        "\"",
        "[",
        "]",
        "{",
        "}",
        "=",
        ",",
        ".",
        "\n",
        " ",
        "0",
        "-1e400",
        "nan",
        "\"3 rpm\"",
        "type",
        "law",
        "\"Inertia\"",
        "[[x]]",
        "\\u",
        "#",
    ];
    let files = [
        "tests/data/good/lockup.toml",
        "tests/data/good/lockup.json",
        "models/data/models/rig_clutch.toml",
    ];
    let mut rng = Rng(42);
    let mut built = 0;
    for file in files {
        let original = std::fs::read_to_string(file).unwrap();
        for _ in 0..300 {
            let mut text = original.clone();
            for _ in 0..1 + rng.below(4) {
                let mut at = rng.below(text.len() + 1);
                while !text.is_char_boundary(at) {
                    at -= 1;
                }
                let mut end = (at + rng.below(6)).min(text.len());
                while !text.is_char_boundary(end) {
                    end -= 1;
                }
                let piece = if rng.below(3) == 0 {
                    ""
                } else {
                    *rng.pick(&PIECES)
                };
                text.replace_range(at..end, piece);
            }
            let name = if file.ends_with(".json") {
                "edit.json"
            } else {
                "edit.toml"
            };
            built += usize::from(check_text(Path::new(name), text).is_ok());
        }
    }
    assert!(built > 50, "{built} edited files still built");
}

/// A random value for a key: numbers of every size and sign, quantities with good and bad
/// units, strings, booleans, arrays and tables.
fn value(rng: &mut Rng, depth: usize) -> String {
    const UNITS: [&str; 12] = [
        "rpm", "rad/s", "kg.m2", "mH", "mOhm", "V", "N.m", "%", "km/h", "s", "parsec", "m/s^x",
    ];
    const NUMBERS: [&str; 10] = [
        "0", "1", "-1", "0.5", "1e308", "-1e-308", "nan", "inf", "-0.0", "3",
    ];
    match rng.below(if depth > 2 { 4 } else { 8 }) {
        0 | 6 | 7 => rng.pick(&NUMBERS).to_string(),
        1 => format!("\"{} {}\"", rng.pick(&NUMBERS), rng.pick(&UNITS)),
        2 => rng.pick(&["true", "false", "\"x.y\"", "\"\""]).to_string(),
        3 => format!("{}.{}", rng.below(100), rng.below(100)),
        4 => {
            let items: Vec<String> = (0..rng.below(4)).map(|_| value(rng, depth + 1)).collect();
            format!("[{}]", items.join(", "))
        }
        _ => {
            let keys = ["coulomb", "stribeck", "mu", "static", "table", "speeds"];
            let items: Vec<String> = (0..rng.below(3))
                .map(|_| format!("{} = {}", rng.pick(&keys), value(rng, depth + 1)))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
    }
}

#[test]
fn random_models_never_panic() {
    let names = ["a", "b", "c", "d"];
    let connectors = [
        "flange_a", "flange_b", "flange", "p", "n", "y", "u", "v", "engaged", "support", "w", "tau",
    ];
    let mut rng = Rng(7);
    let mut built = 0;
    for _ in 0..3000 {
        let mut doc = String::from("[components]\n");
        for name in &names[..1 + rng.below(names.len())] {
            let ty = rng.pick(library());
            let mut keys = vec![format!("type = \"{}\"", ty.name)];
            for _ in 0..rng.below(3) {
                let key = if ty.keys.is_empty() || rng.below(10) == 0 {
                    "bogus"
                } else {
                    rng.pick(ty.keys)
                };
                keys.push(format!("{key} = {}", value(&mut rng, 0)));
            }
            doc.push_str(&format!("{name} = {{ {} }}\n", keys.join(", ")));
        }
        doc.push_str("\n[connections]\n");
        for _ in 0..rng.below(4) {
            let end = |rng: &mut Rng| format!("{}.{}", rng.pick(&names), rng.pick(&connectors));
            let (a, b) = (end(&mut rng), end(&mut rng));
            if a != b {
                doc.push_str(&format!("\"{a}\" = \"{b}\"\n"));
            }
        }
        if rng.below(2) == 0 {
            let key = rng.pick(&[
                "stop", "start", "rtol", "interval", "times", "record", "solver",
            ]);
            doc.push_str(&format!("\n[simulation]\n{key} = {}\n", value(&mut rng, 0)));
        }
        built += usize::from(check_text(Path::new("random.toml"), doc).is_ok());
    }
    // The generator reaches past the reader into building and structural analysis.
    assert!(built >= 10, "{built} random models built");
}

/// Runs with many samples (an event instant among them), one sample and none.
fn metric_runs() -> Vec<SimResult> {
    let run = |time: Vec<f64>, x: Vec<f64>| SimResult {
        variables: vec!["a.x".into(), "b".into()],
        columns: vec![x.clone(), x.iter().map(|v| -v).collect()],
        time,
        ..SimResult::default()
    };
    vec![
        run(
            vec![0.0, 0.5, 1.0, 1.0, 2.0],
            vec![0.0, 1.0, 1.0, -3.0, f64::NAN],
        ),
        run(vec![1.0], vec![2.0]),
        run(Vec::new(), Vec::new()),
    ]
}

/// A random metric in the grammar: numbers, variables, calls, operators, signs.
fn metric(rng: &mut Rng, depth: usize) -> String {
    const ONE: [&str; 11] = [
        "max", "min", "abs", "der", "argmax", "argmin", "initial", "final", "mean", "integral",
        "abs",
    ];
    const TWO: [&str; 3] = ["at", "time_above", "first_above"];
    const LEAVES: [&str; 8] = ["a.x", "b", "0", "1.5", "1e308", "-0", "nope.x", "2e-320"];
    match rng.below(if depth > 4 { 1 } else { 6 }) {
        0 => rng.pick(&LEAVES).to_string(),
        1 => format!("{}({})", rng.pick(&ONE), metric(rng, depth + 1)),
        2 => format!(
            "{}({}, {})",
            rng.pick(&TWO),
            metric(rng, depth + 1),
            metric(rng, depth + 1)
        ),
        3 => format!(
            "{} {} {}",
            metric(rng, depth + 1),
            rng.pick(&["+", "-", "*", "/", "^"]),
            metric(rng, depth + 1)
        ),
        4 => format!("-{}", metric(rng, depth + 1)),
        _ => format!("({})", metric(rng, depth + 1)),
    }
}

fn metric_never_panics(text: &str, runs: &[SimResult]) -> bool {
    match Metric::parse(text) {
        Ok(m) => {
            let _ = m.variables();
            for r in runs {
                let _ = m.evaluate(r);
            }
            true
        }
        Err(_) => false,
    }
}

#[test]
fn random_metrics_never_panic() {
    const TOKENS: [&str; 30] = [
        "max(",
        "min(",
        "abs(",
        "der(",
        "at(",
        "time_above(",
        "first_above(",
        "argmin(",
        "mean(",
        "integral(",
        "final(",
        "initial(",
        "maxx(",
        ")",
        ",",
        "a.x",
        "b",
        "c.",
        "1",
        "-",
        "+",
        "*",
        "/",
        "^",
        "(",
        " ",
        "1e308",
        ".5e",
        "é",
        "\u{0}",
    ];
    let runs = metric_runs();
    let mut rng = Rng(0x5EED);
    let mut parsed = 0;
    for _ in 0..20_000 {
        let text: String = (0..rng.below(24)).map(|_| *rng.pick(&TOKENS)).collect();
        parsed += usize::from(metric_never_panics(&text, &runs));
    }
    for _ in 0..5000 {
        let mut text = metric(&mut rng, 0);
        if rng.below(3) == 0 {
            let at = rng.below(text.len() + 1);
            if text.is_char_boundary(at) {
                let piece = *rng.pick(&TOKENS);
                text.insert_str(at, piece);
            }
        }
        parsed += usize::from(metric_never_panics(&text, &runs));
    }
    for _ in 0..2000 {
        let len = rng.below(60);
        let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
        metric_never_panics(&String::from_utf8_lossy(&bytes), &runs);
    }
    // Long and deep expressions: an error, not a stack overflow.
    for piece in ["1+", "1-", "1*", "1/", "2^", "-", "(", "abs(", "max(a.x)+"] {
        let text = format!("{}a.x", piece.repeat(200_000));
        assert!(!metric_never_panics(&text, &runs), "{piece}… parsed");
    }
    assert!(parsed > 3000, "{parsed} random metrics parsed");
}
