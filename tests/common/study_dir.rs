//! What the tests read of a study folder.
//!
//! Included with `#[path = "common/study_dir.rs"] mod study_dir;`.
#![allow(dead_code)]

use std::path::Path;

/// The ids of the runs stored complete in the study folder `dir` (those whose folder under
/// `runs/` has a `result.json`), sorted.
pub fn complete_runs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir.join("runs"))
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().join("result.json").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
