//! `bdem study` end to end on tiny studies: resume after SIGKILL (nothing lost, nothing
//! run twice, the same numbers), shards merged to the same table as one run, the Slurm
//! script's job files run by hand, the device-call scripts (gpu-study.sh, study-collect.sh)
//! over two "calls" on the CPU, refusals of bad input with their messages.
//!
//! The tiny study: the paper study at 200 particles, d_crit in {0.03, 0.07}, k_t = k_r,
//! mu = 0, 4 realizations, compression to eps = 0.05: 8 runs of about 1.5 s each on one
//! core.

#[path = "common/study_dir.rs"]
mod study_dir;
use study_dir::complete_runs;

use bdem::study::results::ResultsTable;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const TINY: &[&str] = &[
    "paper",
    "--particles",
    "200",
    "--realizations",
    "4",
    "--subset",
    "d_crit=0.03,0.07",
    "--subset",
    "k_t=1",
    "--subset",
    "mu=0",
    "--set",
    "loading.eps_max=0.05",
];
const TINY_RUNS: usize = 8;

fn bdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bdem"))
}

fn run_study(out: &Path, extra: &[&str]) -> Output {
    bdem()
        .args(["study", "run"])
        .args(TINY)
        .args(["--out", out.to_str().unwrap(), "--quiet"])
        .args(extra)
        .output()
        .expect("bdem runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// results.csv with its wall_s column zeroed (the only column that differs between two
/// executions of the same runs), read and written back through its record: the text
/// compares the other columns byte for byte.
fn table_without_wall_time(dir: &Path) -> String {
    let mut t = ResultsTable::read(&dir.join("results.csv")).expect("results.csv");
    for r in &mut t.rows {
        r.wall_s = 0.0;
    }
    t.to_csv()
}

/// The tiny study run once, uninterrupted, with 2 threads.
fn reference() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("ref");
        let o = run_study(&out, &["--threads", "2"]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        (d, out)
    })
    .1
}

/// The tiny study on one thread into `out`, quiet, with extra environment `env`.
fn spawn_tiny(out: &Path, env: &[(&str, &str)]) -> std::process::Child {
    bdem()
        .args(["study", "run"])
        .args(TINY)
        .args(["--out", out.to_str().unwrap(), "--quiet", "--threads", "1"])
        .envs(env.iter().copied())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

/// Polls `found` until it gives a value (within 120 s, the study still running), then
/// kills the study with SIGKILL and returns the value.
fn kill_once<T>(child: &mut std::process::Child, what: &str, mut found: impl FnMut() -> Option<T>) -> T {
    let t0 = Instant::now();
    let value = loop {
        if let Some(v) = found() {
            break v;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no {what} in 120 s");
        if let Some(st) = child.try_wait().unwrap() {
            panic!("the study ended ({st}) before it could be killed");
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    value
}

/// Killed with SIGKILL after two runs are complete, the study resumes: the complete runs
/// are not run again (their result.json bytes are unchanged and the second session plans
/// only the rest), the rest are run, and the table equals the uninterrupted study's.
#[test]
fn killed_study_resumes_without_losing_or_repeating_runs() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s");
    let mut child = spawn_tiny(&out, &[]);
    kill_once(&mut child, "two runs complete", || (complete_runs(&out).len() >= 2).then_some(()));
    let before = complete_runs(&out);
    assert!(before.len() < TINY_RUNS, "every run finished before the kill: the test proves nothing");
    let bytes: Vec<Vec<u8>> =
        before.iter().map(|id| std::fs::read(out.join("runs").join(id).join("result.json")).unwrap()).collect();
    // No temporary file survives as a result: every result.json parses.
    for b in &bytes {
        serde_json::from_slice::<serde_json::Value>(b).expect("a whole result.json");
    }

    // Resume: the study is taken from the folder (no options).
    let o = bdem().args(["study", "run", "--out", out.to_str().unwrap(), "--threads", "2"]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    let want = format!(
        "{} complete, 0 failed (kept; --retry-failed runs them again), {} to run",
        before.len(),
        TINY_RUNS - before.len()
    );
    assert!(err.contains(&want), "expected `{want}` in:\n{err}");
    assert_eq!(complete_runs(&out).len(), TINY_RUNS);
    for (id, b) in before.iter().zip(&bytes) {
        assert_eq!(&std::fs::read(out.join("runs").join(id).join("result.json")).unwrap(), b, "{id} was run again");
    }
    // Two sessions: the first (killed) and the resume, which planned only the rest. (The
    // kill may leave a session record's temporary `.<id>.json.tmp`, which the store
    // ignores: only `*.json` files are sessions.)
    let sessions: Vec<serde_json::Value> = std::fs::read_dir(out.join("sessions"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
        .collect();
    assert_eq!(sessions.len(), 2);
    assert!(sessions
        .iter()
        .any(|s| s["runs_planned"] == TINY_RUNS - before.len() && s["runs_done"] == TINY_RUNS - before.len()));
    assert_eq!(table_without_wall_time(&out), table_without_wall_time(reference()));

    // A third call has nothing to do.
    let o = bdem().args(["study", "run", "--out", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success());
    assert!(text(&o.stderr)
        .contains(&format!("{TINY_RUNS} complete, 0 failed (kept; --retry-failed runs them again), 0 to run")));
    let o = bdem().args(["study", "status", out.to_str().unwrap()]).output().unwrap();
    assert!(
        text(&o.stdout).contains(&format!("{TINY_RUNS} of {TINY_RUNS} runs complete (100.0 %), 0 failed, 0 pending")),
        "{}",
        text(&o.stdout)
    );
}

/// A run killed while it runs goes on from its checkpoint: with
/// `BDEM_STUDY_CHECKPOINT_S=0` (a checkpoint at every record) the study is killed once a
/// run has a checkpoint and no result; the resumed study takes that run up at the
/// checkpoint's step or later (its summary.json says `resumed_from_step`), removes the
/// checkpoint when the run is stored, and its table equals the uninterrupted study's, to
/// the byte (the CPU engine is deterministic and a checkpoint holds the whole state).
#[test]
fn a_run_killed_mid_way_goes_on_from_its_checkpoint() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s");
    let mut child = spawn_tiny(&out, &[("BDEM_STUDY_CHECKPOINT_S", "0")]);
    let in_progress = |out: &Path| -> Option<(String, u64)> {
        for e in std::fs::read_dir(out.join("runs")).ok()?.flatten() {
            let (ck, done) = (e.path().join("checkpoint.bin"), e.path().join("result.json"));
            if ck.is_file() && !done.exists() {
                if let Ok((_, c)) = bdem::checkpoint::read(&ck) {
                    if c.steps.compression > 0 {
                        return Some((e.file_name().to_string_lossy().into_owned(), c.steps.compression));
                    }
                }
            }
        }
        None
    };
    let (id, step) = kill_once(&mut child, "a checkpoint of a running run", || in_progress(&out));
    assert!(!out.join("runs").join(&id).join("result.json").exists(), "{id} finished before the kill");
    let o = bdem().args(["study", "status", out.to_str().unwrap()]).output().unwrap();
    let st = text(&o.stdout);
    assert!(st.contains(&format!("pending: {id} (checkpoint at compression step")), "{st}");
    let o = bdem().args(["study", "status", out.to_str().unwrap(), "--counts"]).output().unwrap();
    let n: Vec<usize> = text(&o.stdout).split_whitespace().map(|w| w.parse().unwrap()).collect();
    assert_eq!(n.len(), 4, "{:?}", text(&o.stdout));
    assert!(n[0] == complete_runs(&out).len() && n[1] == TINY_RUNS && n[2] == 0 && n[3] >= 1, "{n:?}");
    assert_eq!(n[0] + n[3], TINY_RUNS);

    let o = bdem().args(["study", "run", "--out", out.to_str().unwrap(), "--threads", "2"]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(complete_runs(&out).len(), TINY_RUNS);
    let run = out.join("runs").join(&id);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let resumed = summary["resumed_from_step"].as_u64().unwrap_or_else(|| panic!("{id} was not resumed: {summary}"));
    assert!(resumed >= step, "{id} resumed at step {resumed}, before its checkpoint's {step}");
    assert!(!run.join("checkpoint.bin").exists(), "the checkpoint of a stored run is removed");
    assert_eq!(table_without_wall_time(&out), table_without_wall_time(reference()));
    for e in std::fs::read_dir(out.join("runs")).unwrap().flatten() {
        assert!(!e.path().join("checkpoint.bin").exists(), "{:?} keeps a checkpoint", e.path());
    }
}

/// Two shards run into their own folders and merged give the table of the whole study;
/// each shard ran its share only.
#[test]
fn shards_merge_to_the_whole_study() {
    let d = tempfile::tempdir().unwrap();
    let (a, b, m) = (d.path().join("a"), d.path().join("b"), d.path().join("m"));
    for (dir, s) in [(&a, "1/2"), (&b, "2/2")] {
        let o = run_study(dir, &["--shard", s, "--threads", "1"]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        assert_eq!(complete_runs(dir).len(), TINY_RUNS / 2);
        assert!(!dir.join("results.csv").exists(), "a shard builds no table");
        let o = bdem().args(["study", "status", dir.to_str().unwrap(), "--shard", s]).output().unwrap();
        assert!(text(&o.stdout).contains("4 of 4 runs complete"), "{}", text(&o.stdout));
        // The same counts for scripts: complete, planned, failed, pending.
        let o = bdem().args(["study", "status", dir.to_str().unwrap(), "--shard", s, "--counts"]).output().unwrap();
        assert_eq!(text(&o.stdout), "4 4 0 0\n");
    }
    let o = bdem()
        .args(["study", "merge", m.to_str().unwrap(), a.to_str().unwrap(), b.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("8/8 runs complete (0 failed, 0 missing)"), "{}", text(&o.stdout));
    assert_eq!(table_without_wall_time(&m), table_without_wall_time(reference()));
    assert!(m.join("report.md").exists() && m.join("figures/fig3a.png").exists());
    // Merging again copies nothing.
    let o = bdem().args(["study", "merge", m.to_str().unwrap(), a.to_str().unwrap()]).output().unwrap();
    assert!(text(&o.stderr).contains("0 runs copied, 4 already in"), "{}", text(&o.stderr));
}

/// scripts/slurm-study.sh with a stand-in `sbatch`: the array job file, run by hand for
/// each task as Slurm would, and the merge job file give the whole study; submitted again,
/// only the merge goes.
#[test]
fn slurm_script_job_files_run_the_study() {
    let d = tempfile::tempdir().unwrap();
    let bin = d.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let log = d.path().join("sbatch.log");
    let fake = format!("#!/usr/bin/env bash\necho \"$@\" >> {}\necho 4242\n", log.display());
    std::fs::write(bin.join("sbatch"), fake).unwrap();
    // And a stand-in `squeue` that finds no job queued (the resubmission asks).
    std::fs::write(bin.join("squeue"), "#!/usr/bin/env bash\nexit 0\n").unwrap();
    Command::new("chmod")
        .args(["+x", bin.join("sbatch").to_str().unwrap(), bin.join("squeue").to_str().unwrap()])
        .status()
        .unwrap();
    let out = d.path().join("slurm");
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let mut args = vec!["-n", "3", "-c", "1", "-o", out.to_str().unwrap(), "-b", env!("CARGO_BIN_EXE_bdem"), "--"];
    args.extend_from_slice(TINY);
    let o = script("slurm-study.sh", &args, &[("PATH", &path)]);
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
    assert!(text(&o.stdout).contains("submitted array job 4242 (3 shards)"), "{}", text(&o.stdout));
    let calls = std::fs::read_to_string(&log).unwrap();
    assert!(calls.contains("--dependency=afterany:4242"), "{calls}");
    let shard = std::fs::read_to_string(out.join("slurm/shard.sbatch")).unwrap();
    assert!(shard.contains("#SBATCH --array=1-3"), "{shard}");
    for i in 1..=3 {
        let o = Command::new("bash")
            .arg(out.join("slurm/shard.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .output()
            .unwrap();
        assert!(o.status.success(), "task {i}: {}", text(&o.stderr));
    }
    let o = Command::new("bash").arg(out.join("slurm/merge.sbatch")).output().unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(table_without_wall_time(&out.join("merged")), table_without_wall_time(reference()));
    // The same command again: every shard is complete, so only the merge is submitted; another
    // shard count for the folder is refused (tests/slurm_live.rs does the rest on Slurm).
    let o = script("slurm-study.sh", &args, &[("PATH", &path)]);
    assert!(
        text(&o.stdout).contains("every shard is complete: submitted the merge job 4242 alone"),
        "{}",
        text(&o.stdout)
    );
    args[1] = "2";
    let o = script("slurm-study.sh", &args, &[("PATH", &path)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("resubmit with the same -n and study, or give another -o"), "{}", text(&o.stderr));
    // Bad input to the script.
    let o = script("slurm-study.sh", &["-n", "0", "--", "paper"], &[("PATH", &path)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("-n 0: need an integer >= 1"), "{}", text(&o.stderr));
}

/// `sh` (a script under scripts/) with `args`, the extra environment `env`, bdem as its
/// binary (BDEM_BIN) and the CPU as the backend of the GPU study script.
fn script(sh: &str, args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts").join(sh))
        .args(args)
        .env("BDEM_BIN", env!("CARGO_BIN_EXE_bdem"))
        .env("GPU_STUDY_BACKEND", "cpu")
        .envs(env.iter().copied())
        .output()
        .unwrap()
}

/// The device-call flow on the CPU: scripts/gpu-study.sh runs shards into archives,
/// scripts/study-collect.sh keeps them in a store, a second "call" resumes from the store
/// (passing over the shard already done), and the collect of its archive merges the study
/// to the same table as one uninterrupted run. Bad archives and a too-short deadline are
/// refused without touching the store.
#[test]
fn device_call_scripts_run_the_study_over_calls() {
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_str().unwrap().to_string();
    let (store, bdem_bin) = (p("store/shards"), env!("CARGO_BIN_EXE_bdem"));
    let deadline =
        (std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs() + 900).to_string();
    let study = |i: &[&str], out: &str, env: &[(&str, &str)]| {
        let mut a = vec![deadline.as_str(), "2"];
        a.extend_from_slice(i);
        a.push("--");
        a.extend_from_slice(TINY);
        let mut e = vec![("OUT", out)];
        e.extend_from_slice(env);
        script("gpu-study.sh", &a, &e)
    };
    let collect = |from: &str| script("study-collect.sh", &["-s", &store, "-b", bdem_bin, from], &[]);

    // No time for a shard: nothing is started.
    let o = study(&["1"], &p("call0"), &[("GPU_STUDY_MIN_S", "100000")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stdout).contains("shard 1/2 and those after it not started"), "{}", text(&o.stdout));
    assert!(!d.path().join("call0/shard-1-of-2.tar.gz").exists());

    let (call1, call2) = (p("call1"), p("call2"));
    let o = study(&["1"], &call1, &[]);
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
    let o = collect(&call1);
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("shard 1/2: stored from") && out.contains("(4 of 4 runs complete)"), "{out}");
    assert!(out.contains("shard 2/2: not run") && out.contains("to run: shards 2 of 2"), "{out}");
    assert!(!d.path().join("store/results.csv").exists(), "no merge before every shard is done");

    // Refused: an archive that is not one, and one of another shard count.
    let bad = p("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(d.path().join("bad/shard-1-of-2.tar.gz"), b"not an archive").unwrap();
    std::fs::copy(format!("{call1}/shard-1-of-2.tar.gz"), d.path().join("bad/shard-1-of-3.tar.gz")).unwrap();
    let before = std::fs::read(format!("{store}/shard-1-of-2.tar.gz")).unwrap();
    let o = collect(&bad);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(err.contains("shard-1-of-2.tar.gz: cannot be unpacked or is not shard 1/2"), "{err}");
    assert!(err.contains("shard-1-of-3.tar.gz: shard count 3, but") && err.contains("holds shards of 2"), "{err}");
    assert_eq!(std::fs::read(format!("{store}/shard-1-of-2.tar.gz")).unwrap(), before);

    // The second call resumes from the store: shard 1 is passed over, shard 2 runs.
    let o = study(&["1", "2"], &call2, &[("GPU_STUDY_RESUME", &store)]);
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
    assert!(text(&o.stdout).contains("shard 1/2: done in"), "{}", text(&o.stdout));
    assert!(!d.path().join("call2/shard-1-of-2.tar.gz").exists());
    let o = collect(&call2);
    assert!(o.status.success(), "{}{}", text(&o.stdout), text(&o.stderr));
    assert!(text(&o.stdout).contains("8/8 runs complete (0 failed, 0 missing)"), "{}", text(&o.stdout));
    assert_eq!(table_without_wall_time(&d.path().join("store")), table_without_wall_time(reference()));
    let written = d.path().join("store");
    assert!(written.join("report.md").exists() && written.join("figures/fig3a.png").exists());
    assert!(!written.join("runs").exists(), "the per-run folders stay in the archives");
}

/// scripts/study-batch.sh on the benchmark output of the 2026-12-15 device call (an H100:
/// batch 1 at 2.2633e8, 100 at 1.7478e9, 400 at 1.9112e9 particle-steps/s; the CPU table,
/// rows 1 and 16 threads, after it). With C = 4000 x 1,565,564 = 6.262256e9 particle-steps
/// per run, a batch of b runs takes b C / rate:
/// - shards of 100, 600 s: 100 C / 1.7478e9 = 358.3 s, one batch, 358.3 + 10 + 20 <= 600:
///   batch 100, a shard starts with 388 s left;
/// - shards of 50, 500 s: no batch of 50 or fewer but 1 was timed, so 2.2633e8: a shard
///   in batches of 50, 25, 10, 5 takes 1,414, 1,444, 1,453, 1,504 s, none fits, and one
///   batch of 10 (276.7 + 30 s) is the largest that does: batch 10, 306 s;
/// - shards of 400, 600 s at 1.9112e9: the whole shard fits in no batch size (400: 1,340 s;
///   batches of 50: 8 x 173.8 + 20 s), one batch of 50 does (163.8 + 30 s): batch 50, 193 s;
/// - no benchmark (`-`), STUDY_RATE unset (1.75e9), shards of 50: 400 s: 178.9 + 30 s,
///   batch 50, 208 s; 100 s: one batch of 10, 35.8 + 30 s, 65 s; 10 s: none, 0 and 30 s.
///
/// The CPU table's rows (1 and 16 threads) must not be read as batches.
#[test]
fn study_batch_script_picks_the_batch_that_fits_the_time_left() {
    let bench = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/device/2026-12-15/bench.txt");
    let bench = bench.to_str().unwrap();
    for (log, per, left, want) in [
        (bench, "100", "600", "1747800000 100 388"),
        (bench, "50", "500", "226330000 10 306"),
        (bench, "400", "600", "1911200000 50 193"),
        ("-", "50", "400", "1.75e9 50 208"),
        ("-", "50", "100", "1.75e9 10 65"),
        ("-", "50", "10", "1.75e9 0 30"),
    ] {
        let o = script("study-batch.sh", &[log, per, left], &[("STUDY_RATE", "")]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        assert_eq!(text(&o.stdout).trim(), want, "{log} {per} {left}");
    }
    let o = script("study-batch.sh", &["-", "50", "400"], &[("STUDY_RATE", "2e9")]);
    assert_eq!(text(&o.stdout).trim(), "2e9 50 186"); // 50 C / 2e9 = 156.6 s
    let o = script("study-batch.sh", &["-", "0", "400"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("PER 0: need an integer >= 1"), "{}", text(&o.stderr));
}

fn refused(args: &[&str], want: &str) {
    let o = bdem().args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o.stderr));
    assert!(text(&o.stderr).contains(want), "{args:?}: expected `{want}` in:\n{}", text(&o.stderr));
}

/// Bad input is refused before any run, naming the option or key, the value and what is
/// allowed.
#[test]
fn bad_input_is_refused_with_key_value_and_range() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("x");
    let o = out.to_str().unwrap();
    refused(
        &["study", "run", "paper", "--subset", "mu=0.2", "--out", o],
        "study key `--subset mu` = 0.2 is not allowed: one of 0, 0.1, 0.3, 0.5",
    );
    refused(
        &["study", "run", "paper", "--subset", "friction=0", "--out", o],
        "AXIS one of: d_crit (contact.d_crit_over_r_max), k_t (contact.k_t_over_k_r), mu (contact.mu)",
    );
    refused(
        &["study", "run", "paper", "--shard", "3/2", "--out", o],
        "study key `--shard` = 3/2 is not allowed: I in 1..=2",
    );
    refused(&["study", "run", "paper", "--shard", "1-2", "--out", o], "I/N with integers 1 <= I <= N (no `/`)");
    refused(
        &["study", "run", "paper", "--realizations", "0", "--out", o],
        "`--realizations` = 0 is not allowed: 1..=10000",
    );
    refused(
        &["study", "run", "paper", "--set", "contact.mu=-1", "--out", o],
        "deck key `contact.mu` = -1 is out of range",
    );
    refused(&["study", "run", "nope", "--out", o], "an embedded study (paper) or the path of a study file");
    assert!(!out.exists(), "nothing may be written for refused input");
    let f = d.path().join("bad.toml");
    std::fs::write(&f, "version = 1\nname = \"b\"\nrealizations = 1\nmistake = 2\n[base]\n[[axis]]\nname = \"mu\"\nkey = \"contact.mu\"\nvalues = [0.1]\n").unwrap();
    refused(&["study", "show", f.to_str().unwrap()], "unknown field `mistake`");
    std::fs::write(&f, "version = 1\nname = \"b\"\nrealizations = 1\n[base]\n[[axis]]\nname = \"mu\"\nkey = \"contact.nope\"\nvalues = [0.1]\n").unwrap();
    refused(&["study", "show", f.to_str().unwrap()], "study key `axis[0].key` = contact.nope is not allowed");

    // --backend cuda: refused, nothing run, where no CUDA device is usable (this test's
    // usual machine); where one is, the run is made there and recorded as such.
    let o2 = d.path().join("cuda");
    let r = bdem()
        .args(["study", "run"])
        .args(ONE_RUN)
        .args(["--backend", "cuda", "--quiet", "--out", o2.to_str().unwrap()])
        .output()
        .unwrap();
    if bdem::backend::select(bdem::backend::Requested::Backend(bdem::backend::BackendChoice::Cuda), None).is_err() {
        assert_eq!(r.status.code(), Some(2));
        assert!(text(&r.stderr).contains("--backend cuda: no usable CUDA device"), "{}", text(&r.stderr));
        assert!(complete_runs(&o2).is_empty());
    } else {
        assert!(r.status.success(), "{}", text(&r.stderr));
        let t = ResultsTable::read(&o2.join("results.csv")).unwrap();
        assert_eq!(t.rows[0].backend, "cuda", "{t:?}");
    }

    // A folder holding one study refuses another.
    let r = bdem().args(["study", "run"]).args(ONE_RUN).args(["--out", o, "--quiet"]).output().unwrap();
    assert!(r.status.success(), "{}", text(&r.stderr));
    refused(&["study", "run", "paper", "--particles", "120", "--out", o], "holds another study");
    refused(&["study", "status", d.path().to_str().unwrap()], "a study folder made by `bdem study run`?");
}

/// One run of 100 particles to eps = 0.01.
const ONE_RUN: &[&str] = &[
    "paper",
    "--particles",
    "100",
    "--realizations",
    "1",
    "--subset",
    "d_crit=0.05",
    "--subset",
    "k_t=1",
    "--subset",
    "mu=0.1",
    "--set",
    "loading.eps_max=0.01",
];

/// A run that fails (here forced: the watchdog's overlap limit set to 1e-9 R_min, which
/// the settling packing exceeds at once) is stored as failed, the study exits 1, `status`
/// and the report list it, and a resume keeps it failed unless --retry-failed.
#[test]
fn failed_runs_are_recorded_and_kept() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f");
    let o = out.to_str().unwrap();
    let args = |extra: &[&str]| {
        bdem()
            .args(["study", "run"])
            .args(ONE_RUN)
            .args(["--set", "watchdog.max_overlap_over_r_min=1e-9", "--out", o])
            .args(extra)
            .output()
            .unwrap()
    };
    let r = args(&[]);
    assert_eq!(r.status.code(), Some(1), "{}", text(&r.stderr));
    assert!(text(&r.stderr).contains("FAILED: unstable"), "{}", text(&r.stderr));
    let id = "d_crit=0.05__k_t=1__mu=0.1__r1";
    let failed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runs").join(id).join("failed.json")).unwrap()).unwrap();
    assert!(failed["error"].as_str().unwrap().contains("overlap"), "{failed}");
    let st = bdem().args(["study", "status", o]).output().unwrap();
    assert!(text(&st.stdout).contains("0 of 1 runs complete (0.0 %), 1 failed, 0 pending"), "{}", text(&st.stdout));
    assert!(text(&st.stdout).contains(&format!("failed: {id}: unstable")), "{}", text(&st.stdout));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Failed runs") && report.contains(id), "{report}");
    let r = args(&[]);
    assert_eq!(r.status.code(), Some(1));
    assert!(text(&r.stderr).contains("0 complete, 1 failed (kept; --retry-failed runs them again), 0 to run"));
    let r = args(&["--retry-failed"]);
    assert!(text(&r.stderr).contains("0 complete, 0 failed (kept; --retry-failed runs them again), 1 to run"));
}
