//! Input files read with a size limit: only regular files are read (a device, a FIFO or a
//! directory is refused before any byte is read), and a file larger than the limit of its
//! kind is refused with its size and the limit, so that no input can make a reader run
//! without end or exhaust memory.
//!
//! | input | limit | holds comfortably |
//! |---|---|---|
//! | model file (TOML) | [`MODEL_LIMIT`] = 1 MiB | a model is about 1 kB |
//! | design file (TOML) | [`DESIGN_LIMIT`] = 1 MiB | a design is about 2 kB |
//! | MuJoCo cross-check summary (JSON) | [`MUJOCO_LIMIT`] = 1 MiB | a summary is about 5 kB |
//! | trajectory file (TOML) | [`TRAJECTORY_LIMIT`] = 256 MiB | 10⁶ waypoints ≈ 60 MB |
//! | states or torque table (CSV) | [`TABLE_LIMIT`] = 2 GiB | 10⁷ rows ≈ 1 GB |

use std::io::Read;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Largest model file read (bytes).
pub const MODEL_LIMIT: u64 = 1 << 20;
/// Largest design file read (bytes).
pub const DESIGN_LIMIT: u64 = 1 << 20;
/// Largest MuJoCo cross-check summary read (bytes).
pub const MUJOCO_LIMIT: u64 = 1 << 20;
/// Largest trajectory file read (bytes).
pub const TRAJECTORY_LIMIT: u64 = 256 << 20;
/// Largest states file or torque table read (bytes).
pub const TABLE_LIMIT: u64 = 2 << 30;

/// An input file that is not read.
#[derive(Debug, Error)]
pub enum InputError {
    /// The file cannot be opened or read.
    #[error("{}: cannot read {what}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the file was meant to be ("model file", ...).
        what: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The path names a directory, a device, a FIFO or a socket.
    #[error("{}: {what} is a {kind}, not a regular file", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What the file was meant to be.
        what: &'static str,
        /// "directory", "FIFO", "device" ...
        kind: &'static str,
    },
    /// The file is larger than the limit of its kind.
    #[error("{}: {what} of {size} bytes is larger than the limit of {limit} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What the file was meant to be.
        what: &'static str,
        /// Its size (bytes; at least limit + 1 when it grew while read).
        size: u64,
        /// The limit (bytes).
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{}: {what} is not UTF-8 text (byte {offset})", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// What the file was meant to be.
        what: &'static str,
        /// Offset of the first invalid byte.
        offset: usize,
    },
}

impl InputError {
    /// Why the file is not read, without the file's name (for errors that name it).
    pub fn reason(&self) -> String {
        match self {
            InputError::Io { source, .. } => source.to_string(),
            InputError::NotRegular { kind, .. } => format!("it is a {kind}, not a regular file"),
            InputError::TooLarge { size, limit, .. } => {
                format!("{size} bytes is larger than the limit of {limit} bytes")
            }
            InputError::NotText { offset, .. } => format!("not UTF-8 text (byte {offset})"),
        }
    }
}

/// The kind of a file that is not regular, for messages.
pub fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "directory";
    }
    if t.is_symlink() {
        return "symbolic link";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO";
        }
        if t.is_socket() {
            return "socket";
        }
        if t.is_block_device() || t.is_char_device() {
            return "device";
        }
    }
    if t.is_file() {
        "regular file"
    } else {
        "special file"
    }
}

/// Opens `path` for reading if it is a regular file of at most `limit` bytes; returns the
/// file and its size. A FIFO is refused without opening it (opening one would block).
pub fn open_limited(
    path: &Path,
    limit: u64,
    what: &'static str,
) -> Result<(std::fs::File, u64), InputError> {
    let io = |source| InputError::Io {
        path: path.to_path_buf(),
        what,
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(InputError::NotRegular {
            path: path.to_path_buf(),
            what,
            kind: file_kind(&meta),
        });
    }
    if meta.len() > limit {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            what,
            size: meta.len(),
            limit,
        });
    }
    let file = std::fs::File::open(path).map_err(io)?;
    Ok((file, meta.len()))
}

/// Reads a regular file of at most `limit` bytes as UTF-8 text (module docs). A file that
/// grows past the limit while it is read is refused too.
pub fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, InputError> {
    let (file, size) = open_limited(path, limit, what)?;
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| InputError::Io {
            path: path.to_path_buf(),
            what,
            source,
        })?;
    if bytes.len() as u64 > limit {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            what,
            size: bytes.len() as u64,
            limit,
        });
    }
    String::from_utf8(bytes).map_err(|e| InputError::NotText {
        path: path.to_path_buf(),
        what,
        offset: e.utf8_error().valid_up_to(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_directories_devices_and_large_files() {
        let dir = std::env::temp_dir().join(format!("rrs3-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = read_text(&dir, 10, "model file").unwrap_err();
        assert!(
            matches!(
                e,
                InputError::NotRegular {
                    kind: "directory",
                    ..
                }
            ),
            "{e}"
        );
        #[cfg(unix)]
        {
            let e = read_text(Path::new("/dev/zero"), 10, "model file").unwrap_err();
            assert!(
                matches!(e, InputError::NotRegular { kind: "device", .. }),
                "{e}"
            );
        }
        let f = dir.join("big.toml");
        std::fs::write(&f, "x".repeat(11)).unwrap();
        let e = read_text(&f, 10, "model file").unwrap_err();
        assert!(
            matches!(
                e,
                InputError::TooLarge {
                    size: 11,
                    limit: 10,
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(read_text(&f, 11, "model file").unwrap().len(), 11);
        std::fs::write(&f, [b'a', 0xff]).unwrap();
        let e = read_text(&f, 10, "model file").unwrap_err();
        assert!(matches!(e, InputError::NotText { offset: 1, .. }), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
