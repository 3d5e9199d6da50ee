//! The GPU kernels (kernels/step.cu, kernels/maintain.cu and their headers) compiled as
//! host C++ and run one thread at a time (tests/emu/), driven by the same host code as
//! the device run (`gpu_batch::plan`, `run_on_host`, `gpu_batch::finish`), against the CPU
//! engine: the logic of the kernels (gather order, double buffers, canonical slots, the
//! rebuild with history, records, the early stop, break events) tested on every machine,
//! without a GPU. What only a GPU can show (the launches, the graph, the concurrency of
//! real threads, NVRTC's code) is tests/gpu_step_parity.rs.
//!
//! Expected: bit for bit the CPU's trajectory (positions, velocities, accelerations,
//! forces, histories, breaks, rebuilds), the record sums to 1e-12 relative (another
//! summation order; exactly equal in practice for one thread per block), strains, counts,
//! steps and times exactly. The emulation is sequential, so the determinism and batch
//! properties it shows are those of the algorithm; tests/gpu_step_parity.rs repeats them
//! on the device.
//!
//! Needs a C++ compiler (`g++`, or `CXX`): without one the test fails in CI (`CI` set) and
//! records a skip elsewhere (`SKIPPED <test>: ...`, tests/common/skip.rs); a compiler that
//! refuses the kernels is a failure everywhere.

#[path = "common/parity.rs"]
mod parity;
#[path = "common/skip.rs"]
mod skip;
#[path = "common/tol.rs"]
mod tol;

use bdem::backend::gpu_batch::{finish, plan, run_on_host, GpuOptions, HostKernels};
use bdem::deck::Deck;
use bdem::protocol::loading::engine::{LoadingEngine, Segment, SegmentError, SegmentTiming, Until};
use bdem::protocol::{LoadingPhase, Observer, Quiet, RunError};
use parity::{
    assert_same_record_series, assert_same_records, assert_same_state, batch_decks, check_run_folder_in_segments,
    cpu_records, deck, rebuild_heavy_deck, started, stopped_at_validity_limit, thrown_particle_case,
    validity_limit_case,
};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

/// The emulation's block and thread indices, fibers and `__shared__` variables are globals
/// of its library: one emulated launch at a time in this process.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// An emulation library: the kernels' entry points and its controls.
#[derive(Clone, Copy)]
struct Emu {
    kernels: HostKernels,
    set_reversed: unsafe extern "C" fn(u32),
    maintain_threads: unsafe extern "C" fn() -> u32,
    barriers: unsafe extern "C" fn() -> u64,
}

/// Builds tests/emu/emu.cpp with `threads` threads per maintain block and loads it; `Err`
/// with the reason to skip when there is no C++ compiler.
fn build(threads: u32) -> Result<libloading::Library, String> {
    build_with(threads, &[])
}

/// [`build`] with the tuning macros `defines` (`NAME=VALUE`, as BDEM_KERNEL_DEFINES gives
/// them to NVRTC) set. No compiler: a failure with `CI` set, else `Err` (a skip). A
/// compiler that refuses the kernels: a failure everywhere (that is what the test checks).
fn build_with(threads: u32, defines: &[&str]) -> Result<libloading::Library, String> {
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "g++".into());
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let tag: String = defines.iter().map(|d| format!("-{}", d.replace('=', "_"))).collect();
    let out = std::env::temp_dir().join(format!("bdem-emu-{}-{threads}{tag}.so", std::process::id()));
    let st = std::process::Command::new(&cxx)
        .args(["-std=c++14", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"])
        .arg(format!("-DBDEM_MAINT_THREADS={threads}"))
        .args(defines.iter().map(|d| format!("-D{d}")))
        .arg("-I")
        .arg(root.join("kernels"))
        .arg(root.join("tests/emu/emu.cpp"))
        .arg("-o")
        .arg(&out)
        .status();
    match st {
        Ok(s) if s.success() => {
            // SAFETY: a library we just built from our own sources; no initialisers that
            // matter (the fibers' stacks are allocated at load).
            let lib = unsafe { libloading::Library::new(&out) }.expect("load the emulation library");
            let _ = std::fs::remove_file(&out);
            Ok(lib)
        }
        Ok(s) => panic!("{cxx} refused the kernel emulation ({s}; defines {defines:?}): see its messages above"),
        Err(e) => {
            if std::env::var_os("CI").is_some() {
                panic!("cannot run the C++ compiler {cxx} for the kernel emulation (CI is set): {e}");
            }
            println!("cannot run the C++ compiler {cxx}: {e}");
            Err("no C++ compiler for the kernel emulation (g++, or CXX)".into())
        }
    }
}

/// The entry points of an emulation library; a missing one is a failure (the library is
/// built from this crate's tests/emu/emu.cpp).
fn entry_points(lib: &libloading::Library) -> Emu {
    fn sym<T: Copy>(lib: &libloading::Library, name: &[u8]) -> T {
        // SAFETY: the symbols of tests/emu/emu.cpp, with these exact C signatures (`Batch`
        // passed by value is `BatchPointers`, layout-checked against batch.cuh); each call
        // below gives `T` as the field's function type.
        unsafe {
            *lib.get::<T>(name).unwrap_or_else(|e| panic!("emulation symbol {:?}: {e}", String::from_utf8_lossy(name)))
        }
    }
    Emu {
        kernels: HostKernels {
            step: sym(lib, b"emu_step\0"),
            pairs: sym(lib, b"emu_pairs\0"),
            gather: sym(lib, b"emu_gather\0"),
            maintain: sym(lib, b"emu_maintain\0"),
        },
        set_reversed: sym(lib, b"emu_set_reversed\0"),
        maintain_threads: sym(lib, b"emu_maintain_threads\0"),
        barriers: sym(lib, b"emu_barriers\0"),
    }
}

/// The emulation with one thread per maintain block (exact sequential sums), built once
/// per test process.
fn kernels() -> Result<HostKernels, String> {
    static LIB: OnceLock<Result<libloading::Library, String>> = OnceLock::new();
    LIB.get_or_init(|| build(1)).as_ref().map(|l| entry_points(l).kernels).map_err(Clone::clone)
}

/// The emulation with the device's maintain block (`BDEM_MAINT_THREADS` of
/// kernels/reduce.cuh, 256): the tree reductions, the scan of the binning and the strided
/// loops of the rebuild run as on the GPU, every thread a fiber meeting the others at
/// each `__syncthreads`.
fn block_kernels() -> Result<Emu, String> {
    static LIB: OnceLock<Result<libloading::Library, String>> = OnceLock::new();
    LIB.get_or_init(|| build(DEVICE_MAINT_THREADS)).as_ref().map(entry_points).map_err(Clone::clone)
}

/// Threads per bdem_maintain block on the device (kernels/reduce.cuh).
const DEVICE_MAINT_THREADS: u32 = 256;

fn emulate(k: HostKernels, cs: Vec<LoadingPhase>, max_steps: Option<u64>) -> Vec<LoadingPhase> {
    emulate_results(k, cs, max_steps).into_iter().map(|r| r.unwrap()).collect()
}

fn emulate_results(
    k: HostKernels,
    cs: Vec<LoadingPhase>,
    max_steps: Option<u64>,
) -> Vec<Result<LoadingPhase, RunError>> {
    emulate_paused(k, cs, max_steps, None)
}

/// [`emulate_results`] with `GpuOptions::pause_after`.
fn emulate_paused(
    k: HostKernels,
    cs: Vec<LoadingPhase>,
    max_steps: Option<u64>,
    pause_after: Option<u64>,
) -> Vec<Result<LoadingPhase, RunError>> {
    emulate_with(k, cs, GpuOptions { max_steps, pause_after, pair_pass: Some(false), ..GpuOptions::default() })
}

/// The emulated device run with options `opts` (fused or the pair pass, pauses, limits).
fn emulate_with(k: HostKernels, cs: Vec<LoadingPhase>, opts: GpuOptions) -> Vec<Result<LoadingPhase, RunError>> {
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let max_steps = opts.max_steps;
    let p = plan(cs, &opts).unwrap();
    // SAFETY: `k` comes from tests/emu/emu.cpp built from this crate's kernels.
    let rb = unsafe { run_on_host(&p, k, max_steps.unwrap_or(u64::MAX)) };
    finish(p, rb)
}

/// The emulated kernels as a compression engine (the CUDA engine's segments, on the
/// host): what the study's device queue drives in the queue test below.
struct Emulated {
    k: HostKernels,
    label: String,
}

impl LoadingEngine for Emulated {
    fn name(&self) -> String {
        self.label.clone()
    }
    fn natural_segment(&self) -> Until {
        Until::End
    }
    fn last_good_is_whole(&self) -> bool {
        false
    }
    fn advance(&self, cs: Vec<LoadingPhase>, until: Until, _obs: &mut dyn Observer) -> Result<Segment, SegmentError> {
        let t0 = std::time::Instant::now();
        let pause = match until {
            Until::End => None,
            Until::Steps(n) => Some(n),
        };
        let results = emulate_paused(self.k, cs, None, pause);
        Ok(Segment { results, timing: SegmentTiming { run_s: t0.elapsed().as_secs_f64(), ..SegmentTiming::default() } })
    }
}

#[test]
fn emulated_kernels_follow_the_cpu_bit_for_bit() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let d = deck(&[]);
    let c0 = started(&d);
    // 400 record intervals (~177,000 steps, to eps ~0.04): the first bond breaks at eps
    // 0.0137, ten have broken by eps 0.037.
    let n = 400;
    let cpu = cpu_records(c0.clone(), 1 + n);
    let e = emulate(k, vec![c0.clone()], Some(n as u64 * c0.interval)).remove(0);
    println!(
        "{} steps, {} bonds broken, {} rebuilds",
        cpu.steps.compression,
        cpu.system.bonds.breaks.len(),
        cpu.system.neighbors.builds - c0.system.neighbors.builds
    );
    assert!(!cpu.system.bonds.breaks.is_empty(), "the interval must include bond breaks");
    assert!(cpu.system.neighbors.builds > c0.system.neighbors.builds + 1, "and rebuilds");
    assert_same_state(&cpu, &e, "cpu vs emulated kernels");
    assert_same_records(&cpu, &e, 1e-12, "cpu vs emulated kernels");
}

/// `rebuild_heavy_deck`, its started compression and the CPU's run over `n` record
/// intervals, which must include rebuilds and bond breaks for the comparisons to test them.
fn rebuild_heavy_cpu_run(n: usize) -> (Deck, LoadingPhase, LoadingPhase) {
    let d = rebuild_heavy_deck();
    let c0 = started(&d);
    let cpu = cpu_records(c0.clone(), 1 + n);
    assert!(cpu.system.neighbors.builds > c0.system.neighbors.builds + 4, "the interval must include rebuilds");
    assert!(cpu.system.bonds.breaks.len() >= 2, "and bond breaks");
    (d, c0, cpu)
}

/// Cundall's local damping (`damping.model = "local"`, alpha = 0.7: kernels/integrate.cuh
/// `bdem_acceleration_local`, the transcription of src/physics/damping.rs `local_force` and
/// src/physics/system.rs `evaluate`) follows the CPU bit for bit, fused and with the pair pass,
/// over 200 record intervals of the small preset (bond breaks included).
#[test]
fn emulated_local_damping_follows_the_cpu_bit_for_bit() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let d = deck(&["damping.model=local", "damping.gamma=0.7"]);
    let c0 = started(&d);
    assert_eq!(c0.system.local_damping, 0.7);
    let n = 200;
    let cpu = cpu_records(c0.clone(), 1 + n);
    for pair_pass in [false, true] {
        let opts =
            GpuOptions { max_steps: Some(n as u64 * c0.interval), pair_pass: Some(pair_pass), ..GpuOptions::default() };
        let e = emulate_with(k, vec![c0.clone()], opts).remove(0).unwrap();
        let what = if pair_pass {
            "cpu vs emulated pair pass, local damping"
        } else {
            "cpu vs emulated kernels, local damping"
        };
        assert_same_state(&cpu, &e, what);
        assert_same_records(&cpu, &e, 1e-12, what);
    }
}

/// A particle thrown far out of the grid (`thrown_particle_case`: about 30 box widths,
/// beyond the sample's cell reserve) no longer stops the device run: kernels/grid_sort.cuh
/// bins it into the border cells of a window over the box, and the run follows the CPU's
/// bit for bit (the CPU's grid covers any box up to 2^28 cells). With the kernels of
/// before (an error at a box beyond the reserve) this run stopped with `CellCapacity {
/// cells: 3312 }`.
#[test]
fn emulated_particle_thrown_far_out_of_the_grid_follows_the_cpu_bit_for_bit() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let case = thrown_particle_case();
    let e = emulate_results(k, vec![case.start], Some(case.steps))
        .remove(0)
        .expect("the emulated run ends without an error");
    assert_same_state(&case.cpu, &e, "cpu vs emulated kernels, a particle far outside the grid");
    assert_same_records(&case.cpu, &e, 1e-12, "cpu vs emulated kernels, a particle far outside the grid");
}

/// The neighbour loops of bdem_step without the prefetch of the next slot
/// (BDEM_STEP_PREFETCH=0, the other setting of the tuning knob the device benchmark
/// times) follow the CPU bit for bit too, rebuilds and breaks included.
#[test]
fn emulated_kernels_without_prefetch_follow_the_cpu_bit_for_bit() {
    tuned_kernels_follow_the_cpu(&["BDEM_STEP_PREFETCH=0"], false, "emulated kernels without prefetch");
}

/// The rebuild-heavy run (200 record intervals) on the kernels emulated with the tuning
/// macros `defines`, fused or with the pair pass: state bit for bit the CPU's, records to
/// 1e-12 (what a setting of the tuning macros must keep).
fn tuned_kernels_follow_the_cpu(defines: &[&str], pair_pass: bool, what: &str) {
    let Some(lib) = skip::or_skip(build_with(1, defines)) else { return };
    let k = entry_points(&lib).kernels;
    let n = 200;
    let (_, c0, cpu) = rebuild_heavy_cpu_run(n);
    let opts =
        GpuOptions { max_steps: Some(n as u64 * c0.interval), pair_pass: Some(pair_pass), ..GpuOptions::default() };
    let e = emulate_with(k, vec![c0.clone()], opts).remove(0).unwrap();
    assert_same_state(&cpu, &e, &format!("cpu vs {what}"));
    assert_same_records(&cpu, &e, 1e-12, &format!("cpu vs {what}"));
}

/// The pair pass (`bdem_pairs` evaluates each pair once at its lower end and stores its
/// force, `bdem_gather` sums the stored forces in the CPU's order and integrates) follows
/// the CPU bit for bit, rebuilds and breaks included, and gives exactly the fused step's
/// records: the same operations in the same order, only split over two launches.
#[test]
fn emulated_pair_pass_follows_the_cpu_bit_for_bit() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let n = 200;
    let (_, c0, cpu) = rebuild_heavy_cpu_run(n);
    let max_steps = Some(n as u64 * c0.interval);
    let run = |pair_pass| {
        let opts = GpuOptions { max_steps, pair_pass: Some(pair_pass), ..GpuOptions::default() };
        emulate_with(k, vec![c0.clone()], opts).remove(0).unwrap()
    };
    let (two, fused) = (run(true), run(false));
    assert_same_state(&cpu, &two, "cpu vs emulated pair pass");
    assert_same_records(&cpu, &two, 1e-12, "cpu vs emulated pair pass");
    assert_same_state(&fused, &two, "fused vs pair pass");
    assert_same_records(&fused, &two, 0.0, "fused vs pair pass");
}

/// The pair pass with each force stored twice, in the pair's canonical slot and its twin,
/// so that bdem_gather reads only i's own slots (BDEM_PAIRS_TWIN=1, the other setting of
/// the tuning knob the device benchmark times; the default, 0, stores it once and finds
/// it through nb_twin) follows the CPU bit for bit too, rebuilds and breaks included.
#[test]
fn emulated_pair_pass_with_twin_stores_follows_the_cpu_bit_for_bit() {
    tuned_kernels_follow_the_cpu(&["BDEM_PAIRS_TWIN=1"], true, "emulated pair pass with twin stores");
}

#[test]
fn emulated_full_run_stops_where_the_cpu_stops() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    // Unconfined, so that the early stop after the peak ends the run (the CPU's rule,
    // applied on the device by kernels/reduce.cuh).
    let d = deck(&["loading.confinement=unconfined"]);
    let c0 = started(&d);
    let mut cpu = c0.clone();
    cpu.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    let e = emulate(k, vec![c0], None).remove(0);
    assert!(cpu.done && e.done);
    println!(
        "stopped at eps {:.5} after {} steps (cpu) / eps {:.5} after {} steps (emulated)",
        cpu.records.last().unwrap().eps_yy,
        cpu.steps.compression,
        e.records.last().unwrap().eps_yy,
        e.steps.compression
    );
    assert_same_state(&cpu, &e, "full run");
    assert_same_records(&cpu, &e, 1e-12, "full run");
    assert_eq!(cpu.peak.to_bits(), e.peak.to_bits(), "peak");
}

/// The diametral test (a disc of about 130 particles cut from the small preset's packing,
/// D = the box width) runs on the emulated kernels exactly as on the CPU, to its stop
/// after the peak: the kernels read the plan's span D for the platen stress
/// (`SampleParams::span`) and nothing else of the test. The results made of the records
/// (`summary.json`'s `diametral` section) are then equal too.
#[test]
fn emulated_diametral_test_follows_the_cpu_bit_for_bit() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let d = deck(&["loading.test=diametral"]);
    let c0 = started(&d);
    let mut cpu = c0.clone();
    cpu.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    let e = emulate(k, vec![c0], None).remove(0);
    assert!(cpu.done && e.done);
    assert!(cpu.system.bonds.breaks.len() > 5, "the run includes bond breaks");
    assert_same_state(&cpu, &e, "diametral test");
    assert_same_records(&cpu, &e, 1e-12, "diametral test");
    let (rc, re) = (cpu.finish(), e.finish());
    let (dc, de) = (rc.summary.diametral.unwrap(), re.summary.diametral.unwrap());
    println!(
        "F_peak cpu {:e} N emulated {:e} N, {} particles in the disc, first breaks {} / {}",
        dc.peak_force_n,
        de.peak_force_n,
        dc.n_particles_in_disc,
        dc.first_breaks.len(),
        de.first_breaks.len()
    );
    assert_eq!(dc.first_breaks, de.first_breaks, "first breaks");
    assert_eq!(dc.broken_in_loading, de.broken_in_loading, "breaks by mode");
    assert!(tol::rel_to_larger(dc.peak_force_n, de.peak_force_n) <= 1e-12, "peak force");
}

#[test]
fn emulated_batch_equals_each_sample_alone() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let decks = batch_decks();
    let starts: Vec<LoadingPhase> = decks.iter().map(started).collect();
    let steps = 6 * starts.iter().map(|c| c.interval).max().unwrap();
    let batch = emulate(k, starts.clone(), Some(steps));
    for (s, c) in starts.iter().enumerate() {
        let alone = emulate(k, vec![c.clone()], Some(steps)).remove(0);
        assert_same_state(&batch[s], &alone, &format!("sample {s}: batch vs alone"));
        assert_same_records(&batch[s], &alone, 0.0, &format!("sample {s}: batch vs alone"));
    }
}

/// A sample that reaches the contact law's validity limit (a low
/// `watchdog.max_overlap_over_r_min`) stops on the device with the same verdict as on the
/// CPU (validity limit, not a blow-up) and returns the curve up to its last good record:
/// the CPU's last good records, bit for bit (the device checks at records; the CPU every
/// `watchdog.check_every_steps` steps, set to the record interval here, so that both keep
/// the records before the one at which the overlap first exceeds the limit).
#[test]
fn emulated_validity_limit_keeps_the_cpus_last_good_curve() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let v = validity_limit_case();
    let (what, good) = stopped_at_validity_limit(emulate_results(k, vec![v.start], None).remove(0), "the emulated run");
    println!(
        "validity limit at step {} (cpu) / {} (emulated); {} good records each",
        v.cpu_what.step,
        what.step,
        good.records.len()
    );
    assert!(what.to_string().contains("not a numerical blow-up"), "{what}");
    assert!(good.records.len() > 10, "a curve is kept");
    assert_same_record_series(&v.cpu_good.records, &good.records, 1e-12, "validity limit: cpu vs emulated");
    // The step count and the breaks are those of the last good record too (what the
    // study's table reports: steps_total, broken_tension, broken_shear).
    assert_eq!(good.steps, v.cpu_good.steps, "validity limit: steps");
    assert_eq!(good.system.bonds.breaks, v.cpu_good.system.bonds.breaks, "validity limit: breaks");
}

/// The study's device queue (`device_queue::run_jobs_queued`, what `run_jobs_cuda` runs
/// on the devices) over the emulated kernels, with two workers holding two compressions
/// each, chunks of one, and segments of one record interval (`every` = 0, as with
/// `BDEM_STUDY_CHECKPOINT_S` = 0) that write each run's checkpoint. The runs have unequal
/// lengths (eps_max 0.004 to 0.008), so the workers take up new runs while others go on:
/// every job is reported exactly once, labelled with the worker that ran it, and its curve
/// is the CPU run's (`runner::run_job_cpu` without a checkpoint) bit for bit in strains
/// and steps, stresses to 1e-12, whatever shared its segments. Each job's last checkpoint
/// (the state before its last segment, as a study killed then would have left it) taken
/// up by the CPU (`run_job_cpu` resumes from it) gives the same curve again.
#[test]
fn study_queue_over_two_emulated_workers_matches_the_cpu() {
    use bdem::study::device_queue::{run_jobs_queued, QueueShape};
    use bdem::study::runner::{run_job_cpu, Job};
    let Some(k) = skip::or_skip(kernels()) else { return };
    let ck = std::env::temp_dir().join(format!("bdem-emu-ck-{}", std::process::id()));
    std::fs::create_dir_all(&ck).unwrap();
    let decks: Vec<Deck> = (0..5)
        .map(|s| {
            let eps_max = format!("loading.eps_max={}", [0.008, 0.004, 0.006, 0.005, 0.007][s]);
            deck(&[&format!("sample.seed={}", 21 + s), &eps_max, "contact.mu=0.3"])
        })
        .collect();
    let jobs: Vec<Job> = decks
        .iter()
        .enumerate()
        .map(|(i, d)| Job {
            id: format!("j{i}"),
            index: i,
            deck: d.clone(),
            frames: None,
            checkpoint: Some(ck.join(format!("j{i}.bin"))),
        })
        .collect();
    let workers = ["emu-a".to_string(), "emu-b".to_string()];
    let got = std::sync::Mutex::new(Vec::new());
    let timings = std::sync::Mutex::new(Vec::new());
    let shape = QueueShape { capacity: 2, chunk: 1, every: std::time::Duration::ZERO };
    let engines: Vec<Emulated> = workers.iter().map(|w| Emulated { k, label: w.clone() }).collect();
    let engines: Vec<&dyn LoadingEngine> = engines.iter().map(|e| e as &dyn LoadingEngine).collect();
    run_jobs_queued(
        &jobs,
        &engines,
        shape,
        &|job, r, _wall| got.lock().unwrap().push((job.index, r.map_err(|e| e.to_string()))),
        &|t| timings.lock().unwrap().push(t),
        &std::sync::atomic::AtomicBool::new(false),
    );
    // One timing per segment, labelled by its worker, never above the capacity; every
    // chunk's preparation counted once (five chunks of one); segments of two, so the
    // workers held two runs at once.
    let timings = timings.into_inner().unwrap();
    for t in &timings {
        assert!(workers.contains(&t.worker) && t.run_s > 0.0 && (1..=2).contains(&t.samples), "{t:?}");
    }
    assert_eq!(timings.iter().filter(|t| t.prep_s > 0.0).count(), 5, "each chunk's preparation once");
    assert!(timings.iter().any(|t| t.samples == 2), "the workers held two runs at once");
    let mut got = got.into_inner().unwrap();
    got.sort_by_key(|g| g.0);
    assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4], "each job once");
    let mut steps = 0;
    for (i, r) in got {
        let r = r.unwrap_or_else(|e| panic!("job {i}: {e}"));
        assert!(workers.contains(&r.summary.backend), "{}", r.summary.backend);
        let cpu = run_job_cpu(&Job { checkpoint: None, ..jobs[i].clone() }).unwrap();
        assert_same_record_series(&cpu.records, &r.records, 1e-12, &format!("job {i}: cpu vs queued emulation"));
        assert_eq!(cpu.summary.final_eps_yy, r.summary.final_eps_yy, "job {i}: final strain");
        let (_, last) = bdem::checkpoint::read(jobs[i].checkpoint.as_ref().unwrap()).unwrap();
        assert!(
            last.records.len() + 1 == cpu.records.len(),
            "job {i}: the last checkpoint is one interval before the end"
        );
        let resumed = run_job_cpu(&jobs[i]).unwrap();
        assert_same_record_series(&cpu.records, &resumed.records, 1e-12, &format!("job {i}: cpu vs resumed"));
        // sigma_c is a record's stress: the same rounding bound, on the series' scale.
        let scale = cpu.records.iter().map(|x| x.sigma_yy_contacts_pa.abs()).fold(0.0, f64::max);
        assert!(
            approx::abs_diff_eq!(r.summary.sigma_c_pa, cpu.summary.sigma_c_pa, epsilon = 1e-12 * scale),
            "job {i}: sigma_c {:e} vs {:e} (1e-12 of the series' largest |sigma_yy| {scale:e})",
            r.summary.sigma_c_pa,
            cpu.summary.sigma_c_pa
        );
        assert!(cpu.summary.final_eps_yy >= 0.004 && cpu.summary.sigma_c_pa > 1e6, "job {i}: the sample was loaded");
        steps += cpu.records.len();
    }
    // Segments of one record interval: as many sample-segments as records after the first.
    let sample_segments: usize = timings.iter().map(|t| t.samples).sum();
    assert_eq!(sample_segments + 5, steps, "one segment per record interval and run");
    let _ = std::fs::remove_dir_all(&ck);
}

/// The maintain kernel with the device's 256 threads per block (the record's tree
/// reduction, the binning's bounding-box reduction and scan, the rebuild's strided loops,
/// all meeting at `__syncthreads`), threads run in order and reversed: the trajectory is
/// the CPU's bit for bit in both (positions, velocities, forces, lists with histories,
/// breaks, rebuilds), the records within 1e-12 of the CPU's (the tree adds in another
/// order than the CPU's serial sum) and identical between the two orders (the tree's order
/// is fixed, whatever order the threads run in). A kernel that read another thread's write
/// without a barrier between them would differ between the orders. The deck is
/// `rebuild_heavy_deck` (8800 steps with 54 rebuilds and 4 bond breaks); its device twin
/// is tests/gpu_step_parity.rs `many_rebuilds_match_the_cpu_bit_for_bit`.
#[test]
fn emulated_blocks_of_device_size_in_either_thread_order_follow_the_cpu() {
    let Some(emu) = skip::or_skip(block_kernels()) else { return };
    // SAFETY: entry points of the library built from tests/emu/emu.cpp.
    assert_eq!(unsafe { (emu.maintain_threads)() }, DEVICE_MAINT_THREADS);
    let d = rebuild_heavy_deck();
    let c0 = started(&d);
    let n = 200;
    let cpu = cpu_records(c0.clone(), 1 + n);
    let rebuilds = cpu.system.neighbors.builds - c0.system.neighbors.builds;
    println!(
        "{} steps, {} bonds broken, {rebuilds} rebuilds (cpu)",
        cpu.steps.compression,
        cpu.system.bonds.breaks.len()
    );
    assert!(rebuilds >= 5, "the interval must include rebuilds: {rebuilds}");
    assert!(cpu.system.bonds.breaks.len() >= 2, "and bond breaks");
    let mut runs = Vec::new();
    // In order, reversed, and reversed with the pair pass (whose two kernels have no
    // barrier: no thread reads what another writes in the same launch).
    for (reversed, pair_pass) in [(0u32, false), (1, false), (1, true)] {
        let b0 = unsafe { (emu.barriers)() };
        let e = {
            let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
            // SAFETY: as above; the order holds for the launches of this run only.
            unsafe { (emu.set_reversed)(reversed) };
            let opts = GpuOptions {
                max_steps: Some(n as u64 * c0.interval),
                pair_pass: Some(pair_pass),
                ..GpuOptions::default()
            };
            let p = plan(vec![c0.clone()], &opts).unwrap();
            // SAFETY: the kernels of tests/emu/emu.cpp built from this crate's kernels/.
            let rb = unsafe { run_on_host(&p, emu.kernels, n as u64 * c0.interval) };
            unsafe { (emu.set_reversed)(0) };
            finish(p, rb).remove(0).unwrap()
        };
        let barriers = unsafe { (emu.barriers)() } - b0;
        println!(
            "{} threads per block, {}{}: {} steps, {rebuilds} rebuilds, {} records, {barriers} barrier calls",
            DEVICE_MAINT_THREADS,
            if reversed == 1 { "reversed" } else { "in order" },
            if pair_pass { ", pair pass" } else { "" },
            e.steps.compression,
            e.records.len()
        );
        // Every step meets at least three times (kernels/maintain.cu), every thread.
        assert!(barriers >= 3 * DEVICE_MAINT_THREADS as u64 * e.steps.compression, "{barriers} barrier calls");
        assert_same_state(&cpu, &e, "cpu vs 256-thread blocks");
        assert_same_records(&cpu, &e, 1e-12, "cpu vs 256-thread blocks");
        runs.push(e);
    }
    assert_same_records(&runs[0], &runs[1], 0.0, "threads in order vs reversed");
    assert_same_records(&runs[0], &runs[2], 0.0, "fused vs the pair pass, reversed");
}

/// A batch of samples of different sizes (200, 300 and 350 material particles, so the
/// samples' particle ranges, slot ranges and cell grids all start at uneven offsets),
/// fused and through the pair pass (twin stores on and off): each sample equals itself
/// run alone fused, bit for bit, over 20 record intervals.
#[test]
fn emulated_batch_of_unequal_samples_equals_each_alone_fused_and_paired() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let decks = [
        deck(&["sample.seed=21", "sample.n_particles=200"]),
        deck(&["sample.seed=22", "contact.d_crit_over_r_max=0.03", "contact.mu=0.3"]),
        deck(&["sample.seed=23", "sample.n_particles=350", "contact.k_t_over_k_r=0.1", "contact.mu=0.0"]),
    ];
    let starts: Vec<LoadingPhase> = decks.iter().map(started).collect();
    let sizes: Vec<usize> = starts.iter().map(|c| c.system.particles.len()).collect();
    assert!(sizes[0] < sizes[1] && sizes[1] < sizes[2], "sizes {sizes:?}");
    let steps = 20 * starts.iter().map(|c| c.interval).max().unwrap();
    let alone: Vec<LoadingPhase> = starts.iter().map(|c| emulate(k, vec![c.clone()], Some(steps)).remove(0)).collect();
    // The twin-store macro changes the pair pass only: the fused step is run once.
    let twin_on = build_with(1, &["BDEM_PAIRS_TWIN=1"]).expect("the emulation builds");
    let k_twin_on = entry_points(&twin_on).kernels;
    for (k, pair_pass, what) in [
        (k, false, "fused"),
        (k, true, "pair pass, no twin stores (the default)"),
        (k_twin_on, true, "pair pass, BDEM_PAIRS_TWIN=1"),
    ] {
        let opts = GpuOptions { max_steps: Some(steps), pair_pass: Some(pair_pass), ..GpuOptions::default() };
        let batch = emulate_with(k, starts.clone(), opts);
        for (s, (b, a)) in batch.iter().zip(&alone).enumerate() {
            let what = format!("sample {s} of {sizes:?}, {what}: batch vs alone fused");
            let b = b.as_ref().unwrap_or_else(|e| panic!("{what}: {e}"));
            assert!(b.records.len() > 10, "{what}: {} records", b.records.len());
            assert_same_state(b, a, &what);
            assert_same_records(b, a, 0.0, &what);
        }
    }
}

/// A batch of three rebuild-heavy samples whose bonds break during the same run (weak
/// bonds, d_crit = 0.01 R_max, so that each sample breaks several while the others run on):
/// each sample, fused and through the pair pass, follows its own CPU run bit for bit
/// (state, pair lists and histories, the break list), the records to 1e-12 relative (the
/// tolerance of the single-sample comparisons above: the tree reduction of the stresses
/// adds in another order). A break in one sample must leave the others' slots, histories
/// and records untouched; the single-sample tests cannot show that.
#[test]
fn emulated_batch_with_breaks_in_every_sample_follows_each_cpu_run() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    let decks: Vec<Deck> = [("31", "0.3"), ("32", "0.0"), ("34", "0.5")]
        .iter()
        .map(|(seed, mu)| {
            let (seed, mu) = (format!("sample.seed={seed}"), format!("contact.mu={mu}"));
            deck(&[
                "neighbor.skin_over_r_min=0.05",
                "loading.wall_speed_m_per_s=2",
                "contact.d_crit_over_r_max=0.01",
                &seed,
                &mu,
            ])
        })
        .collect();
    let starts: Vec<LoadingPhase> = decks.iter().map(started).collect();
    let interval = starts[0].interval;
    println!("intervals {:?}", starts.iter().map(|c| c.interval).collect::<Vec<_>>());
    assert!(starts.iter().all(|c| c.interval == interval), "one record interval for all three");
    let n = 120;
    let cpus: Vec<LoadingPhase> = starts.iter().map(|c| cpu_records(c.clone(), 1 + n)).collect();
    for (s, (c0, cpu)) in starts.iter().zip(&cpus).enumerate() {
        let broken = cpu.system.bonds.breaks.len() - c0.system.bonds.breaks.len();
        println!("sample {s}: {broken} bonds broken, {} rebuilds (cpu)", cpu.system.neighbors.builds);
        assert!(broken >= 2, "sample {s}: the interval must include bond breaks, {broken} broke");
    }
    let first_break = |c: &LoadingPhase| c.system.bonds.breaks.iter().map(|b| b.step).find(|&t| t > 0);
    let firsts: Vec<Option<u64>> = cpus.iter().map(first_break).collect();
    assert!(firsts[0] != firsts[1] || firsts[1] != firsts[2], "the samples' first breaks all at one step: {firsts:?}");
    for pair_pass in [false, true] {
        let opts =
            GpuOptions { max_steps: Some(n as u64 * interval), pair_pass: Some(pair_pass), ..GpuOptions::default() };
        let batch = emulate_with(k, starts.clone(), opts);
        for (s, (b, cpu)) in batch.iter().zip(&cpus).enumerate() {
            let what = format!("sample {s}, pair pass {pair_pass}: batch vs its cpu run");
            let b = b.as_ref().unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_same_state(cpu, b, &what);
            assert_same_records(cpu, b, 1e-12, &what);
        }
    }
}

/// The run folder's loop (`run::compress_to_folder`, what `bdem run --backend cuda`
/// runs) over the emulated CUDA engine: checkpoints every 7 records and frames every 11
/// between device segments give the curve, breaks and summary of the run in one segment
/// byte for byte, each frame is the CPU's frame at that step byte for byte (the same
/// trajectory, bit for bit), and a run resumed on the emulated engine from a checkpoint the
/// CPU wrote writes the same rows from there on and the same breaks.
#[test]
fn run_folder_in_device_segments_is_byte_identical() {
    let Some(k) = skip::or_skip(kernels()) else { return };
    check_run_folder_in_segments(&Emulated { k, label: "emu".into() });
}

/// The device queue stopped (`runner::run_jobs_until`, Ctrl-C in Python) after its first
/// finished run: it returns after the segment under way, with the runs still going
/// checkpointed; run again, it takes them up from their checkpoints and every job's curve
/// is the one of the queue that never stopped, bit for bit (the same emulated engine).
#[test]
fn stopped_study_queue_resumes_from_its_checkpoints() {
    use bdem::study::device_queue::{run_jobs_queued, QueueShape};
    use bdem::study::runner::Job;
    use std::sync::atomic::{AtomicBool, Ordering};
    let Some(k) = skip::or_skip(kernels()) else { return };
    let ck = tempfile::tempdir().unwrap();
    let jobs: Vec<Job> = (0..4)
        .map(|i| Job {
            id: format!("j{i}"),
            index: i,
            deck: deck(&[
                &format!("sample.seed={}", 31 + i),
                &format!("loading.eps_max={}", [0.003, 0.006, 0.006, 0.006][i]),
            ]),
            frames: None,
            checkpoint: Some(ck.path().join(format!("j{i}.bin"))),
        })
        .collect();
    let emu = Emulated { k, label: "emu".into() };
    let engines: Vec<&dyn LoadingEngine> = vec![&emu];
    let shape = QueueShape { capacity: 2, chunk: 1, every: std::time::Duration::ZERO };
    let run = |jobs: &[Job], stop_after: Option<usize>| {
        let got = Mutex::new(Vec::new());
        let stop = AtomicBool::new(false);
        run_jobs_queued(
            jobs,
            &engines,
            shape,
            &|job, r, _| {
                let mut g = got.lock().unwrap();
                g.push((job.index, r.unwrap().records));
                if stop_after.is_some_and(|n| g.len() >= n) {
                    stop.store(true, Ordering::Relaxed);
                }
            },
            &|_| {},
            &stop,
        );
        got.into_inner().unwrap()
    };
    let whole = {
        let plain: Vec<Job> = jobs.iter().map(|j| Job { checkpoint: None, ..j.clone() }).collect();
        let mut w = run(&plain, None);
        w.sort_by_key(|g| g.0);
        w
    };
    assert_eq!(whole.len(), 4);
    let first = run(&jobs, Some(1));
    assert!(first.len() < 4, "stopped before every job: {} reported", first.len());
    let done: Vec<usize> = first.iter().map(|g| g.0).collect();
    let rest: Vec<Job> = jobs.iter().filter(|j| !done.contains(&j.index)).cloned().collect();
    assert!(rest.iter().any(|j| j.checkpoint.as_ref().unwrap().exists()), "a run under way was checkpointed");
    let mut all = first;
    all.extend(run(&rest, None));
    all.sort_by_key(|g| g.0);
    assert_eq!(all.iter().map(|g| g.0).collect::<Vec<_>>(), vec![0, 1, 2, 3]);
    for ((i, a), (_, b)) in whole.iter().zip(&all) {
        assert_same_record_series(a, b, 0.0, &format!("job {i}: stopped and resumed vs never stopped"));
    }
}
