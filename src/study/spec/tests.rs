//! Tests of the study files.

use super::*;

/// The description is words about the study, not the study: two specs that differ only
/// there are the same experiment (a folder stays resumable); any other key differs.
#[test]
fn same_experiment_ignores_only_the_description() {
    let a = StudySpec::load("paper").unwrap();
    let mut b = a.clone();
    b.description = "other words".into();
    assert!(a.same_experiment(&b) && a != b);
    b.realizations += 1;
    assert!(!a.same_experiment(&b));
}

fn paper() -> StudySpec {
    StudySpec::load("paper").unwrap()
}

/// The paper study is the experiment of docs/model.md §8: 4 x 5 x 4 combinations, 5
/// realizations, 400 runs with distinct ids, seeds 1..=5 shared by every combination.
/// `e_form` takes the three forms, refuses others naming the key, and is left out of
/// the resolved study when it is the default (older folders' study.toml still match).
#[test]
fn e_form_is_a_study_key_omitted_when_default() {
    let base = paper().to_toml();
    assert!(!base.contains("e_form"));
    for (v, want) in [("band", EForm::Band), ("set", EForm::Set), ("initial", EForm::Initial)] {
        let t = base.replacen("seed_base = 1", &format!("seed_base = 1\ne_form = \"{v}\""), 1);
        let s = StudySpec::from_toml(&t, "test", None).unwrap();
        assert_eq!(s.e_form, want);
        assert_eq!(s.to_toml().contains("e_form"), want != EForm::Band);
    }
    let t = base.replacen("seed_base = 1", "seed_base = 1\ne_form = \"slope\"", 1);
    let e = StudySpec::from_toml(&t, "test", None).unwrap_err().to_string();
    assert!(e.contains("e_form") && e.contains("slope"), "{e}");
}

#[test]
fn paper_study_expands_to_400_runs() {
    let s = paper();
    let runs = s.expand().unwrap();
    assert_eq!(runs.len(), 400);
    let ids: std::collections::HashSet<_> = runs.iter().map(|r| r.id.clone()).collect();
    assert_eq!(ids.len(), 400);
    assert_eq!(runs[0].id, "d_crit=0.01__k_t=0.1__mu=0__r1");
    assert_eq!(runs[399].id, "d_crit=0.07__k_t=1__mu=0.5__r5");
    let r = runs.iter().find(|r| r.id == "d_crit=0.05__k_t=1__mu=0.1__r3").unwrap();
    assert_eq!((r.deck.contact.d_crit_over_r_max, r.deck.contact.k_t_over_k_r, r.deck.contact.mu), (0.05, 1.0, 0.1));
    assert_eq!(r.deck.sample.seed, 3);
    assert_eq!(r.deck.sample.n_particles, 4000);
    for (k, r) in runs.iter().enumerate() {
        assert_eq!(r.index, k);
        assert_eq!(r.seed, u64::from(r.realization));
    }
}

/// Shards partition the runs: every run in exactly one shard.
#[test]
fn shards_partition_the_runs() {
    for n in 1..=7 {
        let shards: Vec<Shard> = (1..=n).map(|i| Shard::parse(&format!("{i}/{n}")).unwrap()).collect();
        for k in 0..400 {
            assert_eq!(shards.iter().filter(|s| s.contains(k)).count(), 1);
        }
    }
}

#[test]
fn bad_shards_are_refused_with_the_range() {
    for (s, want) in [("0/4", "I in 1..=4"), ("5/4", "I in 1..=4"), ("1/0", "N must be at least 1"), ("x", "no `/`")] {
        let e = Shard::parse(s).unwrap_err().to_string();
        assert!(e.contains(&format!("`--shard` = {s}")) && e.contains(want), "{e}");
    }
}

#[test]
fn subsets_keep_axis_order_and_refuse_unknown_values() {
    let mut s = paper();
    s.apply_subset("mu=0.5,0").unwrap();
    s.apply_subset("contact.k_t_over_k_r=1.0,0.1").unwrap();
    assert_eq!(s.axis_named("mu").unwrap().values, vec![0.0, 0.5]);
    assert_eq!(s.axis_named("k_t").unwrap().values, vec![0.1, 1.0]);
    assert_eq!(s.run_count(), 4 * 2 * 2 * 5);
    let e = paper().apply_subset("mu=0.2").unwrap_err().to_string();
    assert!(e.contains("`--subset mu` = 0.2") && e.contains("one of 0, 0.1, 0.3, 0.5"), "{e}");
    let e = paper().apply_subset("nope=1").unwrap_err().to_string();
    assert!(e.contains("d_crit (contact.d_crit_over_r_max)"), "{e}");
    let e = paper().apply_subset("mu").unwrap_err().to_string();
    assert!(e.contains("AXIS=V1,V2"), "{e}");
}

#[test]
fn particles_scale_the_box_like_the_small_preset() {
    let mut s = paper();
    s.set_particles(300).unwrap();
    let d = s.base_deck().unwrap();
    assert_eq!(d.sample.n_particles, 300);
    // small.toml: 345 x 690 um (rounded) for 300 particles.
    assert!((d.sample.box_width_m - 345.0e-6).abs() < 0.1e-6, "{}", d.sample.box_width_m);
    assert!((d.sample.box_height_m - 690.0e-6).abs() < 0.2e-6, "{}", d.sample.box_height_m);
}

#[test]
fn unknown_keys_and_bad_values_name_the_key() {
    let text = embedded("paper").unwrap();
    let bad = text.replacen("realizations = 5", "realizations = 5\nrealisations = 3", 1);
    let e = StudySpec::from_toml(&bad, "t", None).unwrap_err().to_string();
    assert!(e.contains("unknown field `realisations`"), "{e}");
    let bad = text.replacen("realizations = 5", "realizations = 0", 1);
    let e = StudySpec::from_toml(&bad, "t", None).unwrap_err().to_string();
    assert!(e.contains("`realizations` = 0") && e.contains("1..=10000"), "{e}");
    let bad = text.replacen("key = \"contact.mu\"", "key = \"contact.muu\"", 1);
    let e = StudySpec::from_toml(&bad, "t", None).unwrap_err().to_string();
    assert!(e.contains("`axis[2].key` = contact.muu"), "{e}");
    let bad = text.replacen("values = [0.0, 0.1, 0.3, 0.5]", "values = [0.0, -0.1]", 1);
    let e = StudySpec::from_toml(&bad, "t", None).unwrap_err().to_string();
    assert!(e.contains("contact.mu") && e.contains("-0.1"), "{e}");
    let bad = text.replacen("vary = \"d_crit\"", "vary = \"dcrit\"", 1);
    let e = StudySpec::from_toml(&bad, "t", None).unwrap_err().to_string();
    assert!(e.contains("`figure3[0].vary` = dcrit") && e.contains("d_crit, k_t, mu"), "{e}");
}

/// The resolved study (base deck inlined) expands to the same decks.
#[test]
fn resolved_study_round_trips() {
    let mut s = paper();
    s.apply_subset("d_crit=0.01").unwrap();
    s.set_particles(200).unwrap();
    let r = s.resolved().unwrap();
    let back = StudySpec::from_toml(&r.to_toml(), "t", None).unwrap();
    assert_eq!(back, r);
    let a = s.expand().unwrap();
    let b = back.expand().unwrap();
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.id, y.id);
        assert_eq!(x.deck.hash(), y.deck.hash());
    }
}
