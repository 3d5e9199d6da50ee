"""Validation from Python: `bdem.validate` compares bdem with a peer's stored outputs
(reference_inputs/, no peer binary needed) through the library's validation driver, and
its table is the one `bdem validate ... --references` writes to results.csv, check for
check; refusals are exceptions."""

import csv
import shutil

import pytest

import bdem

CASES = ["head_on", "orbit"]


def test_stored_references_give_the_clis_table(root, cli, tmp_path):
    refs = root / "reference_inputs" / "liggghts"
    cases_dir = root / "validation" / "cases" / "liggghts"
    cli("validate", "liggghts", *CASES, "--references", refs, "--report", tmp_path / "cli")
    rows = bdem.validate("liggghts", CASES, refs, cases_dir=cases_dir, report=tmp_path / "py")
    with open(tmp_path / "cli" / "liggghts" / "results.csv", newline="") as f:
        want = list(csv.DictReader(f))
    assert len(rows) == len(want) > 2
    assert {r["case"] for r in rows} == set(CASES)
    for got, w in zip(rows, want):
        assert list(got) == ["case", "quantity", "bdem", "peer", "error", "criterion", "limit", "pass"]
        assert (got["case"], got["quantity"], got["criterion"]) == (w["case"], w["quantity"], w["criterion"])
        for k in ["bdem", "peer", "error"]:
            assert got[k] == float(w[k]), (got["quantity"], k)
        assert got["pass"] is (w["pass"] == "true")
    assert all(r["pass"] for r in rows), [r for r in rows if not r["pass"]]
    # With `report`, the same report files as the command line's.
    assert (tmp_path / "py" / "liggghts" / "results.csv").read_bytes() == \
        (tmp_path / "cli" / "liggghts" / "results.csv").read_bytes()
    assert (tmp_path / "py" / "VERIFICATION.md").is_file()


def test_default_cases_dir_and_a_frame(root, monkeypatch):
    """Without cases_dir the peer's cases folder relative to the working directory, as for
    the command line; frame=True gives the same rows as a pandas DataFrame."""
    monkeypatch.chdir(root)
    rows = bdem.validate("liggghts", ["head_on"], "reference_inputs/liggghts")
    assert rows and all(r["case"] == "head_on" and r["pass"] for r in rows)
    pd = pytest.importorskip("pandas")
    df = bdem.validate("liggghts", ["head_on"], "reference_inputs/liggghts", frame=True)
    assert isinstance(df, pd.DataFrame) and list(df.columns)[:2] == ["case", "quantity"]
    assert list(df["quantity"]) == [r["quantity"] for r in rows]
    assert list(df["error"]) == [r["error"] for r in rows]


def test_altered_references_unknown_peers_and_missing_binaries_are_refused(root, tmp_path):
    refs = tmp_path / "refs"
    shutil.copytree(root / "reference_inputs" / "liggghts", refs)
    dump = refs / "head_on" / "dump.liggghts"
    dump.write_text(dump.read_text() + " ")
    cases_dir = root / "validation" / "cases" / "liggghts"
    with pytest.raises(bdem.ValidationError, match="does not match its sha256"):
        bdem.validate("liggghts", ["head_on"], refs, cases_dir=cases_dir)
    with pytest.raises(ValueError, match='peer = "pfc": allowed "liggghts" or "yade"'):
        bdem.validate("pfc")
    with pytest.raises(bdem.ValidationError, match="no such case; known: .*head_on"):
        bdem.validate("liggghts", ["no_such_case"], cases_dir=cases_dir)
    with pytest.raises(bdem.ValidationError, match="not found"):
        bdem.validate("liggghts", ["head_on"], cases_dir=cases_dir, binary=tmp_path / "no-liggghts")
