//! Writing an FMU: the model built and checked, its description, the library and the model
//! files zipped.

use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::ZipWriter;

use super::describe::{model_description, About};
use super::inputs::build_with_inputs;
use super::{model_identifier, ExportOptions, Layout, Manifest, MANIFEST};
use crate::file::read::{load, Document, ItemKind};
use crate::file::{compile_initial, Diagnostic, Override};
use crate::solvers::OutputGrid;

/// The library's file name, as cargo builds it.
pub const LIBRARY: &str = "libclutchwork_fmi.so";

/// Exports the model file `file` to the FMU `out`: builds it (every error the command line
/// would give, with its place), describes its variables, and writes the archive. Nothing is
/// written if any of it fails. Returns the layout it describes and the model's warnings.
pub fn export(
    file: &Path,
    out: &Path,
    opts: &ExportOptions,
) -> Result<(Layout, Vec<Diagnostic>), Diagnostic> {
    let overrides = (opts.set.iter())
        .map(|s| Override::from_argument(s))
        .collect::<Result<Vec<_>, _>>()?;
    let loaded = load(file, overrides)?;
    let (built, inputs) = build_with_inputs(&loaded)?;
    compile_initial(&built, file)?;
    let layout = Layout::of(&built, &inputs);
    let token = layout.token();
    let top = &loaded.document;
    let identifier = model_identifier(&top.name);
    let library = find_library(opts.library.as_deref())?;
    let library_bytes = fs::read(&library).map_err(|e| {
        Diagnostic::plain(format!(
            "cannot read the FMU library '{}': {e}",
            library.display()
        ))
    })?;
    let mut files = BTreeMap::new();
    let base = top.path.parent().unwrap_or(Path::new(""));
    model_files(top, base, &mut files)?;
    let model = format!("model/{}", relative(&top.path, base)?);
    let manifest = Manifest {
        clutchwork: env!("CARGO_PKG_VERSION").into(),
        fmi: opts.fmi,
        token: token.clone(),
        model,
        set: opts.set.clone(),
    };
    let o = &built.options;
    let about = About {
        model_name: &top.name,
        model_identifier: &identifier,
        token: &token,
        start: o.start,
        stop: o.stop,
        tolerance: o.rtol,
        step: match o.output {
            OutputGrid::Interval(dt) => Some(dt),
            _ => None,
        },
    };
    let description = model_description(&layout, &about, opts.fmi);
    let binary = format!("binaries/{}/{identifier}.so", opts.fmi.platform_directory());
    let mut entries: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".into(), description.into_bytes()),
        (binary, library_bytes),
        (
            format!("resources/{MANIFEST}"),
            serde_json::to_vec_pretty(&manifest).expect("a manifest serialises"),
        ),
    ];
    entries.extend(
        files
            .into_iter()
            .map(|(k, v)| (format!("resources/model/{k}"), v)),
    );
    write_zip(out, &entries)?;
    Ok((layout, built.warnings))
}

/// The library to package: the one given, else `$CLUTCHWORK_FMI_LIBRARY`, else
/// `libclutchwork_fmi.so` beside the running program (or the directory above it, where
/// cargo puts libraries for the tests in `deps/`).
fn find_library(given: Option<&Path>) -> Result<PathBuf, Diagnostic> {
    if let Some(p) = given {
        return Ok(p.to_path_buf());
    }
    if let Some(p) = std::env::var_os("CLUTCHWORK_FMI_LIBRARY") {
        return Ok(PathBuf::from(p));
    }
    let exe = std::env::current_exe().ok();
    let dirs = exe
        .iter()
        .filter_map(|e| e.parent())
        .flat_map(|d| [Some(d), d.parent()]);
    for dir in dirs.flatten() {
        let candidate = dir.join(LIBRARY);
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    Err(Diagnostic::plain(format!(
        "the FMU library {LIBRARY} was not found beside this program: build it with \
         `cargo build --release -p clutchwork-fmi` and give it with --library \
         target/release/{LIBRARY} (or CLUTCHWORK_FMI_LIBRARY)"
    )))
}

/// The texts of `doc` and every file it includes, by their paths relative to `base`.
fn model_files(
    doc: &Document,
    base: &Path,
    files: &mut BTreeMap<String, Vec<u8>>,
) -> Result<(), Diagnostic> {
    let name = relative(&doc.path, base)?;
    if let std::collections::btree_map::Entry::Vacant(slot) = files.entry(name) {
        let text = fs::read(&doc.path)
            .map_err(|e| Diagnostic::file(&doc.path, format!("cannot read the model file: {e}")))?;
        slot.insert(text);
    }
    for item in &doc.items {
        if let ItemKind::Include(inner) = &item.kind {
            model_files(inner, base, files)?;
        }
    }
    Ok(())
}

/// `path` relative to `base`, with `/` between its parts; an error if it lies elsewhere.
fn relative(path: &Path, base: &Path) -> Result<String, Diagnostic> {
    let canonical = |p: &Path| fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (path_c, base_c) = (
        canonical(path),
        canonical(if base.as_os_str().is_empty() {
            Path::new(".")
        } else {
            base
        }),
    );
    let rel = path_c.strip_prefix(&base_c).map_err(|_| {
        Diagnostic::file(
            path,
            format!(
                "an FMU holds the model file and the files it includes under its directory \
                 ('{}'); move this included file there",
                base_c.display()
            ),
        )
    })?;
    Ok((rel.components())
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/"))
}

/// Writes the archive to a file beside `out` and renames it into place.
fn write_zip(out: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), Diagnostic> {
    let fail = |e: &dyn std::fmt::Display| {
        Diagnostic::plain(format!("cannot write the FMU '{}': {e}", out.display()))
    };
    let partial = out.with_extension("fmu.partial");
    let result = (|| -> Result<(), Box<dyn std::error::Error>> {
        let mut zip = ZipWriter::new(fs::File::create(&partial)?);
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(0o644);
        for (name, bytes) in entries {
            zip.start_file(name.as_str(), options)?;
            zip.write_all(bytes)?;
        }
        zip.finish()?.sync_all()?;
        fs::rename(&partial, out)?;
        Ok(())
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&partial);
        fail(&e)
    })
}
