"""Studies from Python: `bdem.study` runs and resumes a study through the library's study
driver (what `bdem study run` calls), so a study killed in the command line and resumed
from Python gives the table and curves of one uninterrupted `bdem study run`; Ctrl-C
stops it between runs with the folder resumable; `bdem.study_status` gives what `bdem
study status` counts; refusals carry the command line's messages, the options named as
Python arguments.

The tiny study (as tests/study_store.rs's, halved): the paper study at 200 particles,
d_crit in {0.03, 0.07}, k_t = k_r, mu = 0, 2 realizations, compression to eps = 0.05: 4
runs of about 1.5 s each on one core."""

import csv
import io
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

import bdem

TINY_CLI = [
    "paper", "--particles", "200", "--realizations", "2", "--subset", "d_crit=0.03,0.07",
    "--subset", "k_t=1", "--subset", "mu=0", "--set", "loading.eps_max=0.05",
]
TINY = dict(
    particles=200,
    realizations=2,
    subset={"d_crit": [0.03, 0.07], "k_t": 1, "mu": 0},
    set={"loading.eps_max": 0.05},
)
TINY_RUNS = 4


def complete_runs(out: Path):
    runs = out / "runs"
    if not runs.is_dir():
        return []
    return sorted(p.name for p in runs.iterdir() if (p / "result.json").is_file())


def table_without_wall_time(out: Path) -> str:
    """results.csv with its wall_s column left out (the only column that differs between
    two executions of the same runs): the rest compares byte for byte."""
    rows = list(csv.reader(io.StringIO((out / "results.csv").read_text())))
    k = rows[0].index("wall_s")
    return "\n".join(",".join(r[:k] + r[k + 1:]) for r in rows)


@pytest.fixture(scope="module")
def reference(cli, tmp_path_factory):
    """The tiny study run once by the command line, uninterrupted, with 2 threads."""
    out = tmp_path_factory.mktemp("study") / "ref"
    cli("study", "run", *TINY_CLI, "--out", out, "--threads", "2", "--quiet")
    assert len(complete_runs(out)) == TINY_RUNS
    return out


def same_study(out: Path, ref: Path) -> None:
    assert table_without_wall_time(out) == table_without_wall_time(ref)
    for run in complete_runs(ref):
        for f in ["stress_strain.csv", "breaks.csv"]:
            assert (out / "runs" / run / f).read_bytes() == (ref / "runs" / run / f).read_bytes(), (run, f)


def wait_for(what, found, proc=None, limit=120.0):
    t0 = time.monotonic()
    while not found():
        assert time.monotonic() - t0 < limit, f"no {what} in {limit} s"
        if proc is not None:
            assert proc.poll() is None, f"the study ended ({proc.returncode}) before it could be killed"
        time.sleep(0.002)


def test_a_killed_study_resumes_from_python_to_the_clis_table(cli, reference, tmp_path):
    """`bdem study run` killed with SIGKILL once its first run is stored, then resumed by
    `bdem.study(out=...)` (the study taken from the folder): the complete runs are kept
    (their result.json unchanged), only the rest run, and results.csv (wall_s aside) and
    every run's curve and breaks are the bytes of the uninterrupted study."""
    out = tmp_path / "s"
    binary = os.environ.get("BDEM_BIN", "target/release/bdem")
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen(
        [str(root / binary) if not os.path.isabs(binary) else binary, "study", "run", *TINY_CLI,
         "--out", str(out), "--threads", "1", "--quiet"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        wait_for("stored run", lambda: len(complete_runs(out)) >= 1, proc)
    finally:
        proc.kill()
        proc.wait()
    before = complete_runs(out)
    assert 1 <= len(before) < TINY_RUNS, "every run finished before the kill: the test proves nothing"
    kept = {r: (out / "runs" / r / "result.json").read_bytes() for r in before}
    assert not (out / "results.csv").exists()

    r = bdem.study(out=out, threads=2, progress=False)
    assert (r["done_before"], r["to_run"], r["runs_done"], r["runs_failed"]) == (
        len(before), TINY_RUNS - len(before), TINY_RUNS - len(before), 0)
    assert r["complete"] == TINY_RUNS and r["runs"] == TINY_RUNS and r["stopped"] is False
    assert r["backend"] == "cpu" or r["backend"] == "cuda"
    assert r["results"] == out / "results.csv" and r["report"].is_file()
    for run, b in kept.items():
        assert (out / "runs" / run / "result.json").read_bytes() == b, f"{run} was run again"
    same_study(out, reference)

    # A third call has nothing to do, and says so.
    again = bdem.study(out=out, progress=False)
    assert (again["done_before"], again["to_run"], again["runs_done"]) == (TINY_RUNS, 0, 0)


def test_ctrl_c_stops_between_runs_and_the_study_resumes(cli, reference, tmp_path):
    """A real SIGINT once the first run is stored: `KeyboardInterrupt`, no run started
    after it (one thread: the run under way finishes and is stored), no table built; the
    status then counts the runs done and pending as `bdem study status --counts` does, and
    `bdem.study` resumes to the uninterrupted study's table."""
    out = tmp_path / "s"

    def interrupt():
        wait_for("stored run", lambda: len(complete_runs(out)) >= 1)
        os.kill(os.getpid(), signal.SIGINT)

    watcher = threading.Thread(target=interrupt, daemon=True)
    watcher.start()
    with pytest.raises(KeyboardInterrupt):
        bdem.study("paper", out, threads=1, backend="cpu", progress=False, **TINY)
    watcher.join()
    done = complete_runs(out)
    assert 1 <= len(done) < TINY_RUNS, f"{len(done)} runs complete: the interrupt did not stop the study"
    assert not (out / "results.csv").exists()

    st = bdem.study_status(out)
    assert (st["name"], st["total"], st["done"], st["failed"]) == ("paper", TINY_RUNS, len(done), [])
    assert len(st["pending"]) == TINY_RUNS - len(done) and not set(st["pending"]) & set(done)
    assert st["percent_done"] == pytest.approx(100.0 * len(done) / TINY_RUNS)
    assert len(st["sessions"]) == 1 and st["sessions"][0]["runs_done"] == len(done)
    counts = cli("study", "status", out, "--counts").stdout.split()
    assert counts == [str(st["done"]), str(st["total"]), str(len(st["failed"])), str(len(st["pending"]))]

    r = bdem.study(out=out, threads=2, backend="cpu", progress=False)
    assert r["done_before"] == len(done) and r["complete"] == TINY_RUNS
    same_study(out, reference)
    st = bdem.study_status(out)
    assert (st["done"], st["pending"], st["percent_done"], len(st["sessions"])) == (TINY_RUNS, [], 100.0, 2)
    assert st["run_wall_s"] > 0
    assert cli("study", "status", out, "--counts").stdout.split() == ["4", "4", "0", "0"]
    # One shard of two: its runs only.
    half = bdem.study_status(out, shard=(1, 2))
    assert (half["shard"], half["total"], half["done"]) == ("1/2", TINY_RUNS // 2, TINY_RUNS // 2)


def test_progress_gives_the_clis_lines(tmp_path, capsys):
    """The plan line, one line per run and the closing line, as `bdem study run` prints
    them (the study already complete here: the plan and the closing line only)."""
    events = []
    out = tmp_path / "s"
    bdem._bdem.study("paper", out, 1, ["d_crit=0.03", "k_t=1", "mu=0"], 200, ["loading.eps_max=0.01"],
                     "cpu", 1, None, None, False, lambda *e: events.append(e))
    kinds = [e[0] for e in events]
    assert kinds == ["plan", "run", "finished"], kinds
    assert events[0][1].startswith(f"study paper in {out}: 1 runs, 0 complete, 0 failed") and events[0][3] == 1
    assert events[1][1].startswith("d_crit=0.03__k_t=1__mu=0__r1: ") and " sigma_c = " in events[1][1] and events[1][2:] == (1, 1)
    assert events[2][1].startswith("1 runs done, 0 failed in ")
    bdem.study(out=out, threads=1, backend="cpu")  # tqdm or the plain lines on stderr
    assert f"study paper in {out}: 1 runs, 1 complete" in capsys.readouterr().err


@pytest.mark.parametrize(
    "options, cli_args, cli_words, py_words",
    [
        (dict(shard="3/2"), ["--shard", "3/2"], "study key `--shard` = 3/2", '`shard="3/2"`'),
        (dict(subset={"mu": [0.7]}), ["--subset", "mu=0.7"], "study key `--subset mu` = 0.7", '`subset={"mu": 0.7}`'),
        (dict(set={"contact.mu": -1}), ["--set", "contact.mu=-1"], "", ""),
        (dict(realizations=20000), ["--realizations", "20000"], "study key `--realizations` = 20000",
         "`realizations=20000`"),
    ],
)
def test_refusals_carry_the_clis_message(cli, tmp_path, options, cli_args, cli_words, py_words):
    """A refused option raises `bdem.StudyError` (a ValueError) with the message `bdem
    study run` prints after `error: `, the option named as the argument that gave it
    (test_words.py), and nothing is written."""
    p = cli("study", "run", "paper", *cli_args, "--out", tmp_path / "cli", check=False)
    assert p.returncode == 2, p.stderr
    want = p.stderr.strip().splitlines()[-1]
    assert want.startswith("error: ") and cli_words in want
    with pytest.raises(bdem.StudyError) as e:
        bdem.study("paper", tmp_path / "py", progress=False, **options)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == want[len("error: "):].replace(cli_words, py_words)
    assert not (tmp_path / "py").exists()


def test_a_folder_of_another_study_and_bad_arguments_are_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="study.toml"):
        bdem.study_status(tmp_path / "nothing")
    with pytest.raises(bdem.StudyError, match="threads = 0: allowed an integer >= 1"):
        bdem.study("paper", tmp_path / "x", threads=0)
    with pytest.raises(bdem.StudyError, match="particles = 0: allowed an integer >= 1"):
        bdem.study("paper", tmp_path / "x", particles=0)
    with pytest.raises(bdem.BackendError, match='allowed "auto", "cpu" or "cuda"'):
        bdem.study("paper", tmp_path / "x", backend="gpu")
    with pytest.raises(bdem.StudyError, match="an embedded study \\(paper\\) or the path of a study file"):
        bdem.study(tmp_path / "no-such-study.toml", tmp_path / "x")
    assert not (tmp_path / "x").exists()
    out = tmp_path / "one"
    bdem.study("paper", out, particles=200, realizations=1, subset={"d_crit": 0.03, "k_t": 1, "mu": 0},
               set={"loading.eps_max": 0.01}, threads=1, backend="cpu", progress=False)
    with pytest.raises(bdem.StudyError, match="holds another study"):
        bdem.study("paper", out, particles=300, realizations=1, progress=False)
