//! Tests of the parent module.

use super::*;
use crate::study::runner::BatchTiming;

fn session(id: &str, wall_s: f64, batches: Vec<BatchTiming>) -> Session {
    Session {
        id: id.into(),
        started_unix_s: 0,
        wall_s,
        backend: "cuda".into(),
        device: "gpu".into(),
        host: "h".into(),
        shard: None,
        runs_planned: 4,
        runs_done: 4,
        runs_failed: 0,
        bdem_version: "0".into(),
        batches,
    }
}

fn batch(worker: &str, samples: usize, run_s: f64, steps: u64, bytes: usize) -> BatchTiming {
    BatchTiming {
        worker: worker.into(),
        samples,
        particles: 10 * samples,
        material_particle_steps: steps,
        prep_s: 2.0,
        setup_s: 0.5,
        run_s,
        finish_s: 0.3,
        device_bytes: bytes,
        ..BatchTiming::default()
    }
}

/// The batch table sums per worker over the sessions: segments, the most samples at
/// once, times, the rate during the run (steps / run time), the largest segment's
/// memory; and the busy total. No batches (a CPU study): no section.
#[test]
fn time_use_sums_the_batches_per_worker() {
    let mut o = String::new();
    time_use(&mut o, &[session("cpu", 5.0, vec![])]);
    assert!(o.is_empty());
    let a =
        session("a", 30.0, vec![batch("gpu0", 2, 10.0, 1_000_000, 3 << 20), batch("gpu1", 2, 5.0, 500_000, 1 << 20)]);
    let b = session("b", 20.0, vec![batch("gpu0", 1, 10.0, 1_000_000, 1 << 20)]);
    time_use(&mut o, &[a, b]);
    let gpu0 = o.lines().find(|l| l.starts_with("| gpu0 |")).unwrap();
    assert_eq!(gpu0, "| gpu0 | 2 | 2 | 4.0 | 1.0 | 20.0 | 0.6 | 0.0 | 2.000e6 | 1.000e5 | 3 |");
    let gpu1 = o.lines().find(|l| l.starts_with("| gpu1 |")).unwrap();
    assert_eq!(gpu1, "| gpu1 | 1 | 2 | 2.0 | 0.5 | 5.0 | 0.3 | 0.0 | 5.000e5 | 1.000e5 | 1 |");
    assert!(o.contains("busy (setup, run, finish) 27.4 s in all, over 2 worker(s), in sessions of 50.0 s"), "{o}");
    // Sessions without the setup's parts (before 2026-12-23): no parts table.
    assert!(!o.contains("Device setup by part"), "{o}");
}

/// Batches that recorded the setup's parts get one row each, in the batches' order.
#[test]
fn time_use_lists_the_setup_parts_per_batch() {
    use crate::backend::gpu_batch::SetupSplit;
    let mut b1 = batch("gpu0", 2, 10.0, 1_000_000, 1 << 20);
    b1.setup_split = SetupSplit { context_s: 0.25, plan_s: 1.5, load_s: 12.0, upload_s: 0.125, graph_s: 0.5 };
    let mut b2 = batch("gpu0", 2, 10.0, 1_000_000, 1 << 20);
    b2.setup_split = SetupSplit { plan_s: 1.25, load_s: 0.75, ..SetupSplit::default() };
    let mut o = String::new();
    time_use(&mut o, &[session("a", 30.0, vec![b1, b2])]);
    assert!(o.contains("Device setup by part (s)"), "{o}");
    let parts = &o[o.find("Device setup by part").unwrap()..];
    let rows: Vec<&str> = parts.lines().filter(|l| l.starts_with("| gpu0 |")).collect();
    assert_eq!(
        rows,
        ["| gpu0 | 2 | 0.25 | 1.50 | 12.00 | 0.12 | 0.50 |", "| gpu0 | 2 | 0.00 | 1.25 | 0.75 | 0.00 | 0.00 |"]
    );
}
