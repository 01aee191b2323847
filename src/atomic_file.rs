//! Output files written atomically: the bytes go to a temporary file beside the target, are
//! flushed to disk (fsync), and the temporary file is renamed onto the target, so that no
//! half-written file is ever left under the final name.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use thiserror::Error;

/// A file that could not be written; the temporary file is removed. The message names the
/// target (the path the caller asked for), never the temporary file.
#[derive(Debug, Error)]
pub enum WriteError {
    /// The temporary file could not be created.
    #[error("{}: cannot create file", target.display())]
    Create {
        /// The temporary file.
        temp: PathBuf,
        /// The target file.
        target: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// Writing or flushing the temporary file failed.
    #[error("{}: cannot write file", target.display())]
    Write {
        /// The temporary file.
        temp: PathBuf,
        /// The target file.
        target: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The finished temporary file could not be renamed onto the target.
    #[error("{}: cannot move the finished file into place", target.display())]
    Rename {
        /// The target file.
        target: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
}

impl WriteError {
    /// The target file.
    pub fn target(&self) -> &Path {
        match self {
            WriteError::Create { target, .. }
            | WriteError::Write { target, .. }
            | WriteError::Rename { target, .. } => target,
        }
    }

    /// The operating system's error.
    pub fn io_error(&self) -> &std::io::Error {
        match self {
            WriteError::Create { source, .. }
            | WriteError::Write { source, .. }
            | WriteError::Rename { source, .. } => source,
        }
    }
}

static TEMP_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A temporary path beside `path`, unique in this process: `.NAME.PID-N.tmp`, so that an
/// error about it names the target file.
pub fn temp_path_for(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new(""));
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{name}.{}-{n}.tmp", std::process::id()))
}

/// Moves a finished temporary file onto `path`, removing it on failure.
fn commit_temp(tmp: &Path, path: &Path) -> Result<(), WriteError> {
    std::fs::rename(tmp, path).map_err(|source| {
        let _ = std::fs::remove_file(tmp);
        WriteError::Rename {
            target: path.to_path_buf(),
            source,
        }
    })
}

/// Writes `bytes` to `path` atomically (module docs).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let tmp = temp_path_for(path);
    let mut f = std::fs::File::create(&tmp).map_err(|source| WriteError::Create {
        temp: tmp.clone(),
        target: path.to_path_buf(),
        source,
    })?;
    if let Err(source) = f.write_all(bytes).and_then(|_| f.sync_all()) {
        drop(f);
        let _ = std::fs::remove_file(&tmp);
        return Err(WriteError::Write {
            temp: tmp,
            target: path.to_path_buf(),
            source,
        });
    }
    drop(f);
    commit_temp(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_bytes_and_leaves_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("rrs3-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.csv");
        write_atomic(&path, b"a,b\n1,2\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        let missing = dir.join("no-such-dir").join("x.csv");
        let e = write_atomic(&missing, b"x").unwrap_err();
        assert!(matches!(e, WriteError::Create { .. }), "{e}");
        assert_eq!(e.target(), missing.as_path());
        assert!(
            e.to_string()
                .starts_with(&format!("{}:", missing.display())),
            "{e}"
        );
        assert!(!e.to_string().contains(".x.csv."), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
