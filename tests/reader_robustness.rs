//! Random bytes, random edits of good files (and of the files they include, on disk) and
//! random model documents never make the reader panic, hang or allocate without bound:
//! each is a model or an error that names its file, line and column, found with a bounded
//! amount of work. (The cargo-fuzz target
//! in `fuzz/` explores the same entry point without bounds.) Nor do random metric
//! expressions of `sweep`, parsed and evaluated, whose values are finite or errors.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use clutchwork::file::library::library;
use clutchwork::file::node::Origin;
use clutchwork::file::read::MAX_PARTS;
use clutchwork::file::{check_text, Diagnostic};
use clutchwork::metric::Metric;
use clutchwork::solvers::SimResult;

/// The largest single allocation the tests ask for. Reading `/dev/zero`, or any file
/// without a bound, asks for ever larger buffers: refused above [`REFUSED`] (so the test
/// aborts at once instead of taking the machine's memory), and recorded for the assertion.
struct Largest;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

/// Refused outright: 1 GiB.
const REFUSED: usize = 1 << 30;

// SAFETY: the system allocator's, after the bookkeeping; a refusal is a null pointer, as
// the contract allows.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        if layout.size() > REFUSED {
            return std::ptr::null_mut();
        }
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        if layout.size() > REFUSED {
            return std::ptr::null_mut();
        }
        System.alloc_zeroed(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        if new_size > REFUSED {
            return std::ptr::null_mut();
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: Largest = Largest;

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
        if let Err(e) = check_text(Path::new(name), text.to_string()) {
            assert_placed(&e, text);
        }
    }
}

/// An error of a model file names the file, and the line and column at fault.
fn assert_placed(e: &Diagnostic, text: &str) {
    assert!(
        matches!(e.origin, Some(Origin::File(_))) && e.position.is_some(),
        "an error without its place: {}\nof:\n{text}",
        e.report()
    );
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
            match check_text(Path::new(name), text.clone()) {
                Ok(_) => built += 1,
                Err(e) => assert_placed(&e, &text),
            }
        }
    }
    assert!(built > 50, "{built} edited files still built");
}

/// The good files that include others, and those they include: mutated on disk, then read
/// from each of the first three.
const INCLUDING: [&str; 4] = [
    "nested.toml",
    "two_axles.toml",
    "lockup.toml",
    "lockup.json",
];

/// What a careless or hostile edit puts into a model file: includes of what is not a model
/// file (devices, a directory, itself, a file that includes it, many copies), extreme
/// numbers, limits and runs out of range, control characters and tabs.
const HOSTILE: [&str; 24] = [
    "\n[include.zero]\nfile = \"/dev/zero\"\n",
    "\n[include.null]\nfile = \"/dev/null\"\n",
    "\n[include.here]\nfile = \".\"\n",
    "\n[include.again]\nfile = \"nested.toml\"\n",
    "\n[include.twin]\nfile = \"two_axles.toml\"\n",
    "\n[include.copy]\nfile = \"lockup.toml\"\n",
    "\nmax_values = 1e300\n",
    "\nstop = 1e300\n",
    "\ninterval = 5e-324\n",
    "\nmax_step = 1e-300\n",
    "\nmax_steps = 1e300\n",
    "\nmax_events = 0\n",
    "\nthreads = 1e9\n",
    "\nzeno_window = -1\n",
    "1e308",
    "-5e-324",
    "9223372036854775807",
    "1e400",
    "\"\\u001b[2J\"",
    "\t",
    "\r\n",
    "\u{202e}",
    "\"1e12 Hz\"",
    "\n[components.wave]\ntype = \"Sine\"\nfrequency = 1e12\n",
];

/// `text` with a random edit: a piece of [`HOSTILE`] inserted, a `file = "…"` of an include
/// pointed elsewhere, or a few bytes replaced.
fn hostile_edit(rng: &mut Rng, text: &str) -> String {
    let mut text = text.to_string();
    let mut at = rng.below(text.len() + 1);
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    match rng.below(3) {
        0 => {
            let piece = *rng.pick(&HOSTILE);
            text.insert_str(at, piece)
        }
        1 => {
            let targets = [
                "/dev/zero",
                "/dev/urandom",
                ".",
                "",
                "nested.toml",
                "two_axles.toml",
                "missing.toml",
            ];
            let target = rng.pick(&targets);
            text = text.replacen(
                "file = \"lockup.toml\"",
                &format!("file = \"{target}\""),
                1 + rng.below(2),
            );
            text = text.replacen(
                "file = \"two_axles.toml\"",
                &format!("file = \"{target}\""),
                1,
            );
        }
        _ => {
            let mut end = (at + rng.below(8)).min(text.len());
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            let piece = *rng.pick(&HOSTILE);
            text.replace_range(at..end, piece);
        }
    }
    text
}

#[test]
fn hostile_edits_of_good_files_and_their_includes_stay_bounded() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("reader_robustness");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let originals: Vec<String> = INCLUDING
        .iter()
        .map(|f| std::fs::read_to_string(Path::new("tests/data/good").join(f)).unwrap())
        .collect();
    let mut rng = Rng(0xB0_0B5);
    let (mut checks, mut built) = (0, 0);
    for _ in 0..400 {
        let mut texts = originals.clone();
        for _ in 0..1 + rng.below(2) {
            let k = rng.below(texts.len());
            texts[k] = hostile_edit(&mut rng, &texts[k]);
        }
        for (name, text) in INCLUDING.iter().zip(&texts) {
            std::fs::write(dir.join(name), text).unwrap();
        }
        for (name, text) in INCLUDING.iter().zip(&texts).take(3) {
            checks += 1;
            match check_text(&dir.join(name), text.clone()) {
                Ok(_) => built += 1,
                Err(e) => assert_placed(&e, text),
            }
        }
    }
    // The edits reach past the reader into building (an edit that leaves a file valid
    // still reads it with every include), and no allocation approached the 8 MiB of text
    // a model and its includes may total, let alone /dev/zero's endless bytes.
    assert!(
        built * 5 > checks,
        "{built} of {checks} edited models built"
    );
    let largest = LARGEST.load(Ordering::Relaxed);
    assert!(largest < 64 << 20, "an allocation of {largest} bytes");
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
        "flange_a", "flange_b", "flange", "p", "n", "y", "u", "u1", "u2", "v", "engaged",
        "support", "w", "tau",
    ];
    let mut rng = Rng(7);
    let mut built = 0;
    // Enough models that some build among the library's 61 types, most of which need a
    // connection a random wiring seldom makes.
    for _ in 0..6000 {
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
        match check_text(Path::new("random.toml"), doc.clone()) {
            Ok(_) => built += 1,
            Err(e) => assert_placed(&e, &doc),
        }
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

/// A random metric in the grammar that reduces to a number (unless `nope.x` or a mix of
/// `der` levels makes it ill-formed): numbers, variables, calls, operators, signs.
fn metric(rng: &mut Rng, depth: usize) -> String {
    const REDUCE: [&str; 9] = [
        "max", "min", "argmax", "argmin", "initial", "final", "mean", "integral", "max",
    ];
    const TWO: [&str; 3] = ["at", "time_above", "first_above"];
    const NUMBERS: [&str; 6] = ["0", "1.5", "1e308", "-0", "2e-320", "0.75"];
    match rng.below(if depth > 4 { 1 } else { 6 }) {
        0 => rng.pick(&NUMBERS).to_string(),
        1 => format!("{}({})", rng.pick(&REDUCE), series(rng, depth + 1)),
        2 => format!(
            "{}({}, {})",
            rng.pick(&TWO),
            series(rng, depth + 1),
            metric(rng, depth + 1)
        ),
        3 => format!(
            "{} {} {}",
            metric(rng, depth + 1),
            rng.pick(&["+", "-", "*", "/", "^"]),
            metric(rng, depth + 1)
        ),
        4 => format!("-{}", metric(rng, depth + 1)),
        _ => format!("abs({})", metric(rng, depth + 1)),
    }
}

/// A random series: variables, and series and numbers combined.
fn series(rng: &mut Rng, depth: usize) -> String {
    const VARIABLES: [&str; 4] = ["a.x", "b", "a.x", "nope.x"];
    match rng.below(if depth > 4 { 1 } else { 5 }) {
        0 => rng.pick(&VARIABLES).to_string(),
        1 => format!(
            "{}({})",
            rng.pick(&["abs", "der", "abs"]),
            series(rng, depth + 1)
        ),
        2 => format!(
            "{} {} {}",
            series(rng, depth + 1),
            rng.pick(&["+", "-", "*", "/", "^"]),
            metric(rng, depth + 1)
        ),
        3 => format!("{} / {}", metric(rng, depth + 1), series(rng, depth + 1)),
        _ => format!("-({})", series(rng, depth + 1)),
    }
}

/// Parses and evaluates `text` on each run: a metric's value is a finite number or an
/// error, never inf or NaN. Whether it parsed.
fn metric_never_panics(text: &str, runs: &[SimResult]) -> bool {
    match Metric::parse(text) {
        Ok(m) => {
            let _ = m.variables();
            for r in runs {
                if let Ok(x) = m.evaluate(r) {
                    assert!(x.is_finite(), "{text}: {x}");
                }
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
    // Evaluated, not only parsed: the generator reaches the runs.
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
    assert!(parsed > 2500, "{parsed} random metrics parsed");
}

#[test]
fn a_file_of_too_many_components_is_refused_before_any_is_read() {
    let text: String = std::iter::once("[components]\n".to_string())
        .chain((0..=MAX_PARTS).map(|k| format!("m{k} = {{ type = \"Inertia\" }}\n")))
        .collect();
    let e = check_text(Path::new("many.toml"), text).err().unwrap();
    assert_eq!(
        e.to_string(),
        format!(
            "many.toml:{}:1: the model expands to more than {MAX_PARTS} components and includes, \
             the limit (each included file's parts counted every time it is included): many.toml",
            MAX_PARTS + 2
        )
    );
}
