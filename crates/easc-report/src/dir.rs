//! Output folders that are written whole or not at all.
//!
//! [`OutputDir::begin`] checks the target folder and creates a temporary folder next to it
//! (same file system); the run writes there; [`OutputDir::commit`] renames it into place. A
//! target that already holds files is refused, unless `force` is given and it is an easc output
//! folder (it holds the [`MARKER`] file, or only files easc writes): then it is replaced whole,
//! never mixed with the new run. Dropping an uncommitted `OutputDir` removes the temporary folder.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// File every easc output folder holds, naming the program that wrote it.
pub const MARKER: &str = ".easc-output";

/// Names easc writes into an output folder (folders written before the [`MARKER`] existed are
/// recognised by holding only these).
pub const KNOWN_ENTRIES: [&str; 9] = [
    MARKER,
    "timeseries.csv",
    "summary.json",
    "realtime.json",
    "figure.png",
    "report.json",
    "ideal",
    "friction",
    "adapted",
];

/// A temporary output folder, renamed into place by [`commit`](Self::commit).
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

fn refuse(kind: io::ErrorKind, msg: String) -> io::Error {
    io::Error::new(kind, msg)
}

/// Entries of `dir` (names), or `None` if it does not exist.
fn entries(dir: &Path) -> io::Result<Option<Vec<String>>> {
    match fs::read_dir(dir) {
        Ok(rd) => {
            let mut v = Vec::new();
            for e in rd {
                v.push(e?.file_name().to_string_lossy().into_owned());
            }
            v.sort();
            Ok(Some(v))
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    }
}

fn is_easc_output(names: &[String]) -> bool {
    names.iter().any(|n| n == MARKER) || names.iter().all(|n| KNOWN_ENTRIES.contains(&n.as_str()))
}

fn listing(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(4).map(String::as_str).collect();
    let more = if names.len() > 4 {
        format!(", … ({} entries)", names.len())
    } else {
        String::new()
    };
    format!("{}{more}", shown.join(", "))
}

impl OutputDir {
    /// Check `target` and create the temporary folder to write into. Refused (the error names
    /// the folder and what it holds) if `target` is a file, or a folder holding files and either
    /// `force` is false or it was not written by easc.
    pub fn begin(target: &Path, force: bool) -> io::Result<Self> {
        let abs = if target.is_absolute() {
            target.to_path_buf()
        } else {
            std::env::current_dir()?.join(target)
        };
        // resolve `.`, `..` and links of an existing folder to its real name
        let abs = if abs.exists() {
            abs.canonicalize()?
        } else {
            abs
        };
        let (Some(parent), Some(name)) = (abs.parent(), abs.file_name()) else {
            return Err(refuse(
                io::ErrorKind::InvalidInput,
                format!(
                    "output folder {}: cannot write a run at the file-system root",
                    target.display()
                ),
            ));
        };
        if abs.exists() && !abs.is_dir() {
            return Err(refuse(
                io::ErrorKind::AlreadyExists,
                format!("output folder {} is a file, not a folder", target.display()),
            ));
        }
        if let Some(names) = entries(&abs)? {
            if !names.is_empty() {
                if !is_easc_output(&names) {
                    return Err(refuse(
                        io::ErrorKind::AlreadyExists,
                        format!(
                            "output folder {} is not empty and was not written by easc (it holds {}); refusing to write into or replace it, even with --force: choose a new or empty folder",
                            target.display(),
                            listing(&names)
                        ),
                    ));
                }
                if !force {
                    return Err(refuse(
                        io::ErrorKind::AlreadyExists,
                        format!(
                            "output folder {} already holds another run ({}); pass --force to replace it whole, or choose another folder",
                            target.display(),
                            listing(&names)
                        ),
                    ));
                }
            }
        }
        let at = |p: &Path| {
            let p = p.display().to_string();
            move |e: io::Error| io::Error::new(e.kind(), format!("cannot create {p}: {e}"))
        };
        fs::create_dir_all(parent).map_err(at(parent))?;
        let tmp = parent.join(format!(
            ".{}.easc-tmp-{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        if tmp.exists() {
            fs::remove_dir_all(&tmp).map_err(at(&tmp))?;
        }
        fs::create_dir(&tmp).map_err(at(&tmp))?;
        let marker = tmp.join(MARKER);
        fs::write(
            &marker,
            format!("written by easc {}\n", env!("CARGO_PKG_VERSION")),
        )
        .map_err(at(&marker))?;
        Ok(Self {
            target: abs,
            tmp,
            committed: false,
        })
    }

    /// The temporary folder to write the run's files into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The folder the run will be renamed to.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Rename the temporary folder into place, replacing the earlier run (if `begin` accepted
    /// one) whole. Returns the target.
    pub fn commit(mut self) -> io::Result<PathBuf> {
        let ctx = |what: &str, p: &Path| {
            let m = format!("cannot {what} {}", p.display());
            move |e: io::Error| io::Error::new(e.kind(), format!("{m}: {e}"))
        };
        let old = self.tmp.with_file_name(format!(
            ".{}.easc-old-{}",
            self.target
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            std::process::id()
        ));
        let had_old = self.target.is_dir();
        if had_old {
            fs::rename(&self.target, &old)
                .map_err(ctx("move aside the earlier run in", &self.target))?;
        }
        if let Err(e) = fs::rename(&self.tmp, &self.target) {
            if had_old {
                let _ = fs::rename(&old, &self.target);
            }
            return Err(ctx("rename the finished run into", &self.target)(e));
        }
        self.committed = true;
        if had_old {
            fs::remove_dir_all(&old).map_err(ctx("remove the earlier run at", &old))?;
        }
        Ok(self.target.clone())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Free space on the file system holding `path` [bytes], if known.
pub fn free_disk(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated path and `st` a valid, writable statvfs.
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return None;
    }
    Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("easc-dir-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn writes_whole_refuses_reuse_and_replaces_with_force() {
        let base = scratch("reuse");
        let target = base.join("out");
        let d = OutputDir::begin(&target, false).unwrap();
        fs::write(d.path().join("summary.json"), "first").unwrap();
        assert!(!target.exists(), "nothing appears before commit");
        d.commit().unwrap();
        assert_eq!(
            fs::read_to_string(target.join("summary.json")).unwrap(),
            "first"
        );

        let e = OutputDir::begin(&target, false).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::AlreadyExists);
        assert!(e.to_string().contains("--force"), "{e}");

        let d = OutputDir::begin(&target, true).unwrap();
        fs::write(d.path().join("timeseries.csv"), "second").unwrap();
        d.commit().unwrap();
        // replaced whole: the first run's summary is gone, the second run's CSV is there
        assert!(!target.join("summary.json").exists());
        assert_eq!(
            fs::read_to_string(target.join("timeseries.csv")).unwrap(),
            "second"
        );
        let names = entries(&base).unwrap().unwrap();
        assert_eq!(names, ["out"], "no temporary folder left behind");
        let _ = fs::remove_dir_all(base);
    }

    #[test]
    fn never_replaces_a_foreign_folder_and_drops_uncommitted() {
        let base = scratch("foreign");
        let target = base.join("mine");
        fs::create_dir_all(&target).unwrap();
        fs::write(target.join("thesis.tex"), "precious").unwrap();
        for force in [false, true] {
            let e = OutputDir::begin(&target, force).unwrap_err();
            assert!(e.to_string().contains("not written by easc"), "{e}");
        }
        assert_eq!(
            fs::read_to_string(target.join("thesis.tex")).unwrap(),
            "precious"
        );
        // an empty folder is fine; a dropped (failed) run leaves nothing
        let empty = base.join("empty");
        fs::create_dir_all(&empty).unwrap();
        let d = OutputDir::begin(&empty, false).unwrap();
        let tmp = d.path().to_path_buf();
        drop(d);
        assert!(!tmp.exists());
        assert_eq!(entries(&empty).unwrap().unwrap().len(), 0);
        assert!(OutputDir::begin(&target.join("thesis.tex"), true).is_err());
        assert!(free_disk(&base).unwrap() > 0);
        let _ = fs::remove_dir_all(base);
    }
}
