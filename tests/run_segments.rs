//! The compression engine interface on the CPU (src/protocol/engine.rs) and the run
//! folder's loop over it (src/run.rs `compress_to_folder`): a compression advanced in
//! segments, of one record or of many, ends bit for bit where one advanced in one call
//! ends; checkpoints and frames between segments change no byte of the result; an
//! observer's stop request ends the run with `RunError::Interrupted` and writes nothing.
//! The same loop over the CUDA kernels (emulated on the host) is in tests/gpu_emulation.rs.

#[path = "common/parity.rs"]
mod parity;
#[path = "common/tol.rs"]
mod tol;

use bdem::protocol::loading::engine::{CpuEngine, LoadingEngine, Until};
use bdem::protocol::{LoadingPhase, Observer, Quiet, RunError, RunOptions};
use bdem::run::{compress_to_folder, RunFailure, RunPlan};
use parity::{assert_same_state, deck, started};
use std::path::Path;

/// The small preset to eps 0.02: 45 records, bonds breaking from eps ~0.014.
fn short_deck() -> bdem::deck::Deck {
    deck(&["loading.eps_max=0.02"])
}

/// `c` advanced by the CPU engine in segments of `until` until it is done.
fn in_segments(mut c: LoadingPhase, until: Until) -> (LoadingPhase, usize) {
    let mut segments = 0;
    while !c.done {
        let mut seg = CpuEngine.advance(vec![c], until, &mut Quiet).unwrap();
        c = seg.results.pop().unwrap().unwrap();
        segments += 1;
        assert!(segments < 100_000, "the engine must make progress");
    }
    (c, segments)
}

fn same_records(a: &LoadingPhase, b: &LoadingPhase, what: &str) {
    assert_eq!(a.records.len(), b.records.len(), "{what}: records");
    for (x, y) in a.records.iter().zip(&b.records) {
        // Exactly: the same engine, the same order of every sum.
        assert_eq!(format!("{x:?}"), format!("{y:?}"), "{what}: record at step {}", x.step);
    }
    assert_eq!(a.system.bonds.breaks, b.system.bonds.breaks, "{what}: breaks");
    assert_eq!(a.steps, b.steps, "{what}: steps");
}

/// Segments of one record, of seven records and one to the end: the same records, breaks,
/// step counts and final state bit for bit as `LoadingPhase::run` in one call.
#[test]
fn segments_of_any_length_end_where_one_run_ends() {
    let d = short_deck();
    let c0 = started(&d);
    let mut whole = c0.clone();
    whole.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    assert!(!whole.system.bonds.breaks.is_empty(), "the run must break bonds");
    let interval = c0.interval;
    for (until, min_segments) in
        [(Until::Steps(1), whole.records.len() - 1), (Until::Steps(7 * interval), 6), (Until::End, 1)]
    {
        let (c, n) = in_segments(c0.clone(), until);
        assert!(n >= min_segments.min(whole.records.len() - 1), "{until:?}: {n} segments");
        same_records(&whole, &c, &format!("{until:?}"));
        assert_same_state(&whole, &c, &format!("{until:?}"));
    }
}

/// A segment of n steps ends at the first record n or more steps on.
#[test]
fn a_segment_pauses_at_its_first_record_past_its_steps() {
    let d = short_deck();
    let c0 = started(&d);
    let i = c0.interval;
    for n in [1, i - 1, i, i + 1, 3 * i] {
        let mut seg = CpuEngine.advance(vec![c0.clone()], Until::Steps(n), &mut Quiet).unwrap();
        let c = seg.results.pop().unwrap().unwrap();
        assert!(!c.done);
        assert_eq!(c.steps.compression, n.div_ceil(i) * i, "n = {n}, interval {i}");
        assert_eq!(c.records.len(), 1 + n.div_ceil(i) as usize);
    }
}

fn run_folder(out: &Path, checkpoint_every: u64, vtk_every: u64) -> bdem::protocol::RunResult {
    let d = short_deck();
    let plan = RunPlan { out: Some(out.to_path_buf()), checkpoint_every, vtk_every, resumed: false };
    compress_to_folder(&d, started(&d), &plan, &CpuEngine, &mut Quiet).unwrap()
}

/// Checkpoints and frames between segments: the run folder's curve, breaks and summary
/// are the bytes of the run without them; frames at the start, every `vtk_every` steps and
/// the end; the checkpoint removed at the end.
#[test]
fn checkpoints_and_frames_change_no_byte() {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (t.path().join("plain"), t.path().join("written"));
    let plain = run_folder(&a, 0, 0);
    let i = started(&short_deck()).interval;
    let written = run_folder(&b, 5 * i + 3, 11 * i);
    for f in ["stress_strain.csv", "breaks.csv", "summary.json"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(!x.is_empty() && x == y, "{f} differs with checkpoints and frames");
    }
    assert!(!b.join("checkpoint.bin").exists(), "the checkpoint is removed at the end");
    let mut frames: Vec<u64> = std::fs::read_dir(b.join("vtk"))
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_prefix("frame_")?.strip_suffix(".vtu")?.parse().ok()
        })
        .collect();
    frames.sort_unstable();
    let start = plain.records[0].step;
    let end = written.records.last().unwrap().step;
    let mut expected: Vec<u64> =
        written.records.iter().map(|r| r.step).filter(|s| (s - start) % (11 * i) == 0).collect();
    if *expected.last().unwrap() != end {
        expected.push(end);
    }
    assert_eq!(frames, expected, "frames at the start, every 11 records and at the end");
}

/// Asks for a stop once `after` progress reports have come.
struct StopAfter {
    reports: u32,
    after: u32,
}

impl Observer for StopAfter {
    fn progress(&mut self, _done: u64, _message: &str) {
        self.reports += 1;
    }
    fn stop_requested(&self) -> bool {
        self.reports >= self.after
    }
}

/// A stop request during the compression pauses it at a record and ends the run with
/// `Interrupted`, leaving the folder unwritten; during the preparation it ends the
/// preparation at its next progress report.
#[test]
fn a_stop_request_interrupts_and_writes_nothing() {
    let d = short_deck();
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    let plan = RunPlan { out: Some(out.clone()), checkpoint_every: 0, vtk_every: 0, resumed: false };
    let mut obs = StopAfter { reports: 0, after: 5 };
    match compress_to_folder(&d, started(&d), &plan, &CpuEngine, &mut obs) {
        Err(RunFailure::Run(RunError::Interrupted { phase, step })) => {
            assert_eq!(phase, "compression");
            assert!(step > 0, "it ran a little first");
        }
        other => panic!("expected an interruption, got {:?}", other.map(|r| r.summary.final_eps_yy)),
    }
    assert!(!out.exists(), "nothing is written");
    let mut obs = StopAfter { reports: 0, after: 1 };
    match bdem::protocol::prepare(&d, &RunOptions::default(), &mut obs) {
        Err(RunError::Interrupted { phase, .. }) => assert_eq!(phase, "settle"),
        Err(e) => panic!("expected an interruption, got {e}"),
        Ok(_) => panic!("expected an interruption, got a prepared sample"),
    }
}
