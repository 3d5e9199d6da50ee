//! The runs of a resumable folder, a study's ([`super::store::Store`]) or a calibration's
//! ([`crate::calibrate::store::CalibStore`]): the one place that decides when a stored run
//! counts.
//!
//! ```text
//! DIR/runs/<id>/stress_strain.csv, breaks.csv, deck.toml, summary.json   as `bdem run` writes them
//! DIR/runs/<id>/result.json     the folder's record of the run, written last: the run is
//!                               complete exactly when it exists, parses, and names the
//!                               run's id and deck hash
//! DIR/runs/<id>/checkpoint.bin  the state of the run while it runs; removed once stored
//! ```
//!
//! Every file goes through the crate's one atomic writer ([`write_atomic`]), so a killed
//! run leaves whole files and is never counted: without its `result.json` it is run
//! again (runs are deterministic: the same numbers).

use crate::output::{pretty_json, write_atomic};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Folder of the runs, under the folder's root.
pub const RUNS_DIR: &str = "runs";
/// A run's completion marker and record.
pub const RESULT_FILE: &str = "result.json";
/// A run's checkpoint while it runs (`study::runner::Job::checkpoint`).
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// The record a folder keeps of each complete run (`result.json`): a study's row, a
/// calibration's run record.
pub trait RunRecord: Serialize + DeserializeOwned {
    /// The run's id (its folder's name).
    fn id(&self) -> &str;
    /// sha256 of the run's resolved deck ([`crate::deck::Deck::hash`]).
    fn deck_hash(&self) -> &str;
}

/// A file that could not be written or its folder made.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {source}", path.display())]
pub struct WriteError {
    /// The file or folder.
    pub path: PathBuf,
    /// The cause.
    pub source: std::io::Error,
}

fn at(path: &Path) -> impl FnOnce(std::io::Error) -> WriteError + '_ {
    move |source| WriteError { path: path.to_path_buf(), source }
}

/// `DIR/runs/`.
#[derive(Clone, Debug)]
pub struct RunFolder {
    /// The folder's root (`DIR`).
    pub root: PathBuf,
}

impl RunFolder {
    /// The runs of the folder `root`.
    pub fn new(root: &Path) -> RunFolder {
        RunFolder { root: root.to_path_buf() }
    }

    /// Creates `DIR/runs/` (and `DIR`).
    pub fn create(&self) -> Result<(), WriteError> {
        let d = self.root.join(RUNS_DIR);
        std::fs::create_dir_all(&d).map_err(at(&d))
    }

    /// The folder of run `id`.
    pub fn dir(&self, id: &str) -> PathBuf {
        self.root.join(RUNS_DIR).join(id)
    }

    /// The checkpoint of run `id` while it runs.
    pub fn checkpoint_path(&self, id: &str) -> PathBuf {
        self.dir(id).join(CHECKPOINT_FILE)
    }

    /// The record of run `id`, if the run is complete with this deck hash (a record of
    /// another id or deck is treated as absent).
    pub fn load<R: RunRecord>(&self, id: &str, deck_hash: &str) -> Option<R> {
        let text = std::fs::read_to_string(self.dir(id).join(RESULT_FILE)).ok()?;
        let r: R = serde_json::from_str(&text).ok()?;
        (r.id() == id && r.deck_hash() == deck_hash).then_some(r)
    }

    /// Stores a finished run: its `files` (name, bytes) first, then the record as
    /// `result.json`; then removes its checkpoint.
    pub fn store<R: RunRecord>(&self, record: &R, files: &[(String, Vec<u8>)]) -> Result<(), WriteError> {
        let d = self.dir(record.id());
        std::fs::create_dir_all(&d).map_err(at(&d))?;
        for (name, bytes) in files {
            let p = d.join(name);
            write_atomic(&p, bytes).map_err(at(&p))?;
        }
        let p = d.join(RESULT_FILE);
        write_atomic(&p, &pretty_json(record)).map_err(at(&p))?;
        let _ = std::fs::remove_file(d.join(CHECKPOINT_FILE));
        Ok(())
    }
}

/// Where the stored and the asked resolved file of a folder first differ, for the refusal
/// of a folder that holds another study or calibration: "stored `A`, asked `B`".
pub fn first_difference(stored: &str, asked: &str) -> String {
    stored
        .lines()
        .zip(asked.lines())
        .find(|(x, y)| x != y)
        .map(|(x, y)| format!("stored `{x}`, asked `{y}`"))
        .unwrap_or_else(|| "the number of lines differs".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, serde::Deserialize)]
    struct Rec {
        id: String,
        hash: String,
        x: f64,
    }

    impl RunRecord for Rec {
        fn id(&self) -> &str {
            &self.id
        }
        fn deck_hash(&self) -> &str {
            &self.hash
        }
    }

    /// A stored run reads back under its id and hash only; its files are there, the
    /// checkpoint is gone, and a folder without the record is not complete.
    #[test]
    fn a_run_counts_once_its_record_is_written_and_names_it() {
        let tmp = tempfile::tempdir().unwrap();
        let f = RunFolder::new(tmp.path());
        f.create().unwrap();
        let r = Rec { id: "a".into(), hash: "h".into(), x: 0.5 };
        std::fs::create_dir_all(f.dir("a")).unwrap();
        std::fs::write(f.checkpoint_path("a"), b"state").unwrap();
        assert_eq!(f.load::<Rec>("a", "h"), None);
        f.store(&r, &[("summary.json".into(), b"{}".to_vec())]).unwrap();
        assert_eq!(f.load::<Rec>("a", "h"), Some(Rec { id: "a".into(), hash: "h".into(), x: 0.5 }));
        assert_eq!(f.load::<Rec>("a", "other"), None);
        assert_eq!(f.load::<Rec>("b", "h"), None);
        assert!(f.dir("a").join("summary.json").is_file());
        assert!(!f.checkpoint_path("a").exists());
        // A record copied under another id does not count there.
        std::fs::create_dir_all(f.dir("b")).unwrap();
        std::fs::copy(f.dir("a").join(RESULT_FILE), f.dir("b").join(RESULT_FILE)).unwrap();
        assert_eq!(f.load::<Rec>("b", "h"), None);
        assert_eq!(first_difference("x = 1\ny = 2", "x = 1\ny = 3"), "stored `y = 2`, asked `y = 3`");
        assert_eq!(first_difference("x = 1", "x = 1\ny = 3"), "the number of lines differs");
    }

    /// A run folder that cannot be made names the path.
    #[test]
    fn a_write_error_names_the_path() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("file"), b"").unwrap();
        let f = RunFolder::new(&tmp.path().join("file"));
        let e = f.create().unwrap_err().to_string();
        assert!(e.starts_with(&format!("cannot write {}", tmp.path().join("file").join(RUNS_DIR).display())), "{e}");
    }
}
