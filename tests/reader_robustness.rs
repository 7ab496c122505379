//! Random bytes, random edits of good files and random model documents never make the
//! reader panic: each is a model or an error. (The cargo-fuzz target in `fuzz/` explores
//! the same entry point without bounds.)

use std::path::Path;

use clutchwork::file::check_text;
use clutchwork::file::library::library;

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
