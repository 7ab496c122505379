//! The output directory, written all at once: a command writes its files into a fresh
//! directory beside `--out` and moves them into place only when every one is written, so
//! that a command that fails leaves `--out` as it was.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use clutchwork_models::plot::Figure;

use super::CliError;

fn write_error(path: &Path, e: impl ToString) -> CliError {
    CliError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Checks, before a run, that `dir` can take the outputs: a directory, or nothing yet.
pub(crate) fn check_dir(dir: &Path) -> Result<(), CliError> {
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => Err(write_error(dir, "it exists and is not a directory")),
        _ => Ok(()),
    }
}

/// The files of a command, written into a temporary directory until [`Staged::commit`]
/// moves them into the output directory. Dropped without a commit, it removes what it
/// wrote (and the parents of the output directory it created).
pub(crate) struct Staged {
    /// The output directory.
    target: PathBuf,
    /// The temporary directory beside it.
    temp: PathBuf,
    /// The names of the files written.
    names: Vec<String>,
    /// The missing parents of the output directory that were created, outermost first.
    created: Vec<PathBuf>,
}

impl Staged {
    /// A temporary directory beside `target`: `.NAME.partial-PID` in its parent (created
    /// if missing).
    pub(crate) fn new(target: &Path) -> Result<Staged, CliError> {
        check_dir(target)?;
        // `--out .` is the current directory, whose parent is found by its full path.
        let full = std::fs::canonicalize(target).unwrap_or_else(|_| target.to_path_buf());
        let (Some(parent), Some(name)) = (full.parent(), full.file_name()) else {
            return Err(write_error(
                target,
                "give a directory with a parent to write beside",
            ));
        };
        let parent = if parent.as_os_str().is_empty() {
            Path::new(".")
        } else {
            parent
        };
        let mut staged = Staged {
            target: target.to_path_buf(),
            temp: parent.join(format!(
                ".{}.partial-{}",
                name.to_string_lossy(),
                std::process::id()
            )),
            names: Vec::new(),
            created: Vec::new(),
        };
        let missing: Vec<&Path> = parent
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .collect();
        for dir in missing.into_iter().rev() {
            std::fs::create_dir(dir).map_err(|e| write_error(dir, e))?;
            staged.created.push(dir.to_path_buf());
        }
        let _ = std::fs::remove_dir_all(&staged.temp);
        std::fs::create_dir(&staged.temp).map_err(|e| write_error(&staged.temp, e))?;
        Ok(staged)
    }

    /// A file `name` to write, streamed (the results of a long run need not be held twice).
    pub(crate) fn create(&mut self, name: &str) -> Result<Output, CliError> {
        let path = self.temp.join(name);
        let file = File::create(&path).map_err(|e| write_error(&path, e))?;
        self.names.push(name.to_string());
        Ok(Output {
            writer: BufWriter::new(file),
            path,
        })
    }

    /// Writes the file `name`.
    pub(crate) fn write(&mut self, name: &str, contents: &[u8]) -> Result<(), CliError> {
        let mut out = self.create(name)?;
        out.write_all(contents)?;
        out.finish()
    }

    /// Writes a figure (its CSV, SVG and PNG), returning the paths they will have in the
    /// output directory.
    pub(crate) fn figure(&mut self, figure: &Figure) -> Result<Vec<PathBuf>, CliError> {
        let paths = figure.write(&self.temp).map_err(|e| CliError::Write {
            path: e.path.into(),
            message: e.message,
        })?;
        let names: Vec<String> = paths
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect();
        let targets = names.iter().map(|n| self.target.join(n)).collect();
        self.names.extend(names);
        Ok(targets)
    }

    /// Moves every file into the output directory, returning their paths there: the whole
    /// directory at once if it does not exist yet, else file by file once none of them is
    /// in the way (a directory of the same name).
    pub(crate) fn commit(mut self) -> Result<Vec<PathBuf>, CliError> {
        let paths: Vec<PathBuf> = self.names.iter().map(|n| self.target.join(n)).collect();
        if std::fs::symlink_metadata(&self.target).is_err() {
            std::fs::rename(&self.temp, &self.target).map_err(|e| write_error(&self.target, e))?;
        } else {
            check_dir(&self.target)?;
            if let Some(p) = paths.iter().find(|p| p.is_dir()) {
                return Err(write_error(p, "a directory of that name is in the way"));
            }
            for (name, path) in self.names.iter().zip(&paths) {
                std::fs::rename(self.temp.join(name), path).map_err(|e| write_error(path, e))?;
            }
            let _ = std::fs::remove_dir(&self.temp);
        }
        self.created.clear();
        self.names.clear();
        Ok(paths)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.temp);
        for dir in self.created.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// A file being written into a [`Staged`] directory.
pub(crate) struct Output {
    writer: BufWriter<File>,
    path: PathBuf,
}

impl Output {
    /// Writes `bytes`.
    pub(crate) fn write_all(&mut self, bytes: &[u8]) -> Result<(), CliError> {
        self.writer
            .write_all(bytes)
            .map_err(|e| write_error(&self.path, e))
    }

    /// The writer, for what writes itself (`SimResult::write_csv`); its errors are
    /// [`Output::error`]'s to report.
    pub(crate) fn writer(&mut self) -> &mut BufWriter<File> {
        &mut self.writer
    }

    /// An error of writing this file.
    pub(crate) fn error(&self, e: impl ToString) -> CliError {
        write_error(&self.path, e)
    }

    /// Flushes the file to disk.
    pub(crate) fn finish(mut self) -> Result<(), CliError> {
        self.writer
            .flush()
            .and_then(|()| self.writer.get_ref().sync_all())
            .map_err(|e| write_error(&self.path, e))
    }
}
