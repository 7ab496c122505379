//! Any input to the model-file reader gives a model or an error, never a panic: the text
//! is read as TOML and as JSON, built, and its initial mode compiled.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for name in ["fuzz.toml", "fuzz.json"] {
        let _ = clutchwork::file::check_text(Path::new(name), text.to_string());
    }
});
