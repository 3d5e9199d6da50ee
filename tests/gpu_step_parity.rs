//! The CUDA step pipeline (`bdem::backend::gpu_batch`, kernels/step.cu and maintain.cu)
//! against the CPU engine, on the `small` preset (300 particles, 108 wall particles,
//! ~590 bonds, ~100 of them breaking).
//!
//! 1. **Trajectory**: the same started compression run 400 record intervals (~177,000
//!    steps to eps ~0.04, breaks and rebuilds included) on the CPU and on the GPU. Expected: positions,
//!    velocities, accelerations, contact forces, pair histories, bond breaks (step, pair,
//!    mode, place) and the number of rebuilds bit for bit equal (same law, same gather
//!    order, same integrator, `--fmad=false`). The record sums are added in another order
//!    on the GPU (a tree per sample), so the stresses and kinetic energies are compared to
//!    1e-12 relative (the bound for forces before the first break; here for the
//!    whole interval), the strains, counts, steps and times exactly.
//! 2. **Full run**: the whole compression on both. The tolerances: sigma_yy(eps)
//!    within 1 % up to the peak, sigma_c and E within 2 %; the test also requires the same
//!    number of broken bonds, which follows from (1).
//! 3. **Batch and determinism**: three samples (different seeds, d_crit, k_t, mu) in one
//!    batch, run twice, and each alone: all four results bit for bit equal per sample.
//!
//! The trajectory test and the many-rebuilds run (below) run twice, with the fused step and
//! with the pair pass (`GpuOptions::pair_pass`): each bit for bit the CPU's, their records
//! identical.
//!
//! Without a usable CUDA device each test prints `SKIPPED <test>: no CUDA device`
//! (tests/common/skip.rs) and passes, unless `BDEM_REQUIRE_GPU=1`, which makes it fail
//! (scripts/gpu-check.sh sets it).

#[path = "common/parity.rs"]
mod parity;
#[path = "common/skip.rs"]
mod skip;
#[path = "common/tol.rs"]
mod tol;

use approx::assert_relative_eq;
use bdem::backend::gpu_batch::{compress_batch, GpuOptions};
use bdem::deck::presets::preset;
use bdem::deck::Deck;
use bdem::physics::math::Real;
use bdem::protocol::{LoadingPhase, Quiet};
use parity::{
    assert_same_record_series, assert_same_records, assert_same_state, batch_decks, check_run_folder_in_segments,
    cpu_records, deck, rebuild_heavy_deck, started, stopped_at_validity_limit, thrown_particle_case,
    validity_limit_case,
};

fn gpu_or_skip() -> bool {
    match bdem::backend::select(bdem::backend::Requested::Backend(bdem::backend::BackendChoice::Cuda), None) {
        Ok(r) => {
            println!("device: {}", r.name());
            true
        }
        Err(e) => {
            if std::env::var("BDEM_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("BDEM_REQUIRE_GPU=1 but {e}");
            }
            println!("no CUDA device: {}", e.to_string().lines().next().unwrap_or(""));
            skip::skip("no CUDA device");
            false
        }
    }
}

fn gpu(cs: Vec<LoadingPhase>, max_steps: Option<u64>) -> Vec<LoadingPhase> {
    gpu_with(cs, GpuOptions { max_steps, ..GpuOptions::default() })
}

fn gpu_with(cs: Vec<LoadingPhase>, opts: GpuOptions) -> Vec<LoadingPhase> {
    let out = compress_batch(cs, &opts, &mut Quiet).unwrap();
    out.results.into_iter().map(|r| r.unwrap()).collect()
}

/// The same run fused and with the pair pass (`GpuOptions::pair_pass`): each must be the
/// CPU's trajectory bit for bit, and their records identical (the same operations).
fn both_step_forms(c0: &LoadingPhase, max_steps: u64) -> [LoadingPhase; 2] {
    [false, true].map(|pair_pass| {
        let opts = GpuOptions { max_steps: Some(max_steps), pair_pass: Some(pair_pass), ..GpuOptions::default() };
        gpu_with(vec![c0.clone()], opts).remove(0)
    })
}

#[test]
fn trajectory_matches_the_cpu_bit_for_bit() {
    if !gpu_or_skip() {
        return;
    }
    let d = deck(&[]);
    let c0 = started(&d);
    // 400 record intervals (~177,000 steps, to eps ~0.04): the first bond breaks at eps
    // 0.0137, ten have broken by eps 0.037.
    let k = 400;
    let cpu = cpu_records(c0.clone(), 1 + k);
    let [g, two] = both_step_forms(&c0, k as u64 * c0.interval);
    println!(
        "{} steps, {} bonds broken, {} rebuilds",
        cpu.steps.compression,
        cpu.system.bonds.breaks.len(),
        cpu.system.neighbors.builds - c0.system.neighbors.builds
    );
    assert!(!cpu.system.bonds.breaks.is_empty(), "the interval must include bond breaks to test them");
    assert_same_state(&cpu, &g, "cpu vs gpu");
    assert_same_records(&cpu, &g, 1e-12, "cpu vs gpu");
    assert_same_state(&cpu, &two, "cpu vs gpu pair pass");
    assert_same_records(&g, &two, 0.0, "gpu fused vs pair pass");
}

/// Cundall's local damping on the device: 200 record intervals of the small preset with
/// `damping.model = "local"` (alpha = 0.7), both step forms bit for bit the CPU's.
#[test]
fn local_damping_matches_the_cpu_bit_for_bit() {
    if !gpu_or_skip() {
        return;
    }
    let d = deck(&["damping.model=local", "damping.gamma=0.7"]);
    let c0 = started(&d);
    let k = 200;
    let cpu = cpu_records(c0.clone(), 1 + k);
    let [g, two] = both_step_forms(&c0, k as u64 * c0.interval);
    assert_same_state(&cpu, &g, "cpu vs gpu, local damping");
    assert_same_records(&cpu, &g, 1e-12, "cpu vs gpu, local damping");
    assert_same_state(&cpu, &two, "cpu vs gpu pair pass, local damping");
    assert_same_records(&g, &two, 0.0, "gpu fused vs pair pass, local damping");
}

/// A particle thrown far out of the grid on the device (`thrown_particle_case`: about 30
/// box widths, beyond the sample's cell reserve, which stopped such runs before
/// kernels/grid_sort.cuh's window): both step forms bit for bit the CPU's trajectory.
#[test]
fn particle_thrown_far_out_of_the_grid_matches_the_cpu() {
    if !gpu_or_skip() {
        return;
    }
    let case = thrown_particle_case();
    let [g, two] = both_step_forms(&case.start, case.steps);
    assert_same_state(&case.cpu, &g, "cpu vs gpu, a particle far outside the grid");
    assert_same_records(&case.cpu, &g, 1e-12, "cpu vs gpu, a particle far outside the grid");
    assert_same_state(&case.cpu, &two, "cpu vs gpu pair pass, a particle far outside the grid");
    assert_same_records(&g, &two, 0.0, "gpu fused vs pair pass, a particle far outside the grid");
}

/// A short run with many rebuilds (`rebuild_heavy_deck`: 200 record intervals, 8800 steps,
/// 54 rebuilds, 4 bond breaks on the CPU): the multi-thread maintain block (binning, scan,
/// list rebuild with history, the record's tree) as on the device, bit for bit the CPU's
/// trajectory, records to 1e-12. Short enough for compute-sanitizer: scripts/gpu-check.sh
/// runs it under memcheck, racecheck and synccheck with `BDEM_PARITY_INTERVALS=20`.
#[test]
fn many_rebuilds_match_the_cpu_bit_for_bit() {
    if !gpu_or_skip() {
        return;
    }
    let d = rebuild_heavy_deck();
    let c0 = started(&d);
    let k: usize = std::env::var("BDEM_PARITY_INTERVALS").ok().and_then(|v| v.parse().ok()).unwrap_or(200);
    let cpu = cpu_records(c0.clone(), 1 + k);
    let [g, two] = both_step_forms(&c0, k as u64 * c0.interval);
    let rebuilds = cpu.system.neighbors.builds - c0.system.neighbors.builds;
    println!("{} steps, {} bonds broken, {rebuilds} rebuilds", cpu.steps.compression, cpu.system.bonds.breaks.len());
    assert!(rebuilds >= 1, "the interval must include rebuilds");
    assert_same_state(&cpu, &g, "cpu vs gpu, many rebuilds");
    assert_same_records(&cpu, &g, 1e-12, "cpu vs gpu, many rebuilds");
    assert_same_state(&cpu, &two, "cpu vs gpu pair pass, many rebuilds");
    assert_same_records(&g, &two, 0.0, "gpu fused vs pair pass, many rebuilds");
}

#[test]
fn full_run_matches_the_cpu() {
    if !gpu_or_skip() {
        return;
    }
    let d = deck(&[]);
    let c0 = started(&d);
    let mut cpu = c0.clone();
    cpu.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    let g = gpu(vec![c0], None).remove(0);
    assert!(g.done);
    let rc = cpu.finish();
    let rg = g.finish();
    let (sc, sg) = (&rc.summary, &rg.summary);
    println!(
        "sigma_c cpu {:.6e} gpu {:.6e}; E cpu {:?} gpu {:?}; breaks {} / {}; records {} / {}",
        sc.sigma_c_pa,
        sg.sigma_c_pa,
        sc.youngs_modulus_pa,
        sg.youngs_modulus_pa,
        rc.breaks.len(),
        rg.breaks.len(),
        rc.records.len(),
        rg.records.len()
    );
    // sigma_c and E within 2 % of the larger of the two runs' values.
    assert_relative_eq!(sc.sigma_c_pa, sg.sigma_c_pa, epsilon = 0.0, max_relative = 0.02);
    assert_relative_eq!(
        sc.youngs_modulus_pa.unwrap(),
        sg.youngs_modulus_pa.unwrap(),
        epsilon = 0.0,
        max_relative = 0.02
    );
    assert_eq!(rc.breaks.len(), rg.breaks.len(), "broken bonds");
    let peak = rc.records.iter().position(|r| r.sigma_yy_contacts_pa == sc.sigma_c_pa).unwrap_or(rc.records.len() - 1);
    let mut worst: Real = 0.0;
    for (a, b) in rc.records.iter().zip(&rg.records).take(peak + 1) {
        worst = worst.max((a.sigma_yy_contacts_pa - b.sigma_yy_contacts_pa).abs() / sc.sigma_c_pa);
    }
    println!("curve to the peak: largest difference {worst:.3e} of sigma_c (tolerance 1e-2)");
    assert!(worst <= 0.01);
}

/// The diametral test on the device (the small preset's packing, a disc of about 130
/// particles): the same state bit for bit as the CPU at its stop, the same first breaks,
/// the record sums within 1e-12 (their order of addition differs).
#[test]
fn diametral_test_matches_the_cpu_bit_for_bit() {
    if !gpu_or_skip() {
        return;
    }
    let d = deck(&["loading.test=diametral"]);
    let c0 = started(&d);
    let mut cpu = c0.clone();
    cpu.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    let g = gpu(vec![c0], None).remove(0);
    assert!(cpu.done && g.done);
    assert_same_state(&cpu, &g, "cpu vs gpu, diametral test");
    assert_same_records(&cpu, &g, 1e-12, "cpu vs gpu, diametral test");
    let (rc, rg) = (cpu.finish(), g.finish());
    let (dc, dg) = (rc.summary.diametral.unwrap(), rg.summary.diametral.unwrap());
    println!("F_peak cpu {:e} N gpu {:e} N", dc.peak_force_n, dg.peak_force_n);
    assert_eq!(dc.first_breaks, dg.first_breaks, "first breaks");
    assert_eq!(dc.broken_in_loading, dg.broken_in_loading, "breaks by mode");
}

#[test]
fn batch_is_deterministic_and_each_sample_runs_as_alone() {
    if !gpu_or_skip() {
        return;
    }
    let decks = batch_decks();
    let starts: Vec<LoadingPhase> = decks.iter().map(started).collect();
    let steps = 12 * starts.iter().map(|c| c.interval).max().unwrap();
    let first = gpu(starts.clone(), Some(steps));
    let again = gpu(starts.clone(), Some(steps));
    for (s, c) in starts.iter().enumerate() {
        let alone = gpu(vec![c.clone()], Some(steps)).remove(0);
        assert_same_state(&first[s], &again[s], &format!("sample {s}: batch vs batch again"));
        assert_same_records(&first[s], &again[s], 0.0, &format!("sample {s}: batch vs batch again"));
        assert_same_state(&first[s], &alone, &format!("sample {s}: batch vs alone"));
        assert_same_records(&first[s], &alone, 0.0, &format!("sample {s}: batch vs alone"));
    }
}

/// The acceptance check on the paper preset (4000 particles, ~1.6e6 steps):
/// sigma_yy(eps) within 1 % up to the peak, sigma_c and E within 2 %. Minutes of CPU time,
/// so ignored by default; scripts/gpu-check.sh runs it with GPU_CHECK_FULL=1.
#[test]
#[ignore = "minutes: run by scripts/gpu-check.sh with GPU_CHECK_FULL=1"]
fn paper_preset_full_run_matches_the_cpu() {
    if !gpu_or_skip() {
        return;
    }
    let d = Deck::from_toml_with_overrides(preset("paper").unwrap(), &[]).unwrap();
    let c0 = started(&d);
    let t0 = std::time::Instant::now();
    let g = gpu(vec![c0.clone()], None).remove(0);
    let t_gpu = t0.elapsed().as_secs_f64();
    let t0 = std::time::Instant::now();
    let mut cpu = c0;
    cpu.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    let t_cpu = t0.elapsed().as_secs_f64();
    let rc = cpu.finish();
    let rg = g.finish();
    let (sc, sg) = (&rc.summary, &rg.summary);
    let peak = rc.records.iter().position(|r| r.sigma_yy_contacts_pa == sc.sigma_c_pa).unwrap_or(rc.records.len() - 1);
    let mut worst: Real = 0.0;
    for (a, b) in rc.records.iter().zip(&rg.records).take(peak + 1) {
        worst = worst.max((a.sigma_yy_contacts_pa - b.sigma_yy_contacts_pa).abs() / sc.sigma_c_pa);
    }
    println!(
        "paper preset: sigma_c cpu {:.6e} gpu {:.6e} Pa; E cpu {:.6e} gpu {:.6e} Pa; breaks {} / {}; \
         curve to the peak within {worst:.3e} of sigma_c; compression wall time cpu {t_cpu:.1} s ({} threads), gpu {t_gpu:.1} s",
        sc.sigma_c_pa,
        sg.sigma_c_pa,
        sc.youngs_modulus_pa.unwrap_or(f64::NAN),
        sg.youngs_modulus_pa.unwrap_or(f64::NAN),
        rc.breaks.len(),
        rg.breaks.len(),
        rayon::current_num_threads()
    );
    assert_relative_eq!(sc.sigma_c_pa, sg.sigma_c_pa, epsilon = 0.0, max_relative = 0.02);
    assert_relative_eq!(
        sc.youngs_modulus_pa.unwrap(),
        sg.youngs_modulus_pa.unwrap(),
        epsilon = 0.0,
        max_relative = 0.02
    );
    assert!(worst <= 0.01);
}

/// The device's validity-limit stop (a low `watchdog.max_overlap_over_r_min`): the same
/// verdict as the CPU and the CPU's last good records (the CPU checking at the records
/// too); tests/gpu_emulation.rs has the same test for the host-compiled kernels.
#[test]
fn validity_limit_keeps_the_cpus_last_good_curve() {
    if !gpu_or_skip() {
        return;
    }
    let v = validity_limit_case();
    let out = compress_batch(vec![v.start], &GpuOptions::default(), &mut Quiet).unwrap();
    let (_, good) = stopped_at_validity_limit(out.results.into_iter().next().unwrap(), "the device run");
    println!("validity limit: {} good records (cpu) / {} (gpu)", v.cpu_good.records.len(), good.records.len());
    assert_same_record_series(&v.cpu_good.records, &good.records, 1e-12, "validity limit: cpu vs gpu");
    assert_eq!(good.steps, v.cpu_good.steps, "validity limit: steps");
    assert_eq!(good.system.bonds.breaks, v.cpu_good.system.bonds.breaks, "validity limit: breaks");
}

/// On a host with several GPUs (issue 8): the same batch on every device, one after the
/// other and then on all of them at once (one thread per device, as `bdem study run
/// --gpus all` does), gives device 0's results bit for bit. With one device it prints
/// "not run here" and passes.
#[test]
fn every_device_gives_the_same_results_alone_and_at_once() {
    if !gpu_or_skip() {
        return;
    }
    let n = bdem::backend::cuda::device_count().unwrap();
    if n < 2 {
        // Counted as a skip by scripts/test.sh (nothing was checked), but the reason starts
        // with "not run here": scripts/gpu-check.sh fails a row with a skipped test, and
        // one GPU is a complete machine for every other test.
        return skip::skip(&format!("not run here: {n} CUDA device (this test needs two or more)"));
    }
    println!("{n} CUDA devices");
    let decks = batch_decks();
    let starts: Vec<LoadingPhase> = decks.iter().map(started).collect();
    let steps = 6 * starts.iter().map(|c| c.interval).max().unwrap();
    let on = |device: usize| -> Vec<LoadingPhase> {
        let opts = GpuOptions { max_steps: Some(steps), device, ..GpuOptions::default() };
        let out = compress_batch(starts.clone(), &opts, &mut Quiet).unwrap();
        out.results.into_iter().map(|r| r.unwrap()).collect()
    };
    let base = on(0);
    let check = |got: &[LoadingPhase], what: &str| {
        for (s, (a, b)) in base.iter().zip(got).enumerate() {
            assert_same_state(a, b, &format!("sample {s}: device 0 vs {what}"));
            assert_same_records(a, b, 0.0, &format!("sample {s}: device 0 vs {what}"));
        }
    };
    for d in 1..n {
        check(&on(d), &format!("device {d} alone"));
    }
    let at_once: Vec<Vec<LoadingPhase>> = std::thread::scope(|s| {
        (0..n).map(|d| s.spawn(move || on(d))).collect::<Vec<_>>().into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (d, got) in at_once.iter().enumerate() {
        check(got, &format!("device {d} with all devices busy"));
    }
}

/// The run folder's loop on the CUDA engine that `bdem run --backend cuda` takes
/// (`backend::select`, `Selected::engine`, `run::compress_to_folder`): checkpoints every 7
/// records and frames every 11 between device segments give the curve, breaks and summary
/// of the run in one segment byte for byte; each frame is the CPU's frame at that step
/// byte for byte (the trajectory is the CPU's bit for bit); a run resumed on the device
/// from a checkpoint the CPU wrote gives the same breaks and, after the resume, the same
/// rows; `summary.backend` names the engine.
#[test]
fn run_folder_in_device_segments_is_byte_identical() {
    use bdem::backend::{select, BackendChoice, Requested};
    if !gpu_or_skip() {
        return;
    }
    let d = deck(&["loading.eps_max=0.02"]);
    let selected = select(Requested::Backend(BackendChoice::Cuda), None).unwrap().for_deck(&d).unwrap();
    let engine = selected.engine();
    assert!(engine.name().starts_with("cuda (") && engine.name().ends_with(", device 0)"), "{}", engine.name());
    let whole = check_run_folder_in_segments(&*engine);
    assert_eq!(whole.summary.backend, engine.name());
}
