//! scripts/slurm-study.sh on a real Slurm: a one-node cluster started by
//! `scripts/slurm-local.sh up` (munged, slurmctld, slurmd in a temporary folder), a tiny
//! study submitted, followed with `squeue` and `scontrol show job` (no slurmdbd, so no
//! `sacct`), and the faults a cluster has:
//!
//! 1. 8 runs at 150 particles in 4 array tasks (`-c 1`, two at a time on 2 CPUs) and the
//!    merge job give results.csv and report.md equal to one `bdem study run` of the same
//!    study, to the byte except the measured wall times (results.csv's `wall_s` column,
//!    the report's last section "Wall time, backend, device").
//! 2. An array task cancelled mid-run (`scancel JOB_1`): the merge job runs anyway, names
//!    the shard incomplete and exits 3; with the node drained, the resubmitted command
//!    (only shard 1) stays pending; resumed, it finishes, and the tables are again those of
//!    one run; the complete shard is not run again.
//! 3. A shard killed at its time limit (`-t 1` on a shard of about 150 s of work):
//!    TIMEOUT, the merge says incomplete; resubmitting the same command until the merge
//!    says complete (each task goes on from the stored runs and checkpoints; a task killed
//!    after its last run leaves the merge alone to submit) gives the tables of one run.
//! 4. `-g`: the job file asks for `--gres=gpu:1` and `--backend cuda`, Slurm records
//!    `TresPerNode=gres:gpu:1` (a stand-in GPU, gres.conf `File=/dev/null`), and on this
//!    CUDA-less node the task fails at once with bdem's CUDA error, exit code 2.
//!
//! Without Slurm installed: with env CI set the test fails (`.ci/run` installs it);
//! otherwise it records a skip (tests/common/skip.rs) and passes. About 3 to 4 minutes on
//! 2 cores, most of it the one-minute limits of phase 3 (slurmctld checks limits every
//! 30 s).

#[path = "common/skip.rs"]
mod skip;
#[path = "common/study_dir.rs"]
mod study_dir;
use study_dir::complete_runs;

use bdem::study::results::ResultsTable;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The tiny study: 2 combinations x 4 realizations = 8 runs of 150 particles to eps 0.05,
/// about 2 s each on one core.
const TINY: &[&str] = &[
    "paper",
    "--particles",
    "150",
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

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The tiny study with R realizations.
fn study(realizations: usize) -> Vec<String> {
    let mut v: Vec<String> = TINY.iter().map(|s| s.to_string()).collect();
    v[4] = realizations.to_string();
    v
}

/// A local cluster; dropped, it is stopped (`slurm-local.sh down`).
struct Cluster {
    dir: PathBuf,
    node: String,
    _tmp: tempfile::TempDir,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let o = Command::new("bash").arg(root().join("scripts/slurm-local.sh")).arg("down").arg(&self.dir).output();
        match o {
            Ok(o) if o.status.success() => {}
            Ok(o) => eprintln!("slurm-local.sh down: {}{}", text(&o.stdout), text(&o.stderr)),
            Err(e) => eprintln!("slurm-local.sh down: {e}"),
        }
    }
}

impl Cluster {
    /// `scripts/slurm-local.sh up` with a stand-in GPU, stopped when this process ends;
    /// `None` (a skip recorded) when Slurm is not installed and CI is unset.
    fn start() -> Option<Cluster> {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("slurm");
        let o = Command::new("bash")
            .arg(root().join("scripts/slurm-local.sh"))
            .arg("up")
            .arg(&dir)
            .args(["--gpu-stand-in", "--until-exit", &std::process::id().to_string()])
            .output()
            .unwrap();
        if o.status.code() == Some(3) {
            let why = text(&o.stderr);
            if std::env::var_os("CI").is_some() {
                panic!("{why}(CI is set: a missing Slurm is a failure, never a skip; .ci/run installs it)");
            }
            println!("{why}");
            skip::skip("slurm not installed");
            return None;
        }
        assert!(o.status.success(), "slurm-local.sh up failed:\n{}{}", text(&o.stdout), text(&o.stderr));
        assert_eq!(text(&o.stdout).trim(), format!("export SLURM_CONF={}/slurm.conf", dir.display()));
        eprintln!("{}", text(&o.stderr).trim_end());
        let mut c = Cluster { dir, node: String::new(), _tmp: tmp };
        c.node = c.slurm("sinfo", &["-h", "-o", "%N"]).trim().to_string();
        assert!(!c.node.is_empty(), "sinfo names no node");
        Some(c)
    }

    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }

    /// A Slurm client command's stdout; it must succeed.
    fn slurm(&self, prog: &str, args: &[&str]) -> String {
        let o = Command::new(prog).args(args).env("SLURM_CONF", self.conf()).output().unwrap();
        assert!(o.status.success(), "{prog} {}: {}{}", args.join(" "), text(&o.stdout), text(&o.stderr));
        text(&o.stdout)
    }

    /// scripts/slurm-study.sh OPTS -o OUT -b bdem -- STUDY, with extra environment.
    fn submit(&self, opts: &[&str], out: &Path, study: &[String], env: &[(&str, &str)]) -> Output {
        Command::new("bash")
            .arg(root().join("scripts/slurm-study.sh"))
            .args(opts)
            .arg("-o")
            .arg(out)
            .args(["-b", env!("CARGO_BIN_EXE_bdem"), "--"])
            .args(study)
            .env("SLURM_CONF", self.conf())
            .envs(env.iter().copied())
            .current_dir(self.dir.parent().unwrap())
            .output()
            .unwrap()
    }

    /// Submits and returns (array job, merge job) from "submitted array job A (...) and
    /// merge job M; ...".
    fn submit_ok(&self, opts: &[&str], out: &Path, study: &[String], env: &[(&str, &str)]) -> (String, String) {
        ids(&self.submit(opts, out, study, env))
    }

    /// Waits (polling squeue) until none of `jobs` is pending, running or completing.
    fn wait_gone(&self, jobs: &[&str], limit: Duration) {
        let t0 = Instant::now();
        let list = jobs.join(",");
        loop {
            let o = Command::new("squeue")
                .args(["-h", "-j", &list, "-o", "%i %T %r"])
                .env("SLURM_CONF", self.conf())
                .output()
                .unwrap();
            // squeue fails ("Invalid job id") only once every job has left the controller.
            if text(&o.stdout).trim().is_empty() && (o.status.success() || text(&o.stderr).contains("Invalid job id")) {
                return;
            }
            if t0.elapsed() > limit {
                panic!(
                    "jobs {list} still queued after {limit:?}:\n{}\n{}\nslurmctld.log:\n{}",
                    text(&o.stdout),
                    self.slurm("sinfo", &["-N", "-o", "%N %T %E"]),
                    tail(&self.dir.join("log/slurmctld.log"), 20)
                );
            }
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// (array task or None, JobState, ExitCode) of each job of `job` (`scontrol show job`).
    fn states(&self, job: &str) -> Vec<(Option<u32>, String, String)> {
        let mut v: Vec<_> = self
            .slurm("scontrol", &["-o", "show", "job", job])
            .lines()
            .map(|l| {
                let field = |k: &str| {
                    l.split_whitespace().find_map(|w| w.strip_prefix(k)).map(str::to_string).unwrap_or_default()
                };
                (field("ArrayTaskId=").parse().ok(), field("JobState="), field("ExitCode="))
            })
            .collect();
        v.sort();
        v
    }

    /// squeue's state and reason of `job`, or None once it has left the queue.
    fn queued(&self, job: &str) -> Option<(String, String)> {
        let o = Command::new("squeue")
            .args(["-h", "-j", job, "-o", "%T|%r"])
            .env("SLURM_CONF", self.conf())
            .output()
            .unwrap();
        let s = text(&o.stdout);
        let l = s.lines().next()?;
        let (st, why) = l.split_once('|')?;
        Some((st.to_string(), why.to_string()))
    }
}

/// (array job, merge job) from slurm-study.sh's "submitted array job A (...) and merge job
/// M; ..."; it must have succeeded.
fn ids(o: &Output) -> (String, String) {
    let so = text(&o.stdout);
    assert!(o.status.success(), "slurm-study.sh: {so}{}", text(&o.stderr));
    let a = so.split("submitted array job ").nth(1).and_then(|s| s.split_whitespace().next());
    let m = so.split("and merge job ").nth(1).and_then(|s| s.split(';').next());
    match (a, m) {
        (Some(a), Some(m)) => (a.to_string(), m.trim().to_string()),
        _ => panic!("no job ids in: {so}"),
    }
}

/// (Some(array job), merge job) from a submission of shards, or (None, merge job) from
/// "every shard is complete: submitted the merge job M alone; ..."; it must have succeeded.
fn ids_or_merge_alone(o: &Output) -> (Option<String>, String) {
    let so = text(&o.stdout);
    if let Some(rest) = so.split("submitted the merge job ").nth(1) {
        assert!(o.status.success(), "slurm-study.sh: {so}{}", text(&o.stderr));
        let m = rest.split_whitespace().next().unwrap_or_else(|| panic!("no merge job id in: {so}"));
        return (None, m.to_string());
    }
    let (a, m) = ids(o);
    (Some(a), m)
}

fn tail(p: &Path, n: usize) -> String {
    let s = std::fs::read_to_string(p).unwrap_or_default();
    let lines: Vec<&str> = s.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// results.csv with its wall_s column zeroed (read and written back through its record),
/// and report.md up to its wall-time section: the parts of a study's tables that do not
/// depend on when and where its runs ran.
fn tables(dir: &Path) -> (String, String) {
    let mut t = ResultsTable::read(&dir.join("results.csv")).unwrap_or_else(|e| panic!("{e}"));
    for r in &mut t.rows {
        r.wall_s = 0.0;
    }
    let report = read(&dir.join("report.md"));
    let cut = report.find("\n## Wall time, backend, device").expect("the report's wall-time section");
    (t.to_csv(), report[..cut].to_string())
}

fn assert_same_tables(got: &Path, want: &Path, what: &str) {
    let (a, b) = (tables(got), tables(want));
    assert_eq!(a.0.lines().count(), b.0.lines().count(), "{what}: rows of results.csv");
    assert!(a.0 == b.0, "{what}: results.csv (without wall_s) differs from one `bdem study run`");
    assert!(a.1 == b.1, "{what}: report.md (up to its wall-time section) differs from one `bdem study run`");
}

/// One uninterrupted `bdem study run` of `study` into `out`.
fn reference(study: &[String], out: &Path, threads: usize) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args(["study", "run"])
        .args(study)
        .arg("--out")
        .arg(out)
        .args(["--threads", &threads.to_string(), "--quiet", "--backend", "cpu"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

fn finish(child: std::process::Child, what: &str) {
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{what}: {}", text(&o.stderr));
}

fn ok(s: &(Option<u32>, String, String)) -> bool {
    s.1 == "COMPLETED" && s.2 == "0:0"
}

#[test]
fn slurm_study_on_a_local_cluster() {
    let Some(c) = Cluster::start() else { return };
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let tiny = study(4);
    let t_all = Instant::now();
    let long = Duration::from_secs(600);

    // 1. The study through Slurm, to the same tables as one run.
    let t0 = Instant::now();
    let a_dir = w.join("a");
    let (arr, merge) = c.submit_ok(&["-n", "4", "-c", "1"], &a_dir, &tiny, &[]);
    c.wait_gone(&[&arr, &merge], long);
    let st = c.states(&arr);
    assert_eq!(st.iter().map(|s| s.0).collect::<Vec<_>>(), [Some(1), Some(2), Some(3), Some(4)], "{st:?}");
    assert!(st.iter().all(ok), "array tasks: {st:?}");
    assert!(c.states(&merge).iter().all(ok), "merge: {:?}", c.states(&merge));
    let mlog = read(&a_dir.join("slurm/merge.log"));
    assert!(mlog.contains("COMPLETE: all 4 shards merged"), "{mlog}");
    for i in 1..=4 {
        // The task saw its own index and array id; its shard ran its share only.
        let log = read(&a_dir.join(format!("slurm/shard-{i}.log")));
        assert!(log.contains(&format!("== shard {i} of 4: job ")) && log.contains(&format!("(array {arr})")), "{log}");
        assert_eq!(complete_runs(&a_dir.join(format!("shard-{i}"))).len(), TINY_RUNS / 4);
    }
    let ref_tiny = w.join("ref-tiny");
    finish(reference(&tiny, &ref_tiny, 2), "the reference study");
    assert_same_tables(&a_dir.join("merged"), &ref_tiny, "4 shards on Slurm");
    // The time of one run with both cores busy, for the time-limit case below.
    let walls: Vec<f64> =
        ResultsTable::read(&ref_tiny.join("results.csv")).unwrap().rows.iter().map(|r| r.wall_s).collect();
    let t_run = walls.iter().sum::<f64>() / walls.len() as f64;
    eprintln!(
        "1. 4 shards and the merge on Slurm, and the reference: {:.1} s (a run: {t_run:.2} s)",
        t0.elapsed().as_secs_f64()
    );

    // 2. scancel of one array task mid-run; the node drained and resumed.
    let t0 = Instant::now();
    let b_dir = w.join("b");
    let opts_b = ["-n", "2", "-c", "1"];
    let (arr, merge) = c.submit_ok(&opts_b, &b_dir, &tiny, &[]);
    let task1 = format!("{arr}_1");
    let shard1 = b_dir.join("shard-1");
    let t_wait = Instant::now();
    loop {
        if !complete_runs(&shard1).is_empty() && c.queued(&task1).is_some_and(|q| q.0 == "RUNNING") {
            break;
        }
        assert!(t_wait.elapsed() < Duration::from_secs(300), "task {task1} never ran with a run stored");
        std::thread::sleep(Duration::from_millis(50));
    }
    c.slurm("scancel", &[&task1]);
    c.wait_gone(&[&arr, &merge], long);
    let before = complete_runs(&shard1);
    assert!(before.len() < TINY_RUNS / 2, "shard 1 finished before its scancel: the test proves nothing");
    let kept: Vec<Vec<u8>> =
        before.iter().map(|id| std::fs::read(shard1.join("runs").join(id).join("result.json")).unwrap()).collect();
    let st = c.states(&arr);
    assert_eq!(st[0].1, "CANCELLED", "{st:?}");
    assert!(ok(&st[1]), "{st:?}");
    let ms = c.states(&merge);
    assert_eq!((ms[0].1.as_str(), ms[0].2.as_str()), ("FAILED", "3:0"), "the merge job exits 3 when incomplete");
    let mlog = read(&b_dir.join("slurm/merge.log"));
    assert!(
        mlog.contains("shard 1 of 2: incomplete: ") && mlog.contains("shard 2 of 2: complete: 4 of 4 runs"),
        "{mlog}"
    );
    assert!(mlog.contains("INCOMPLETE: shards 1 of 2 have runs pending; resubmit the same command"), "{mlog}");
    assert!(ResultsTable::read(&b_dir.join("merged/results.csv")).unwrap().rows.len() == TINY_RUNS / 2 + before.len());
    // Another -n for this folder is refused.
    let o = c.submit(&["-n", "3", "-c", "1"], &b_dir, &tiny, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("resubmit with the same -n and study, or give another -o"), "{}", text(&o.stderr));

    // The node drained: the resubmitted shard stays pending.
    let node = format!("nodename={}", c.node);
    c.slurm("scontrol", &["update", &node, "state=drain", "reason=bdem slurm_live"]);
    let o = c.submit(&opts_b, &b_dir, &tiny, &[]);
    assert!(
        text(&o.stdout).contains("(shards 1 of 2; the others are complete)"),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    let (arr, merge) = ids(&o);
    assert!(read(&b_dir.join("slurm/shard.sbatch")).contains("#SBATCH --array=1\n"));
    // Pending until the scheduler has looked at it and said why.
    let t_wait = Instant::now();
    let reason = loop {
        let q = c.queued(&arr).unwrap_or_else(|| panic!("{arr} left the queue while the node is drained"));
        assert_eq!(q.0, "PENDING", "{arr} on a drained node: {q:?}");
        if q.1 != "None" {
            break q.1;
        }
        assert!(t_wait.elapsed() < Duration::from_secs(120), "the scheduler gave no reason for {arr}");
        std::thread::sleep(Duration::from_millis(250));
    };
    eprintln!("   drained: {arr} pending ({reason})");
    // While it is queued, the same command is refused.
    let o = c.submit(&opts_b, &b_dir, &tiny, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("are still queued or running"), "{}", text(&o.stderr));
    c.slurm("scontrol", &["update", &node, "state=resume"]);
    c.wait_gone(&[&arr, &merge], long);
    assert!(
        c.states(&arr).iter().all(ok) && c.states(&merge).iter().all(ok),
        "{:?} {:?}",
        c.states(&arr),
        c.states(&merge)
    );
    assert!(read(&b_dir.join("slurm/merge.log")).contains("COMPLETE: all 2 shards merged"));
    assert_same_tables(&b_dir.join("merged"), &ref_tiny, "a task cancelled, then resumed on a drained node");
    for (id, k) in before.iter().zip(&kept) {
        assert_eq!(&std::fs::read(shard1.join("runs").join(id).join("result.json")).unwrap(), k, "{id} ran again");
    }
    // The complete shard ran once: one session.
    assert_eq!(std::fs::read_dir(b_dir.join("shard-2/sessions")).unwrap().count(), 1, "shard 2 ran again");
    eprintln!("2. scancel, merge, drain, resume: {:.1} s", t0.elapsed().as_secs_f64());

    // 3. A shard killed at its time limit: about 150 s of work (sized by the run time just
    //    measured) against -t 1, which slurmctld enforces 60 to 90 s after the start;
    //    the reference of the same study beside it on the other core. And 4., the GPU job.
    //    A resubmission may find every run stored: the last task stored its last run and
    //    was killed at its limit while writing the shard's tables (TIMEOUT with nothing
    //    left to run). slurm-study.sh then submits the merge job alone, and the test takes
    //    that as the end (on 2026-12-21 it did not: it failed 2 times in 5 on "no job ids",
    //    which was read then as runs stored after the kill; a timeline of the kill on
    //    2026-12-24, bdem gone before slurmctld recorded TIMEOUT, showed none).
    let t0 = Instant::now();
    let r = ((75.0 / t_run).ceil() as usize).clamp(8, 500);
    let big = study(r);
    let c_dir = w.join("c");
    let opts_c = ["-n", "1", "-c", "1", "-t", "1"];
    let env_c = [("BDEM_STUDY_CHECKPOINT_S", "1")];
    let ref_big = w.join("ref-big");
    let phase3 = (c.submit_ok(&opts_c, &c_dir, &big, &env_c), reference(&big, &ref_big, 1));

    let d_dir = w.join("d");
    let (garr, gmerge) = c.submit_ok(&["-g", "-n", "1", "-c", "1", "-t", "1"], &d_dir, &study(1), &[]);
    let job = read(&d_dir.join("slurm/shard.sbatch"));
    assert_eq!(job.matches("--gres").count(), 1, "{job}");
    assert!(
        job.contains("\n#SBATCH --gres=gpu:1\n") && job.contains(" --backend cuda\n") && !job.contains("--backend cpu"),
        "{job}"
    );
    let shown = c.slurm("scontrol", &["-o", "show", "job", &garr]);
    assert!(shown.contains("TresPerNode=gres:gpu:1"), "{shown}");
    let t_gpu = Instant::now();
    c.wait_gone(&[&garr, &gmerge], Duration::from_secs(120));
    let log = read(&d_dir.join("slurm/shard-1.log"));
    assert!(log.contains("CUDA_VISIBLE_DEVICES=0"), "{log}");
    if Path::new("/dev/nvidia0").exists() {
        eprintln!("4. a CUDA device is here: the GPU job was checked for its request only");
    } else {
        assert_eq!(c.states(&garr)[0].1, "FAILED", "{log}");
        assert_eq!(c.states(&garr)[0].2, "2:0", "{log}");
        assert!(log.contains("error: --backend cuda: no usable CUDA device 0"), "{log}");
        eprintln!("4. -g on a node without CUDA: failed with the CUDA error in {:.1} s", t_gpu.elapsed().as_secs_f64());
    }

    let ((arr, merge), child) = phase3;
    c.wait_gone(&[&arr, &merge], long);
    let killed_after = t0.elapsed().as_secs_f64();
    let st = c.states(&arr);
    let shard = c_dir.join("shard-1");
    let n_big = 2 * r;
    assert!(
        st[0].1 == "TIMEOUT",
        "the shard of {n_big} runs ended {st:?} after {killed_after:.0} s, not at its 1-minute limit ({} of {n_big} runs)",
        complete_runs(&shard).len()
    );
    let log = read(&c_dir.join("slurm/shard-1.log"));
    assert!(log.contains("DUE TO TIME LIMIT"), "{log}");
    let mlog = read(&c_dir.join("slurm/merge.log"));
    assert!(mlog.contains("shard 1 of 1: incomplete: ") && mlog.contains("INCOMPLETE: shards 1 of 1"), "{mlog}");
    // No run may have failed: a run cut by the limit is pending, not failed (a failed run
    // is kept failed, so the resubmission would find nothing to do; seen once in a CI
    // clone run, cause not yet known: the shard's log says).
    assert!(
        mlog.contains(" 0 failed,"),
        "runs failed in the shard killed at its limit: {mlog}\n{}",
        tail(&c_dir.join("slurm/shard-1.log"), 30)
    );
    let done_first = complete_runs(&shard).len();
    // Runs cut at the limit with a checkpoint go on from it.
    let with_ck: Vec<String> = std::fs::read_dir(shard.join("runs"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().join("checkpoint.bin").exists() && !e.path().join("result.json").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    eprintln!(
        "3. killed at the time limit after {killed_after:.0} s: {done_first} of {n_big} runs stored, {} with a checkpoint",
        with_ck.len()
    );
    let mut submissions = 1;
    loop {
        let o = c.submit(&opts_c, &c_dir, &big, &env_c);
        submissions += 1;
        let (arr, merge) = ids_or_merge_alone(&o);
        let jobs: Vec<&str> = arr.iter().map(String::as_str).chain([merge.as_str()]).collect();
        c.wait_gone(&jobs, long);
        let ms = c.states(&merge);
        let Some(arr) = arr else {
            assert!(ok(&ms[0]), "merge alone: {ms:?}");
            eprintln!("   submission {submissions}: every run was stored already (the last task was killed after its last run): the merge alone");
            break;
        };
        let st = c.states(&arr);
        if ok(&st[0]) {
            assert!(ok(&ms[0]), "merge: {ms:?}");
            break;
        }
        assert_eq!(st[0].1, "TIMEOUT", "{st:?}: {}", tail(&c_dir.join("slurm/shard-1.log"), 10));
        assert!(submissions < 6, "{submissions} submissions and the shard is not done");
    }
    let mlog = read(&c_dir.join("slurm/merge.log"));
    assert!(mlog.contains("COMPLETE: all 1 shards merged"), "{mlog}");
    finish(child, "the reference of the long study");
    assert_same_tables(&c_dir.join("merged"), &ref_big, "a shard killed at its time limit, resubmitted");
    for id in &with_ck {
        let s = read(&shard.join("runs").join(id).join("summary.json"));
        assert!(s.contains("resumed_from_step"), "{id} had a checkpoint at the limit but started again: {s}");
    }
    eprintln!(
        "3. {submissions} submissions in {:.1} s in all (with the reference of {n_big} runs on the other core)",
        t0.elapsed().as_secs_f64()
    );
    eprintln!("the whole test: {:.1} s", t_all.elapsed().as_secs_f64());
}
