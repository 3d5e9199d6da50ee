"""The diametral test from Python: its results in `Run.diametral`, its force-displacement
table as numpy arrays, and the CLI's bytes for its files."""

import numpy as np
import pytest

import bdem


def test_diametral_run_has_its_results_and_the_clis_bytes(cli, tmp_path):
    cli("run", "--preset", "diametral", "--backend", "cpu", "--threads", "2", "--quiet", "--out", tmp_path / "cli")
    run = bdem.run("diametral", out=tmp_path / "py", backend="cpu", threads=2, progress=False)
    for f in ["force_displacement.csv", "summary.json", "stress_strain.csv", "breaks.csv", "deck.toml"]:
        assert run.texts[f] == (tmp_path / "cli" / f).read_text(), f
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    d = run.diametral
    assert d is not None and run.summary["test"] == "diametral"
    f, dia, t = d["peak_force_n"], d["diameter_m"], d["thickness_m"]
    assert d["tensile_strength_pa"] == pytest.approx(2 * f / (np.pi * dia * t), rel=1e-12)
    assert d["line_load_n_per_mm"] == pytest.approx(f / (t * 1e3), rel=1e-12)
    fd = run.force_displacement
    n = len(run.curve["eps_yy"])
    assert list(fd)[:3] == ["displacement_m", "force_top_n", "force_bottom_n"]
    assert fd["force_top_n"].shape == (n,) and fd["step"].dtype == np.int64
    assert fd["force_top_n"].max() == pytest.approx(f, rel=1e-12)
    assert "sigma_t" in repr(run)
    assert (tmp_path / "py" / "disc_broken_bonds.png").stat().st_size > 0


def test_uniaxial_run_has_no_diametral_section():
    run = bdem.run(bdem.Deck.preset("small").set("loading.eps_max", 0.002), backend="cpu", threads=1, progress=False)
    assert run.diametral is None and run.force_displacement is None
    assert "test" not in run.summary and "force_displacement.csv" not in run.texts
