//! Output files written atomically: the bytes go to a temporary file beside the target, are
//! flushed to disk (fsync), and the temporary file is renamed onto the target, so that no
//! half-written file is ever left under the final name. Only a regular file is replaced (a
//! device, FIFO, symbolic link or directory named as the target is refused), and it keeps
//! its permissions.
//!
//! A run that writes a folder of files ([`OutputDir`]) writes them into a temporary folder
//! beside the target, adds a manifest ([`MANIFEST`]) listing them, and renames the folder
//! into place: the target is either the earlier result or the complete new one, never a mix.
//! An existing target folder is replaced only when it is empty or holds an rrs3 manifest
//! listing every file in it; anything else is refused, so that nothing rrs3 did not write
//! is ever deleted.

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
    /// The target exists and is not a regular file (or, for a folder, not a folder).
    #[error("{}: exists and is a {kind}; rrs3 replaces only {expected}", target.display())]
    NotReplaceable {
        /// The target.
        target: PathBuf,
        /// What it is ("FIFO", "device", "symbolic link", "directory", "regular file").
        kind: &'static str,
        /// What rrs3 would replace ("regular files", "folders it wrote").
        expected: &'static str,
    },
    /// The target folder holds files that no rrs3 manifest lists.
    #[error("{}: the folder holds {file:?}, which no rrs3 run wrote (no {MANIFEST} lists it); give an empty or new folder", target.display())]
    ForeignFolder {
        /// The target folder.
        target: PathBuf,
        /// A file in it that rrs3 did not write.
        file: String,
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
            | WriteError::Rename { target, .. }
            | WriteError::NotReplaceable { target, .. }
            | WriteError::ForeignFolder { target, .. } => target,
        }
    }

    /// The operating system's error, if one caused it.
    pub fn io_error(&self) -> Option<&std::io::Error> {
        match self {
            WriteError::Create { source, .. }
            | WriteError::Write { source, .. }
            | WriteError::Rename { source, .. } => Some(source),
            WriteError::NotReplaceable { .. } | WriteError::ForeignFolder { .. } => None,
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
    // Only a regular file is replaced, and it keeps its permissions.
    let permissions = match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_file() => Some(meta.permissions()),
        Ok(meta) => {
            return Err(WriteError::NotReplaceable {
                target: path.to_path_buf(),
                kind: crate::input_file::file_kind(&meta),
                expected: "regular files",
            })
        }
        Err(_) => None,
    };
    let tmp = temp_path_for(path);
    let mut f = std::fs::File::create(&tmp).map_err(|source| WriteError::Create {
        temp: tmp.clone(),
        target: path.to_path_buf(),
        source,
    })?;
    if let Some(p) = permissions {
        if let Err(source) = f.set_permissions(p) {
            drop(f);
            let _ = std::fs::remove_file(&tmp);
            return Err(WriteError::Write {
                temp: tmp,
                target: path.to_path_buf(),
                source,
            });
        }
    }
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

/// The manifest an rrs3 run writes last into its output folder: the first line names rrs3
/// and a complete run, the others list the files written.
pub const MANIFEST: &str = "rrs3-manifest.txt";

/// First line of a [`MANIFEST`].
const MANIFEST_HEADER: &str = "rrs3 output folder: complete run; files:";

/// An output folder written as a whole (module docs). Write the files into
/// [`OutputDir::path`], then [`OutputDir::commit`]; dropped without a commit, the temporary
/// folder is removed and the target is untouched.
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    temp: PathBuf,
    committed: bool,
}

/// The files an existing target folder may be replaced over: Ok(None) if it does not
/// exist, Ok(Some(names)) if it is empty or holds a manifest listing all it holds.
fn replaceable_folder(target: &Path) -> Result<Option<Vec<String>>, WriteError> {
    let meta = match std::fs::symlink_metadata(target) {
        Ok(m) => m,
        Err(_) => return Ok(None),
    };
    if !meta.file_type().is_dir() {
        return Err(WriteError::NotReplaceable {
            target: target.to_path_buf(),
            kind: crate::input_file::file_kind(&meta),
            expected: "folders (empty, or written by rrs3)",
        });
    }
    let io = |source| WriteError::Create {
        temp: target.to_path_buf(),
        target: target.to_path_buf(),
        source,
    };
    let mut present = Vec::new();
    for entry in std::fs::read_dir(target).map_err(io)? {
        present.push(
            entry
                .map_err(io)?
                .file_name()
                .to_string_lossy()
                .into_owned(),
        );
    }
    if present.is_empty() {
        return Ok(Some(present));
    }
    let listed: Vec<String> = match crate::input_file::read_text(
        &target.join(MANIFEST),
        crate::input_file::MODEL_LIMIT,
        "manifest",
    ) {
        Ok(text) if text.lines().next() == Some(MANIFEST_HEADER) => {
            text.lines().skip(1).map(str::to_string).collect()
        }
        _ => Vec::new(),
    };
    if let Some(file) = present
        .iter()
        .find(|f| f.as_str() != MANIFEST && !listed.contains(f))
    {
        return Err(WriteError::ForeignFolder {
            target: target.to_path_buf(),
            file: file.clone(),
        });
    }
    if !present.iter().any(|f| f == MANIFEST) {
        return Err(WriteError::ForeignFolder {
            target: target.to_path_buf(),
            file: present[0].clone(),
        });
    }
    Ok(Some(present))
}

/// Deletes the earlier result moved aside to `aside`: the entries `names` (each listed by
/// its manifest, so written by rrs3; a subfolder such as `workspace/` is removed with its
/// contents), then the folder itself. Anything not listed that appeared since the check is
/// kept, and so is the folder holding it.
fn remove_listed(aside: &Path, names: &[String]) {
    for name in names {
        let path = aside.join(name);
        match std::fs::symlink_metadata(&path) {
            Ok(meta) if meta.file_type().is_dir() => {
                let _ = std::fs::remove_dir_all(&path);
            }
            Ok(_) => {
                let _ = std::fs::remove_file(&path);
            }
            Err(_) => {}
        }
    }
    let _ = std::fs::remove_dir(aside);
}

impl OutputDir {
    /// Checks that `target` may be written (absent, empty, or an earlier rrs3 result) and
    /// creates the temporary folder beside it (and the target's parent folders if needed).
    pub fn begin(target: &Path) -> Result<OutputDir, WriteError> {
        replaceable_folder(target)?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let create = |source| WriteError::Create {
            temp: parent.clone(),
            target: target.to_path_buf(),
            source,
        };
        std::fs::create_dir_all(&parent).map_err(create)?;
        let name = target
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".to_string());
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp = parent.join(format!(".{name}.{}-{n}.tmp", std::process::id()));
        std::fs::create_dir(&temp).map_err(|source| WriteError::Create {
            temp: temp.clone(),
            target: target.to_path_buf(),
            source,
        })?;
        Ok(OutputDir {
            target: target.to_path_buf(),
            temp,
            committed: false,
        })
    }

    /// The temporary folder to write into.
    pub fn path(&self) -> &Path {
        &self.temp
    }

    /// The final folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// `path` (inside the temporary folder) as it will be named once committed.
    pub fn final_name(&self, path: &Path) -> PathBuf {
        match path.strip_prefix(&self.temp) {
            Ok(rel) => self.target.join(rel),
            Err(_) => path.to_path_buf(),
        }
    }

    /// Writes the manifest and moves the folder into place, replacing an earlier rrs3
    /// result (whose files, and only those, are then deleted).
    pub fn commit(mut self) -> Result<(), WriteError> {
        let mut names: Vec<String> = Vec::new();
        let io = |source| WriteError::Write {
            temp: self.temp.clone(),
            target: self.target.clone(),
            source,
        };
        for entry in std::fs::read_dir(&self.temp).map_err(io)? {
            names.push(
                entry
                    .map_err(io)?
                    .file_name()
                    .to_string_lossy()
                    .into_owned(),
            );
        }
        names.sort();
        let mut manifest = format!("{MANIFEST_HEADER}\n");
        for n in &names {
            manifest.push_str(n);
            manifest.push('\n');
        }
        write_atomic(&self.temp.join(MANIFEST), manifest.as_bytes())?;
        // Checked again: the folder may have changed since begin.
        let old = replaceable_folder(&self.target)?;
        let rename_err = |source| WriteError::Rename {
            target: self.target.clone(),
            source,
        };
        match old {
            None => std::fs::rename(&self.temp, &self.target).map_err(rename_err)?,
            Some(old_files) => {
                let aside = self.temp.with_extension("old");
                std::fs::rename(&self.target, &aside).map_err(rename_err)?;
                if let Err(source) = std::fs::rename(&self.temp, &self.target) {
                    let _ = std::fs::rename(&aside, &self.target);
                    return Err(rename_err(source));
                }
                remove_listed(&aside, &old_files);
            }
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            // The temporary folder holds only what this run wrote.
            let _ = std::fs::remove_dir_all(&self.temp);
        }
    }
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

    #[test]
    fn a_folder_is_the_old_result_or_the_whole_new_one() {
        let base = std::env::temp_dir().join(format!("rrs3-outdir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(&base).unwrap();
        let target = base.join("run");
        // A first run, committed.
        let out = OutputDir::begin(&target).unwrap();
        std::fs::write(out.path().join("a.csv"), "1").unwrap();
        std::fs::write(out.path().join("b.csv"), "2").unwrap();
        out.commit().unwrap();
        let names = |d: &Path| {
            let mut v: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names(&target), ["a.csv", "b.csv", MANIFEST]);
        // A second run that fails: the first result stays whole, no temporary folder left.
        let out = OutputDir::begin(&target).unwrap();
        std::fs::write(out.path().join("c.csv"), "3").unwrap();
        drop(out);
        assert_eq!(names(&target), ["a.csv", "b.csv", MANIFEST]);
        assert_eq!(names(&base), ["run"]);
        // A third run replaces the first whole: no old file beside the new ones.
        let out = OutputDir::begin(&target).unwrap();
        std::fs::write(out.path().join("c.csv"), "3").unwrap();
        out.commit().unwrap();
        assert_eq!(names(&target), ["c.csv", MANIFEST]);
        assert_eq!(names(&base), ["run"]);
        // A result with a subfolder is replaced whole: no old folder is left beside it.
        let out = OutputDir::begin(&target).unwrap();
        std::fs::create_dir_all(out.path().join("sub").join("deeper")).unwrap();
        std::fs::write(out.path().join("sub").join("deeper").join("d.csv"), "4").unwrap();
        out.commit().unwrap();
        assert_eq!(names(&target), [MANIFEST, "sub"]);
        for _ in 0..2 {
            let out = OutputDir::begin(&target).unwrap();
            std::fs::create_dir(out.path().join("sub")).unwrap();
            std::fs::write(out.path().join("sub").join("e.csv"), "5").unwrap();
            std::fs::write(out.path().join("c.csv"), "3").unwrap();
            out.commit().unwrap();
            assert_eq!(names(&target), ["c.csv", MANIFEST, "sub"]);
            assert_eq!(names(&target.join("sub")), ["e.csv"]);
            assert_eq!(names(&base), ["run"]);
        }
        // A file rrs3 did not write makes the folder foreign: refused, nothing touched.
        std::fs::write(target.join("mine.txt"), "mine").unwrap();
        let e = OutputDir::begin(&target).unwrap_err();
        assert!(matches!(e, WriteError::ForeignFolder { .. }), "{e}");
        assert_eq!(names(&target), ["c.csv", "mine.txt", MANIFEST, "sub"]);
        // A regular file as the folder: refused.
        let file = base.join("file");
        std::fs::write(&file, "x").unwrap();
        let e = OutputDir::begin(&file).unwrap_err();
        assert!(matches!(e, WriteError::NotReplaceable { .. }), "{e}");
        // An empty folder is used.
        let empty = base.join("empty");
        std::fs::create_dir(&empty).unwrap();
        let out = OutputDir::begin(&empty).unwrap();
        std::fs::write(out.path().join("x.csv"), "1").unwrap();
        out.commit().unwrap();
        assert_eq!(names(&empty), [MANIFEST, "x.csv"]);
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn special_files_are_refused_and_permissions_kept() {
        use std::os::unix::fs::PermissionsExt;
        let base = std::env::temp_dir().join(format!("rrs3-special-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(&base).unwrap();
        let e = write_atomic(Path::new("/dev/null"), b"x").unwrap_err();
        assert!(
            matches!(e, WriteError::NotReplaceable { kind: "device", .. }),
            "{e}"
        );
        let file = base.join("secret.csv");
        std::fs::write(&file, "old").unwrap();
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&file, b"new").unwrap();
        let mode = std::fs::metadata(&file).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(std::fs::read(&file).unwrap(), b"new");
        let link = base.join("link.csv");
        std::os::unix::fs::symlink(&file, &link).unwrap();
        let e = write_atomic(&link, b"x").unwrap_err();
        assert!(
            matches!(
                e,
                WriteError::NotReplaceable {
                    kind: "symbolic link",
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(std::fs::read(&file).unwrap(), b"new");
        std::fs::remove_dir_all(&base).unwrap();
    }
}
