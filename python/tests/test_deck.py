"""Decks from Python: the same keys, overrides, validation and messages as the CLI."""

import math

import pytest

import bdem


def test_presets_are_listed_and_load():
    names = bdem.presets()
    assert {"paper", "small"} <= set(names)
    for name in names:
        d = bdem.Deck.preset(name)
        assert d.origin == f"preset:{name}"
        assert "version = 1" in d.to_toml()


def test_unknown_preset_names_the_known_ones():
    with pytest.raises(bdem.DeckError, match="unknown preset `nope`; known: paper, small"):
        bdem.Deck.preset("nope")


def test_resolved_toml_and_hash_are_the_clis(cli):
    d = bdem.Deck.preset("small").set("contact.mu", 0.3).set("damping.model", "local")
    out = cli("check", "preset:small", "--set", "contact.mu=0.3", "--set", "damping.model=local").stdout
    assert out.startswith(d.to_toml())
    assert d.overrides == ["contact.mu=0.3", "damping.model=local"]
    assert d.get("contact.mu") == 0.3
    assert d.get("damping.model") == "local"
    assert isinstance(d.get("sample.n_particles"), int)
    assert isinstance(d.get("contact"), dict)
    with pytest.raises(KeyError):
        d.get("contact.nope")


def test_set_takes_python_values_exactly():
    d = bdem.Deck.preset("small")
    x = 0.1 + 0.2  # not a short decimal: the override must keep every bit
    assert d.set("contact.mu", x).get("contact.mu") == x
    assert d.set("sample.seed", 7).get("sample.seed") == 7
    assert d.set("packing.particle_order", "morton").get("packing.particle_order") == "morton"


def test_a_refused_set_names_key_value_range_and_leaves_the_deck(cli):
    d = bdem.Deck.preset("small")
    before = d.hash()
    with pytest.raises(bdem.DeckError) as e:
        d.set("contact.mu", -0.1)
    assert isinstance(e.value, ValueError)
    clim = cli("check", "preset:small", "--set", "contact.mu=-0.1", check=False)
    assert clim.returncode != 0
    assert str(e.value) in clim.stderr
    assert "deck key `contact.mu` = -0.1 is out of range" in str(e.value)
    assert d.hash() == before
    with pytest.raises(bdem.DeckError, match="a number, true/false or a string"):
        d.set("contact.mu", [1, 2])


def test_every_bad_deck_of_the_cli_tests_raises_the_clis_message(root, cli, tmp_path):
    bad = sorted((root / "tests" / "decks" / "bad").glob("*.toml"))
    assert len(bad) > 10
    for path in bad:
        rel = path.relative_to(root)
        p = cli("run", "--deck", rel, "--out", tmp_path / path.stem, check=False)
        assert p.returncode != 0, rel
        assert not (tmp_path / path.stem).exists(), rel
        with pytest.raises(bdem.DeckError) as e:
            # a deck whose only fault is its time step reads, and is refused by run()
            # before anything runs, as `bdem run` refuses it
            d = bdem.Deck.from_toml(rel)
            assert not d.check()["stable"], rel
            bdem.run(d, progress=False)
        # the CLI prints `error: <message>`; the exception is the message, with the
        # option that runs an unstable time step named as run()'s argument
        cli_words = str(e.value).replace("allow_unstable_dt=True", "--allow-unstable-dt")
        assert cli_words in p.stderr, (rel, str(e.value), p.stderr)


def test_check_gives_the_bound_and_the_estimate(cli):
    c = bdem.Deck.preset("paper").check()
    assert c["stable"] and math.isclose(c["fraction_of_bound"], c["dt_s"] / c["bound_s"])
    out = cli("check", "preset:paper").stdout
    assert f"# time step: {c['dt_s']:.4e} s" in out
    assert f"compression ~ {c['compression']}" in out
    assert "docs/model.md" in c["bound"]


def test_repr_names_origin_overrides_and_hash():
    d = bdem.Deck.preset("small").set("contact.mu", 0.5)
    r = repr(d)
    assert r.startswith("<bdem.Deck preset:small --set contact.mu=0.5 hash ") and d.hash()[:12] in r
    assert d.copy().hash() == d.hash()
