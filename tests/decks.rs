//! Good and bad decks (tests/decks/): every good deck is accepted; every bad deck is
//! refused before any work with the text given in its `# expect:` lines (the key, the
//! value and the allowed range). Adding a case adds a file, not a test. Every bad deck's
//! whole message is also kept as an insta snapshot (`tests/snapshots/decks__bad_deck_messages.snap`):
//! a message that changes, on purpose or not, fails the test until the snapshot is
//! reviewed (README, "Snapshots").

use bdem::deck::Deck;
use std::path::Path;

fn decks(kind: &str) -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/decks").join(kind);
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&p).unwrap()))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no decks in {}", dir.display());
    v
}

/// Each good deck parses, validates and passes the time-step check.
#[test]
fn good_decks_are_accepted() {
    for (name, text) in decks("good") {
        let d = Deck::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        d.check_time_step(false).unwrap_or_else(|e| panic!("{name}: {e}"));
        // The resolved deck reads back to itself.
        assert_eq!(Deck::from_toml(&d.to_toml()).unwrap(), d, "{name}");
    }
}

/// Each bad deck is refused with every expected message; all the messages, whole, equal
/// their snapshot.
#[test]
fn bad_decks_are_refused_with_the_key_value_and_range() {
    let mut messages = String::new();
    for (name, text) in decks("bad") {
        let expects: Vec<&str> = text.lines().filter_map(|l| l.strip_prefix("# expect: ")).collect();
        assert!(!expects.is_empty(), "{name} has no `# expect:` line");
        let err = match Deck::from_toml(&text) {
            Err(e) => e.to_string(),
            Ok(d) => match d.check_time_step(false) {
                Err(e) => e.to_string(),
                Ok(_) => panic!("{name} was accepted"),
            },
        };
        for e in expects {
            assert!(err.contains(e), "{name}: error\n  {err}\ndoes not contain\n  {e}");
        }
        messages += &format!("{name}:\n{err}\n\n");
    }
    insta::assert_snapshot!("bad_deck_messages", messages);
}

/// No refusal speaks of Rust: no type names (`usize`, `f64`, `bool`, `String`, a
/// `struct`), no serde words (field, variant), no `(top level)` key; a `--set` of the
/// wrong type says what the key takes too.
#[test]
fn bad_deck_errors_speak_of_keys_and_values_not_rust_types() {
    let rust = [
        "usize",
        "isize",
        "u8",
        "u16",
        "u32",
        "u64",
        "i8",
        "i16",
        "i32",
        "i64",
        "f32",
        "f64",
        "bool",
        "String",
        "struct",
        "enum",
        "field",
        "variant",
        "map",
        "sequence",
        "top level",
    ];
    let check = |name: &str, err: &str| {
        // The deck's own words (quoted) may be anything: only the rest is checked.
        let unquoted: String = err.split('`').step_by(2).collect::<Vec<_>>().join(" ");
        for w in unquoted.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()) {
            assert!(!rust.contains(&w), "{name}: `{w}` in\n  {err}");
        }
        assert!(!unquoted.contains("top level"), "{name}: {err}");
    };
    for (name, text) in decks("bad") {
        if let Err(e) = Deck::from_toml(&text) {
            check(&name, &e.to_string());
        }
    }
    for (spec, says) in [
        ("sample.n_particles=-1", "expected an integer from 1 to 50,000,000"),
        ("sample.seed=1.5", "expected a non-negative integer"),
        ("contact.mu=lots", "expected a number"),
        ("loading.confinement=3", "one of the names this key allows"),
    ] {
        let e = Deck::from_toml_with_overrides("version = 1\n", &[spec.into()]).unwrap_err().to_string();
        check(spec, &e);
        assert!(e.contains(says), "--set {spec}: {e}");
    }
}

/// `--set` overrides any key, creates missing sections and is refused for unknown keys.
#[test]
fn overrides_set_keys_and_refuse_unknown_ones() {
    let base = "version = 1\n";
    let d = Deck::from_toml_with_overrides(base, &["contact.mu=0.3".into(), "loading.confinement=unconfined".into()])
        .unwrap();
    assert_eq!(d.contact.mu, 0.3);
    assert_eq!(d.loading.confinement, bdem::deck::Confinement::Unconfined);
    let e = Deck::from_toml_with_overrides(base, &["contact.muu=0.3".into()]).unwrap_err().to_string();
    assert!(e.contains("unknown key `muu`"), "{e}");
    let e = Deck::from_toml_with_overrides(base, &["contact.mu".into()]).unwrap_err().to_string();
    assert!(e.contains("--set contact.mu: expected key=value"), "{e}");
    let e = Deck::from_toml_with_overrides(base, &["version.x=1".into()]).unwrap_err().to_string();
    assert!(e.contains("`version` is not a section"), "{e}");
}

/// A count out of its range is refused in the same words whatever the fault: -5 (read as
/// no `usize`), 0 and 50,000,001 (out of range), 1.5 and "many" (not integers) all say
/// "an integer from 1 to 50,000,000", so a user who fixes the sign is not refused again
/// for the value the first message allowed.
#[test]
fn particle_count_refusals_say_one_range() {
    for v in ["-5", "0", "50000001", "1.5", "\"many\""] {
        let e = Deck::from_toml(&format!("version = 1\n[sample]\nn_particles = {v}\n")).unwrap_err().to_string();
        assert!(e.starts_with("deck key `sample.n_particles`"), "{v}: {e}");
        assert!(e.ends_with("an integer from 1 to 50,000,000"), "{v}: {e}");
        assert!(!e.contains("non-negative"), "{v}: {e}");
    }
    let e = Deck::from_toml_with_overrides("version = 1\n", &["sample.n_particles=-1".into()]).unwrap_err();
    assert!(e.to_string().ends_with("expected an integer from 1 to 50,000,000"), "{e}");
    assert!(Deck::from_toml("version = 1\n[sample]\nn_particles = 50000000\nbox_height_m = 1e3\n").is_ok());
}
