//! The corpus of malformed, ill-posed and hostile model files in `tests/data/bad`: each
//! gives a clear message naming the file, line and column (snapshot), a non-zero exit
//! status from the binary, no panic and nothing raw on the terminal.

use std::path::{Path, PathBuf};
use std::process::Command;

use clutchwork::cli::{run, Terminal};

/// The files of the corpus (`tests/data/bad/parts` holds what they include).
fn corpus() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("tests/data/bad")
        .expect("the corpus directory")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// What `clutchwork check FILE` reports for `file`.
fn check(file: &Path) -> String {
    let args = ["check".to_string(), file.display().to_string()];
    let mut out = Vec::new();
    match run(&args, &mut out, Terminal { progress: false }) {
        Ok(()) => format!("(no error)\n{}", String::from_utf8_lossy(&out)),
        Err(e) => e.to_string(),
    }
}

/// Whether `message` starts with `tests/data/….toml:LINE:COLUMN: ` (the file at fault may be
/// one that the checked file includes).
fn has_position(message: &str) -> bool {
    let Some(rest) = message.strip_prefix("tests/data/bad/") else {
        return false;
    };
    let mut parts = rest.splitn(4, ':');
    let (file, line, column) = (parts.next(), parts.next(), parts.next());
    file.is_some_and(|f| f.ends_with(".toml") || f.ends_with(".json"))
        && line.is_some_and(|l| l.parse::<usize>().is_ok())
        && column.is_some_and(|c| c.parse::<usize>().is_ok())
}

#[test]
fn every_bad_file_has_its_message() {
    let files = corpus();
    assert!(files.len() >= 150, "the corpus has {} files", files.len());
    let mut report = String::new();
    for f in &files {
        let message = check(f);
        assert!(
            !message.starts_with("(no error)"),
            "{} was accepted",
            f.display()
        );
        assert!(
            has_position(&message),
            "the message starts with file:line:column: {message}"
        );
        report.push_str(&format!("── {}\n{message}\n\n", f.display()));
    }
    insta::assert_snapshot!("bad_files", report);
}

#[test]
fn the_binary_fails_cleanly_on_every_bad_file() {
    for f in corpus() {
        let out = Command::new(env!("CARGO_BIN_EXE_clutchwork"))
            .arg("check")
            .arg(&f)
            .output()
            .expect("the binary runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {stderr}", f.display());
        let message = stderr.strip_prefix("error: ").unwrap_or_default();
        assert!(has_position(message), "{}: {stderr}", f.display());
        assert!(!stderr.contains("panicked"), "{}: {stderr}", f.display());
        // Nothing that moves the cursor or recolours the terminal: only line breaks, and
        // the tabs of an excerpt that keep its carets aligned.
        assert!(
            !stderr
                .chars()
                .any(|c| c.is_control() && c != '\n' && c != '\t'),
            "{}: {stderr:?}",
            f.display()
        );
        assert!(out.stdout.is_empty(), "{} printed to stdout", f.display());
    }
}
