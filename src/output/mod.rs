//! Files a run writes. Every file is written under a temporary name in the same folder
//! and renamed into place ([`write_atomic`]), so a reader (or a killed run) never leaves a
//! half-written file behind.

pub mod csv;
pub mod plot;
pub mod render;
pub mod run_dir;
pub mod vtk;

use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary name used for `path` while it is written: `.NAME.tmp` beside it.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp"))
}

/// Writes `bytes` to `path` atomically: temp file, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_path(path);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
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
        assert!(!temp_path(&p).exists());
    }
}
