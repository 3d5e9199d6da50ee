"""Runs from Python: the same bytes as `bdem run`, numpy arrays of documented dtypes and
shapes, errors as exceptions, Ctrl-C (here a progress callback that raises
KeyboardInterrupt, as Python does on Ctrl-C) stopping the run with nothing written."""

import numpy as np
import pytest

import bdem

FILES = ["stress_strain.csv", "breaks.csv", "summary.json", "deck.toml"]


@pytest.fixture(scope="module")
def small_runs(cli, tmp_path_factory):
    """The `small` preset with breaks early (mu = 0.3, eps_max = 0.02 to keep it short),
    run by the CLI and from Python on the CPU."""
    d = tmp_path_factory.mktemp("runs")
    sets = ["contact.mu=0.3", "loading.eps_max=0.02"]
    args = [a for s in sets for a in ("--set", s)]
    cli("run", "--preset", "small", *args, "--backend", "cpu", "--threads", "2", "--quiet", "--out", d / "cli")
    deck = bdem.Deck.preset("small")
    for s in sets:
        k, v = s.split("=")
        deck.set(k, float(v))
    run = bdem.run(deck, out=d / "py", backend="cpu", threads=1, progress=False)
    return d, run


def test_python_run_writes_the_clis_bytes(small_runs):
    d, run = small_runs
    for f in FILES:
        assert (d / "py" / f).read_bytes() == (d / "cli" / f).read_bytes(), f
    for f in ["stress_strain.csv", "breaks.csv", "summary.json"]:
        assert run.texts[f] == (d / "cli" / f).read_text(), f
    assert (d / "py" / "stress_strain.png").stat().st_size > 0
    assert run.out == d / "py"


def test_arrays_have_the_documented_dtypes_and_shapes(small_runs):
    _, run = small_runs
    c = run.curve
    n = len(c["eps_yy"])
    assert n > 10
    floats = ["eps_yy", "sigma_yy_contacts_pa", "sigma_yy_wall_pa", "sigma_xx_contacts_pa", "sigma_xy_contacts_pa",
              "kinetic_energy_j", "time_s", "sigma_yy_bottom_wall_pa"]
    ints = ["bonds_intact", "broken_tension", "broken_shear", "step"]
    assert list(c) == floats[:5] + ints[:3] + ["kinetic_energy_j", "step", "time_s", "sigma_yy_bottom_wall_pa"]
    for k in floats:
        assert c[k].dtype == np.float64 and c[k].shape == (n,), k
    for k in ints:
        assert c[k].dtype == np.int64 and c[k].shape == (n,), k
    assert np.all(np.diff(c["step"]) > 0)
    assert run.summary["sigma_c_pa"] == pytest.approx(c["sigma_yy_contacts_pa"].max(), rel=0, abs=0) or \
        run.summary["stress_source"] != "contacts"
    b = run.breaks
    m = len(b["step"])
    assert m > 0, "the case must break bonds"
    assert m == run.summary["broken_tension"] + run.summary["broken_shear"] + \
        run.summary["broken_before_loading_tension"] + run.summary["broken_before_loading_shear"]
    assert b["i"].dtype == np.int64 and b["x_m"].dtype == np.float64 and b["mode"].shape == (m,)
    assert set(b["mode"]) <= {"tension", "shear"}


def test_run_without_out_writes_nothing_and_gives_the_same_results(small_runs, tmp_path, monkeypatch):
    d, run = small_runs
    monkeypatch.chdir(tmp_path)
    deck = bdem.Deck.from_toml(d / "cli" / "deck.toml")
    again = bdem.run(deck, backend="cpu", threads=2, progress=False)
    assert list(tmp_path.iterdir()) == []
    assert again.texts == run.texts
    assert again.out is None


def test_bad_arguments_are_clear_errors():
    deck = bdem.Deck.preset("small")
    with pytest.raises(bdem.BackendError, match='backend = "gpu": allowed "auto", "cpu" or "cuda"'):
        bdem.run(deck, backend="gpu", progress=False)
    for bad in [0, -1, 1.5, True]:
        with pytest.raises(ValueError, match="threads"):
            bdem.run(deck, threads=bad, progress=False)


def test_an_interrupt_stops_the_run_and_writes_nothing(tmp_path):
    seen = []

    def progress(phase, done, total, message):
        seen.append(phase)
        if phase == "compression" and done > 0:
            raise KeyboardInterrupt

    out = tmp_path / "run"
    deck = bdem.Deck.preset("small").set("loading.eps_max", 0.02)
    with pytest.raises(KeyboardInterrupt):
        bdem._bdem.run(deck, out, "cpu", 1, progress, False)
    assert "compression" in seen
    assert not out.exists()


def test_progress_reports_each_phase(capsys):
    deck = bdem.Deck.preset("small").set("loading.eps_max", 0.002)
    phases = []
    bdem._bdem.run(deck, None, "cpu", 2, lambda p, d, t, m: phases.append((p, d, t)), False)
    names = [p for p, _, _ in phases]
    assert "compression" in names and names.index("compression") > 0
    bdem.run(deck, backend="cpu", progress=True)
    assert "compression" in capsys.readouterr().err


def test_ctrl_c_stops_a_run_and_writes_nothing(tmp_path):
    """A real SIGINT (what Ctrl-C sends) while the run computes with the GIL released:
    the waiting thread sees it within 50 ms, the compression stops at its next record,
    `KeyboardInterrupt` is raised and the run folder is not written."""
    import os
    import signal
    import threading

    out = tmp_path / "run"
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            bdem.run("small", out=out, backend="cpu", threads=1, progress=False)
    finally:
        timer.cancel()
    assert not out.exists()


def test_study_results_read_a_stored_study(root):
    """The full-size unconfined study in docs/: 400 rows, the axes and measures with their
    dtypes, the values exactly those of the CSV text."""
    t = bdem.study_results(root / "docs" / "study" / "full-size" / "unconfined")
    assert len(t["run_id"]) == 400
    assert t["index"].dtype == np.int64 and t["sigma_c_pa"].dtype == np.float64
    assert set(np.unique(t["d_crit"])) == {0.01, 0.03, 0.05, 0.07}
    assert t["peak_at_end_of_curve"].dtype == np.bool_ and t["run_id"].dtype.kind == "U"
    first = (root / "docs" / "study" / "full-size" / "unconfined" / "results.csv").read_text().splitlines()
    header, row = first[0].split(","), first[1].split(",")
    assert t["sigma_c_pa"][0] == float(row[header.index("sigma_c_pa")])
    with pytest.raises(FileNotFoundError):
        bdem.study_results(root / "no-such-study")


def test_no_leak_across_1000_small_runs():
    """1000 runs of a 30-particle deck (about 0.05 s each): the Python heap (tracemalloc)
    grows by less than 1 MB from run 100 to run 1000 when each Run is dropped, and a
    dropped Run is freed at once (no reference cycle keeps it: a weak reference dies
    without the cyclic collector); the process's resident memory (the engine's Rust heap
    included) grows by less than 16 MB over the same 900 runs (a leak of 18 kB a run, a
    fraction of one run's system and curve, would exceed it)."""
    import gc
    import tracemalloc
    import weakref

    deck = (
        bdem.Deck.preset("small")
        .set("sample.n_particles", 30)
        .set("sample.box_width_m", 2e-4)
        .set("loading.eps_max", 0.002)
    )
    gc.disable()
    try:
        tracemalloc.start()
        for k in range(1000):
            r = bdem.run(deck, backend="cpu", threads=1, progress=False)
            if k == 99:
                base = tracemalloc.get_traced_memory()[0]
                rss0 = _resident_bytes()
            ref = weakref.ref(r)
            del r
            assert ref() is None, f"run {k} is kept alive by a reference cycle"
        grown = tracemalloc.get_traced_memory()[0] - base
        rss = _resident_bytes() - rss0
        tracemalloc.stop()
    finally:
        gc.enable()
    assert grown < 1_000_000, f"the Python heap grew by {grown} bytes over 900 runs"
    assert rss < 16 * 2**20, f"resident memory grew by {rss} bytes over 900 runs"


def _resident_bytes() -> int:
    """Resident set size of this process (Linux /proc/self/statm, pages)."""
    import os

    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
