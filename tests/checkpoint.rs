//! Checkpoint and restart: a resumed run is byte-identical to an uninterrupted one, and a
//! truncated, corrupted, foreign or other-version checkpoint is refused with a clear
//! message.

use bdem::checkpoint::{self, CheckpointError};
use bdem::deck::{presets::preset, Deck};
use bdem::output::run_dir::write_run;
use bdem::protocol::{prepare, LoadingPhase, Quiet, RunOptions};
use std::path::Path;
use std::process::Command;

fn deck() -> Deck {
    Deck::from_toml_with_overrides(preset("small").unwrap(), &["loading.eps_max=0.025".into()]).unwrap()
}

fn same_files(a: &Path, b: &Path) {
    for f in ["stress_strain.csv", "breaks.csv", "summary.json", "deck.toml"] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(!x.is_empty());
        assert!(x == y, "{f} differs between the uninterrupted and the resumed run");
    }
}

/// Paused after 20 records, saved to bytes, dropped, restored and run to the end: the same
/// bytes as a run that never stopped (breaks included: the case breaks bonds both before
/// and after the pause).
#[test]
fn resumed_run_is_byte_identical() {
    let d = deck();
    let whole = tempfile::tempdir().unwrap();
    let resumed = tempfile::tempdir().unwrap();

    let mut c = LoadingPhase::start(prepare(&d, &RunOptions::default(), &mut Quiet).unwrap(), &d).unwrap();
    c.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    let r = c.finish();
    assert!(r.summary.broken_shear + r.summary.broken_tension > 0);
    write_run(whole.path(), &r).unwrap();

    let mut c = LoadingPhase::start(prepare(&d, &RunOptions::default(), &mut Quiet).unwrap(), &d).unwrap();
    c.run(&mut Quiet, &mut |c| Ok(c.records.len() < 20)).unwrap();
    assert!(!c.done);
    let bytes = checkpoint::to_bytes(&d, &c);
    drop(c);
    let (d2, mut c2) = checkpoint::from_bytes(&bytes, "memory").unwrap();
    assert_eq!(d2, d);
    assert_eq!(c2.records.len(), 20);
    // Saving the restored state gives the same bytes again.
    assert!(checkpoint::to_bytes(&d2, &c2) == bytes);
    c2.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    write_run(resumed.path(), &c2.finish()).unwrap();
    same_files(whole.path(), resumed.path());
}

/// The command line: a run killed (SIGKILL) after its first checkpoints and resumed with
/// `--resume` writes the same bytes as an uninterrupted run, and removes its checkpoint.
#[test]
fn killed_command_resumes_to_the_same_bytes() {
    let bin = env!("CARGO_BIN_EXE_bdem");
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("whole"), d.path().join("killed"));
    let args = [
        "run",
        "--preset",
        "small",
        "--quiet",
        "--set",
        "loading.eps_max=0.03",
        "--set",
        "loading.wall_speed_m_per_s=0.1",
    ];
    let st = Command::new(bin).args(args).arg("--out").arg(&a).status().unwrap();
    assert!(st.success());
    let mut child = Command::new(bin).args(args).args(["--checkpoint-every", "2000", "--out"]).arg(&b).spawn().unwrap();
    let ck = b.join("checkpoint.bin");
    let t0 = std::time::Instant::now();
    while !ck.exists() {
        assert!(t0.elapsed().as_secs() < 60, "no checkpoint appeared");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run must have been killed before it finished (make the case longer)");
    let st = Command::new(bin).args(["run", "--quiet", "--resume"]).arg(&b).status().unwrap();
    assert!(st.success());
    same_files(&a, &b);
    assert!(!ck.exists(), "the checkpoint is removed once the run is complete");
}

/// Truncated, corrupted, foreign and other-version files are refused, each saying why.
#[test]
fn bad_checkpoints_are_refused() {
    let d = deck();
    let c = LoadingPhase::start(prepare(&d, &RunOptions::default(), &mut Quiet).unwrap(), &d).unwrap();
    let good = checkpoint::to_bytes(&d, &c);
    let err = |b: &[u8]| checkpoint::from_bytes(b, "ck").expect_err("must be refused");

    let e = err(&good[..good.len() / 2]);
    assert!(matches!(e, CheckpointError::Truncated { .. }), "{e}");
    assert!(e.to_string().contains("is truncated"), "{e}");

    let mut bad = good.clone();
    let k = bad.len() / 2;
    bad[k] ^= 1;
    let e = err(&bad);
    assert!(matches!(e, CheckpointError::Corrupt(_)), "{e}");

    let e = err(b"PK\x03\x04 not a checkpoint at all");
    assert!(e.to_string().contains("is not a bdem checkpoint"), "{e}");

    let mut v3 = good.clone();
    v3[8..12].copy_from_slice(&3u32.to_le_bytes());
    let e = err(&v3);
    assert!(e.to_string().contains("format version 3; this bdem reads versions 1 to 2"), "{e}");

    let e = checkpoint::read(Path::new("/nonexistent/checkpoint.bin")).err().unwrap();
    assert!(e.to_string().contains("cannot read checkpoint /nonexistent/checkpoint.bin"), "{e}");
}
