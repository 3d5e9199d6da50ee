//! What the GPU parity tests share: the `small` preset decks, started compressions, the
//! CPU reference run, and the comparisons (bit for bit for states, to a tolerance for the
//! record sums). Used by tests/gpu_step_parity.rs (on a GPU) and tests/gpu_emulation.rs
//! (the kernels compiled for the host), which include `common/tol.rs` as `tol` beside it.
#![allow(dead_code)]

use crate::tol::rel_to_larger;
use bdem::deck::presets::preset;
use bdem::deck::Deck;
use bdem::physics::math::{Real, Vec2};
use bdem::physics::watchdog::Instability;
use bdem::protocol::loading::engine::{CpuEngine, LoadingEngine};
use bdem::protocol::{prepare, LoadingPhase, Quiet, Record, RunError, RunOptions, RunResult};
use bdem::run::{compress_to_folder, RunPlan};

pub fn deck(overrides: &[&str]) -> Deck {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Deck::from_toml_with_overrides(preset("small").unwrap(), &o).unwrap()
}

/// The small preset with the wall at 2 m/s and the neighbour skin cut to 0.05 R_min: a
/// short run with many rebuilds (200 record intervals, 8800 steps: 54 rebuilds and 4 bond
/// breaks on the CPU), for the tests of the multi-thread maintain block.
pub fn rebuild_heavy_deck() -> Deck {
    deck(&["neighbor.skin_over_r_min=0.05", "loading.wall_speed_m_per_s=2"])
}

pub fn started(d: &Deck) -> LoadingPhase {
    let prep = prepare(d, &RunOptions::default(), &mut Quiet).unwrap();
    LoadingPhase::start(prep, d).unwrap()
}

/// Runs `c` on the CPU until it has `records` records (or its stop).
pub fn cpu_records(mut c: LoadingPhase, records: usize) -> LoadingPhase {
    c.run(&mut Quiet, &mut |c| Ok(c.records.len() < records)).unwrap();
    c
}

pub fn bits(v: &[Vec2]) -> Vec<(u64, u64)> {
    v.iter().map(|x| (x.x.to_bits(), x.y.to_bits())).collect()
}

/// Asserts two compressions carry the same state bit for bit.
pub fn assert_same_state(a: &LoadingPhase, b: &LoadingPhase, what: &str) {
    let (pa, pb) = (&a.system.particles, &b.system.particles);
    for (name, x, y) in [
        ("positions", &pa.pos, &pb.pos),
        ("velocities", &pa.vel, &pb.vel),
        ("accelerations", &pa.acc, &pb.acc),
        ("contact forces", &pa.contact_force, &pb.contact_force),
    ] {
        let (bx, by) = (bits(x), bits(y));
        let differ = bx.iter().zip(&by).filter(|(p, q)| p != q).count();
        let worst = x
            .iter()
            .zip(y.iter())
            .map(|(p, q)| rel_to_larger(p.x, q.x).max(rel_to_larger(p.y, q.y)))
            .fold(0.0, Real::max);
        println!("{what}: {name}: {differ} of {} differ, largest relative difference {worst:.3e}", x.len());
        assert_eq!(differ, 0, "{what}: {name} differ");
    }
    assert_eq!(a.system.neighbors.pairs, b.system.neighbors.pairs, "{what}: pair lists and histories");
    assert_eq!(a.system.bonds.breaks, b.system.bonds.breaks, "{what}: bond breaks");
    assert_eq!(a.system.neighbors.builds, b.system.neighbors.builds, "{what}: rebuilds");
    assert_eq!(a.system.neighbors.lost_bonds, 0);
    assert_eq!(b.system.neighbors.lost_bonds, 0);
    assert_eq!((a.system.step, a.system.time.to_bits()), (b.system.step, b.system.time.to_bits()), "{what}: clock");
    assert_eq!(a.steps, b.steps, "{what}: steps");
}

/// Asserts two record lists agree: strains, counts, steps, times exactly, stresses and
/// kinetic energies to `tol` relative (0: exactly).
pub fn assert_same_records(a: &LoadingPhase, b: &LoadingPhase, tol: Real, what: &str) {
    assert_same_record_series(&a.records, &b.records, tol, what);
}

/// [`assert_same_records`] on two record series.
pub fn assert_same_record_series(a: &[Record], b: &[Record], tol: Real, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: number of records");
    // Scales: the largest magnitude of each series over the run (a sum's rounding error
    // is relative to the size of its terms, not to a result that may pass through zero;
    // the shear and lateral stresses are scaled by the axial stress).
    let max = |f: &dyn Fn(&Record) -> Real| a.iter().map(|r| f(r).abs()).fold(Real::MIN_POSITIVE, Real::max);
    let s_yy = max(&|r| r.sigma_yy_contacts_pa);
    let s_w = max(&|r| r.sigma_yy_wall_pa);
    let ke = max(&|r| r.kinetic_energy_j);
    let mut worst: (Real, &str, u64) = (0.0, "", 0);
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.eps_yy.to_bits(), y.eps_yy.to_bits(), "{what}: strain at step {}", x.step);
        assert_eq!(
            (x.step, x.time_s.to_bits(), x.bonds_intact, x.broken_tension, x.broken_shear),
            (y.step, y.time_s.to_bits(), y.bonds_intact, y.broken_tension, y.broken_shear),
            "{what}: record at step {}",
            x.step
        );
        for (name, p, q, sc) in [
            ("sigma_yy", x.sigma_yy_contacts_pa, y.sigma_yy_contacts_pa, s_yy),
            ("sigma_xx", x.sigma_xx_contacts_pa, y.sigma_xx_contacts_pa, s_yy),
            ("sigma_xy", x.sigma_xy_contacts_pa, y.sigma_xy_contacts_pa, s_yy),
            ("sigma_wall", x.sigma_yy_wall_pa, y.sigma_yy_wall_pa, s_w),
            ("sigma_bottom", x.sigma_yy_bottom_wall_pa, y.sigma_yy_bottom_wall_pa, s_w),
            ("kinetic energy", x.kinetic_energy_j, y.kinetic_energy_j, ke),
        ] {
            let e = (p - q).abs() / sc;
            if e > worst.0 {
                worst = (e, name, x.step);
            }
        }
    }
    println!(
        "{what}: {} records, largest difference of the sums {:.3e} of the series' largest value ({} at step {}; tolerance {tol:e})",
        a.len(),
        worst.0,
        worst.1,
        worst.2
    );
    assert!(worst.0 <= tol, "{what}: record sums differ by {:e} > {tol:e} ({})", worst.0, worst.1);
}

/// Three samples for the batch tests: different seeds, d_crit, k_t and mu.
pub fn batch_decks() -> [Deck; 3] {
    [
        deck(&["sample.seed=11"]),
        deck(&["sample.seed=12", "contact.d_crit_over_r_max=0.03", "contact.k_t_over_k_r=0.5", "contact.mu=0.3"]),
        deck(&["sample.seed=13", "contact.d_crit_over_r_max=0.07", "contact.k_t_over_k_r=0.1", "contact.mu=0.0"]),
    ]
}

/// The validity-limit case of the GPU tests: the small preset with
/// `watchdog.max_overlap_over_r_min = 0.05` and the CPU's watchdog checking at the records
/// (as the device does; the deck's watchdog is read when the compression runs), its
/// started compression, and the CPU run's verdict and last good state.
pub struct ValidityLimitCase {
    pub deck: Deck,
    pub start: LoadingPhase,
    pub cpu_what: Instability,
    pub cpu_good: Box<LoadingPhase>,
}

pub fn validity_limit_case() -> ValidityLimitCase {
    let mut deck = deck(&["watchdog.max_overlap_over_r_min=0.05"]);
    let start = started(&deck);
    deck.watchdog.check_every_steps = start.interval;
    let mut cpu = start.clone();
    let (cpu_what, cpu_good) = stopped_at_validity_limit(cpu.run(&mut Quiet, &mut |_| Ok(true)), "the CPU run");
    ValidityLimitCase { deck, start, cpu_what, cpu_good }
}

/// A particle thrown far out of an unconfined small sample under local damping (nothing
/// slows it in free flight): the started compression with the particle's velocity set,
/// the steps to run, and the CPU's run over them. The particle ends about 30 widths of
/// the active particles' box from its left edge, beyond the cells a device sample
/// reserves (backend::batch::cell_capacity: four of the box's widths and 8 cells by twice
/// its height and 8 cells, so a box under about 8 widths still fits): the device bins it
/// into its grid's window (kernels/grid_sort.cuh `bdem_grid_window`). The `paper`
/// study's mu = 0.1 slice lost 29 of 100 device runs to such particles before the window
/// (docs/device/2026-12-24d/).
pub struct ThrownParticleCase {
    pub start: LoadingPhase,
    pub steps: u64,
    pub cpu: LoadingPhase,
}

pub fn thrown_particle_case() -> ThrownParticleCase {
    let d = deck(&[
        "loading.confinement=unconfined",
        "damping.model=local",
        "damping.gamma=0.7",
        "contact.d_crit_over_r_max=0.001",
        "loading.stop_below_peak_fraction=0",
    ]);
    let mut start = started(&d);
    let steps = 150 * start.interval;
    // The right-most material particle, sent to the right fast enough to fly 20 widths of
    // the box past its left edge in two thirds of the run: its bonds (d_crit cut to 0.001
    // R_max, so they break at a small stretch) break in tension at once; then nothing is
    // in its way, and local damping acts only while a force does.
    let p = &start.system.particles;
    let far = (0..p.len())
        .filter(|&i| p.active[i] && p.group[i] == bdem::physics::particles::Group::Material)
        .max_by(|&a, &b| p.pos[a].x.total_cmp(&p.pos[b].x))
        .unwrap();
    let xs = (0..p.len()).filter(|&i| p.active[i]).map(|i| p.pos[i].x);
    let (x0, x1) = xs.fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let reach = 20.0 * (x1 - x0);
    let v = 1.5 * (x0 + reach - p.pos[far].x) / (steps as Real * start.system.params.dt);
    start.system.particles.vel[far].x = v;
    let cpu = cpu_records(start.clone(), 151);
    let x = cpu.system.particles.pos[far].x;
    println!(
        "particle {far} at {v:.1} m/s: {:.1} box widths from the box's left edge after {} steps",
        (x - x0) / (x1 - x0),
        cpu.steps.compression
    );
    assert!(x > x0 + reach, "the particle must leave the reserved cells: {:.1} box widths", (x - x0) / (x1 - x0));
    ThrownParticleCase { start, steps, cpu }
}

/// The verdict and the last good state of a run (`who`) that must have stopped at the
/// contact law's validity limit; panics otherwise.
pub fn stopped_at_validity_limit<T>(r: Result<T, RunError>, who: &str) -> (Instability, Box<LoadingPhase>) {
    match r {
        Err(RunError::Unstable { what, last_good: Some(g) }) => {
            assert!(what.validity_limit, "{who}: {what}");
            (what, g)
        }
        other => panic!("{who} must stop at the validity limit: {:?}", other.err().map(|e| e.to_string())),
    }
}

/// The run folder's loop (`run::compress_to_folder`) on a device `engine` (the CUDA
/// engine, or its host emulation), on the small preset to eps 0.02: checkpoints every 7
/// records and frames every 11 between device segments give the curve, breaks and summary
/// of the run in one segment byte for byte; each frame is the CPU's frame at that step
/// byte for byte (the trajectory is the CPU's bit for bit); a run resumed on `engine` from
/// a checkpoint the CPU wrote gives the same breaks and, after the resume, the same rows.
/// Returns the result of the run in one segment.
pub fn check_run_folder_in_segments(engine: &dyn LoadingEngine) -> RunResult {
    let d = deck(&["loading.eps_max=0.02"]);
    let c0 = started(&d);
    let i = c0.interval;
    let t = tempfile::tempdir().unwrap();
    let run = |name: &str, c: LoadingPhase, ck: u64, vtk: u64, resumed: bool, engine: &dyn LoadingEngine| {
        let plan = RunPlan { out: Some(t.path().join(name)), checkpoint_every: ck, vtk_every: vtk, resumed };
        compress_to_folder(&d, c, &plan, engine, &mut Quiet).unwrap()
    };
    let whole = run("whole", c0.clone(), 0, 0, false, engine);
    assert!(!whole.breaks.is_empty(), "the run must break bonds");
    run("segments", c0.clone(), 7 * i, 11 * i, false, engine);
    run("cpu-frames", c0.clone(), 0, 11 * i, false, &CpuEngine);
    let mut half = c0.clone();
    half.run(&mut Quiet, &mut |c| Ok(c.records.len() < 20)).unwrap();
    let bytes = bdem::checkpoint::to_bytes(&d, &half);
    let (_, half) = bdem::checkpoint::from_bytes(&bytes, "memory").unwrap();
    run("resumed", half, 0, 0, true, engine);
    let read = |dir: &str, f: &str| std::fs::read(t.path().join(dir).join(f)).unwrap();
    for f in ["stress_strain.csv", "breaks.csv", "summary.json"] {
        assert!(read("whole", f) == read("segments", f), "{f}: segments vs one segment");
    }
    // Resumed: the first 20 records are the CPU's (its own summation order of the record
    // sums, equal to rounding), every later row and every break the device's, exactly.
    assert!(read("whole", "breaks.csv") == read("resumed", "breaks.csv"), "breaks: resumed vs one segment");
    let rows = |dir: &str| String::from_utf8(read(dir, "stress_strain.csv")).unwrap();
    let (w, r) = (rows("whole"), rows("resumed"));
    let (w, r): (Vec<&str>, Vec<&str>) = (w.lines().collect(), r.lines().collect());
    assert_eq!(w.len(), r.len(), "rows: resumed vs one segment");
    assert!(w[0] == r[0] && w[21..] == r[21..], "rows after the resume: resumed vs one segment");
    let frames = |dir: &str| {
        let mut v: Vec<String> = std::fs::read_dir(t.path().join(dir).join("vtk"))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.ends_with(".vtu"))
            .collect();
        v.sort();
        v
    };
    let (dev, cpu) = (frames("segments"), frames("cpu-frames"));
    assert!(dev.len() >= 3 && dev == cpu, "frames: {dev:?} vs {cpu:?}");
    for f in &dev {
        assert!(read("segments", &format!("vtk/{f}")) == read("cpu-frames", &format!("vtk/{f}")), "{f}: device vs cpu");
    }
    whole
}
