//! Reading the text of a model file, bounded: only a regular file is opened (never a FIFO,
//! which would block, nor a device such as `/dev/zero`, which never ends), and no more than
//! the bytes a caller allows are read, whatever size the file claims.

use std::fmt;
use std::fs::{File, FileType};
use std::io::Read;
use std::path::Path;

/// The most text a model file and everything it includes may total, each included file
/// counted every time it is included: 8 MiB.
pub const MAX_TEXT_BYTES: u64 = 8 << 20;

/// Why a file's text was not read.
#[derive(Debug)]
pub enum TextError {
    /// The file could not be inspected, opened or read.
    Io(std::io::Error),
    /// It is not a regular file: what it is instead ("a directory", "a FIFO").
    NotRegular(&'static str),
    /// It holds more than the bytes allowed.
    TooLarge,
    /// It is not UTF-8: the line and column of the first byte that is not.
    NotUtf8 { line: usize, column: usize },
}

impl fmt::Display for TextError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TextError::Io(e) => write!(f, "{e}"),
            TextError::NotRegular(what) => {
                write!(f, "it is {what}, not a regular file (only files are read)")
            }
            TextError::TooLarge => write!(f, "it is larger than the limit"),
            TextError::NotUtf8 { line, column } => write!(
                f,
                "it is not UTF-8 text (the first byte that is not is at line {line}, column {column})"
            ),
        }
    }
}

/// What a file that is not a regular file is, for messages.
fn kind(file_type: FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if file_type.is_char_device() {
            return "a character device";
        }
        if file_type.is_block_device() {
            return "a block device";
        }
        if file_type.is_socket() {
            return "a socket";
        }
    }
    if file_type.is_dir() {
        "a directory"
    } else {
        "not a file"
    }
}

/// The text of the regular file `path` (symbolic links followed), if it holds at most
/// `limit` bytes of UTF-8.
pub fn read_text(path: &Path, limit: u64) -> Result<String, TextError> {
    // Inspected before opening: opening a FIFO blocks until something writes to it.
    let metadata = std::fs::metadata(path).map_err(TextError::Io)?;
    if !metadata.is_file() {
        return Err(TextError::NotRegular(kind(metadata.file_type())));
    }
    if metadata.len() > limit {
        return Err(TextError::TooLarge);
    }
    let file = File::open(path).map_err(TextError::Io)?;
    // And again once open, in case the path was replaced in between.
    let opened = file.metadata().map_err(TextError::Io)?;
    if !opened.is_file() {
        return Err(TextError::NotRegular(kind(opened.file_type())));
    }
    // A file may hold more than its size says (`/proc`): read one byte past the limit.
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(TextError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(TextError::TooLarge);
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        // The prefix is valid UTF-8 by construction.
        let before = std::str::from_utf8(valid).unwrap_or_default();
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        TextError::NotUtf8 {
            line: before.matches('\n').count() + 1,
            column: before[line_start..].chars().count() + 1,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str, contents: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("clutchwork-source-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, contents).unwrap();
        path
    }

    #[test]
    fn only_regular_files_within_the_limit_are_read() {
        let ok = scratch("ok.toml", b"a = 1\n");
        assert_eq!(read_text(&ok, 6).unwrap(), "a = 1\n");
        assert!(matches!(read_text(&ok, 5), Err(TextError::TooLarge)));
        let dir = ok.parent().unwrap();
        assert!(matches!(
            read_text(dir, MAX_TEXT_BYTES),
            Err(TextError::NotRegular("a directory"))
        ));
        #[cfg(unix)]
        assert!(matches!(
            read_text(Path::new("/dev/zero"), MAX_TEXT_BYTES),
            Err(TextError::NotRegular("a character device"))
        ));
        let latin1 = scratch("latin1.toml", b"a = 1\nb = \"caf\xe9\"\n");
        assert_eq!(
            read_text(&latin1, MAX_TEXT_BYTES).unwrap_err().to_string(),
            "it is not UTF-8 text (the first byte that is not is at line 2, column 9)"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}
