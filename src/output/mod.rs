//! Files a run writes. Every file is written under a temporary name in the same folder
//! and renamed into place ([`write_atomic`]), so a reader (or a killed run) never leaves a
//! half-written file behind.

pub mod csv;
pub mod diametral;
pub mod plot;
pub mod progress;
pub mod render;
pub mod run_dir;
pub mod vtk;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Errors writing a run folder.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// File system error, with the path.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The plot could not be drawn.
    #[error("cannot draw {path}: {message}")]
    Plot {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
}

/// A unique temporary name for `path` while it is written: `.NAME.PID-N.tmp` beside it
/// (N counts this process's calls), so concurrent writers of one path (Slurm tasks filling
/// the PTX cache, threads of a study) never share a temporary file. Names ending in
/// `.tmp` are never read as results (the study store skips them).
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", unique()))
}

/// [`temp_path`] with the extension `ext` last (`.STEM.PID-N.tmp.EXT`), for writers that
/// choose the file format from the name (the plotting backends).
pub fn temp_path_with_extension(path: &Path, ext: &str) -> PathBuf {
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{stem}.{}.tmp.{ext}", unique()))
}

/// `PID-N`: this process and a per-process counter.
fn unique() -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    format!("{}-{}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed))
}

/// Makes the temporary file `tmp`, written whole, durable (fsync) and visible as `path`
/// (rename, atomic within a folder); on failure the temporary file is removed.
pub fn commit_temp(tmp: &Path, path: &Path) -> std::io::Result<()> {
    let r = std::fs::File::open(tmp).and_then(|f| f.sync_all()).and_then(|_| std::fs::rename(tmp, path));
    if r.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    r
}

/// Writes `bytes` to `path` atomically: a temporary file ([`temp_path`]), fsync, rename;
/// nothing is left under either name when it fails. The one atomic writer of the crate.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let written = std::fs::File::create(&tmp).and_then(|mut f| f.write_all(bytes));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    commit_temp(&tmp, path)
}

/// `v` as pretty JSON with a final newline: the bytes of every JSON file bdem writes
/// (`summary.json`, a run's `result.json`, `calibration.json`, ...).
pub fn pretty_json<T: serde::Serialize + ?Sized>(v: &T) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(v).expect("bdem's records serialise");
    s.push('\n');
    s.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The file appears whole and the temporary name is gone.
    #[test]
    fn atomic_write_leaves_no_temp_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.csv");
        write_atomic(&p, b"x,y\n1,2\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"x,y\n1,2\n");
        let names: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.csv"]);
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two", "a second write replaces the file");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1, "no temporary left behind");
    }

    /// Temporary names are hidden, unique, end in `.tmp` (or in `.tmp.EXT`),
    /// and a failed write leaves nothing behind.
    #[test]
    fn temporary_names_are_unique_and_failures_leave_nothing() {
        let p = Path::new("/x/fig3a.png");
        let (a, b) = (temp_path(p), temp_path(p));
        assert_ne!(a, b);
        let a = a.file_name().unwrap().to_string_lossy().into_owned();
        assert!(a.starts_with(".fig3a.png.") && a.ends_with(".tmp"), "{a}");
        let k = temp_path_with_extension(p, "png").file_name().unwrap().to_string_lossy().into_owned();
        assert!(k.starts_with(".fig3a.") && k.ends_with(".tmp.png"), "{k}");
        let d = tempfile::tempdir().unwrap();
        let missing = d.path().join("no-such-folder").join("a.csv");
        assert!(write_atomic(&missing, b"x").is_err());
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0, "nothing written");
    }
}
