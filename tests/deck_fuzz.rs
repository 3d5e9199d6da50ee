//! Fuzzing of the deck parser and validator: random decks made by mutating the paper
//! preset (values of every type at every key, unknown keys, broken syntax) and random
//! `--set` overrides. No input may panic, and every refusal must name what is wrong: a
//! deck key, the TOML syntax, or the override. 20000 cases by default (a few seconds);
//! `BDEM_FUZZ_CASES=N` runs more, `BDEM_FUZZ_SEED=S` another stream.

use bdem::deck::{presets::preset, Deck};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const KEYS: &[&str] = &[
    "version",
    "sample.n_particles",
    "sample.r_min_m",
    "sample.r_max_m",
    "sample.density_kg_per_m3",
    "sample.box_width_m",
    "sample.box_height_m",
    "sample.thickness_m",
    "sample.seed",
    "contact.k_r_n_per_m",
    "contact.k_a_n_per_m",
    "contact.k_t_over_k_r",
    "contact.d_crit_over_r_max",
    "contact.mu",
    "contact.mu_wall",
    "contact.tangential_rotation",
    "damping.model",
    "damping.gamma",
    "damping.c_kg_per_s",
    "damping.c_per_radius_kg_per_s_m",
    "gravity.g_m_per_s2",
    "time.dt_s",
    "time.fraction_of_bound",
    "neighbor.skin_over_r_min",
    "walls.radius_m",
    "walls.spacing_over_diameter",
    "walls.unconfined_margin_over_width",
    "packing.method",
    "packing.particle_order",
    "packing.settle_max_steps",
    "packing.post_bond_max_steps",
    "packing.settle_rms_speed_m_per_s",
    "loading.confinement",
    "loading.wall_speed_m_per_s",
    "loading.eps_max",
    "loading.stop_below_peak_fraction",
    "loading.stop_window_strain",
    "loading.record_every_strain",
    "measure.stress_source",
    "watchdog.check_every_steps",
    "watchdog.max_overlap_over_r_min",
    "watchdog.max_rms_speed_over_p_wave",
    "sample.unknown_key",
    "nonsense",
    "sample",
    "contact.mu.deeper",
];

fn random_value(r: &mut ChaCha8Rng) -> String {
    match r.gen_range(0..14) {
        0 => "nan".into(),
        1 => "inf".into(),
        2 => "-inf".into(),
        3 => format!("{}", r.gen_range(-1e3..1e3)),
        4 => format!("{:e}", r.gen::<f64>() * 10f64.powi(r.gen_range(-30..30))),
        5 => format!("-{:e}", r.gen::<f64>() * 10f64.powi(r.gen_range(-30..30))),
        6 => format!("{}", r.gen::<i64>()),
        7 => format!("{}", r.gen_range(0..100)),
        8 => ["true", "false"][r.gen_range(0..2)].into(),
        9 => format!(
            "\"{}\"",
            ["keep-norm", "project", "confined", "unconfined", "constant", "none", "morton", "deposition", "x", ""]
                [r.gen_range(0..10)]
        ),
        10 => "[1, 2, 3]".into(),
        11 => "{ a = 1 }".into(),
        12 => "1979-05-27".into(),
        _ => "0".into(),
    }
}

fn mutate_text(r: &mut ChaCha8Rng, text: &str) -> String {
    let mut b: Vec<char> = text.chars().collect();
    for _ in 0..r.gen_range(1..4) {
        if b.is_empty() {
            break;
        }
        let k = r.gen_range(0..b.len());
        match r.gen_range(0..3) {
            0 => {
                b.remove(k);
            }
            1 => b.insert(k, ['[', ']', '=', '"', '\n', '.', '#', 'x', '0', '\''][r.gen_range(0..10)]),
            _ => b[k] = ['[', ']', '=', '"', ' ', '.', '9'][r.gen_range(0..7)],
        }
    }
    b.into_iter().collect()
}

/// A refusal must say what it refuses (a missing `version` is named as that key).
fn names_the_problem(msg: &str) -> bool {
    msg.contains("deck key `")
        || msg.contains("deck is not valid TOML")
        || msg.contains("--set ")
        || msg.contains("the deck has no `version` key")
}

#[test]
fn random_decks_never_panic_and_every_refusal_names_its_key() {
    let cases: u64 = std::env::var("BDEM_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(20_000);
    let seed: u64 = std::env::var("BDEM_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(7);
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let base = preset("paper").unwrap();
    let (mut accepted, mut refused) = (0u64, 0u64);
    for case in 0..cases {
        let mut overrides = Vec::new();
        for _ in 0..r.gen_range(0..4) {
            let key = KEYS[r.gen_range(0..KEYS.len())];
            overrides.push(match r.gen_range(0..10) {
                0 => key.to_string(),
                1 => format!("={}", random_value(&mut r)),
                _ => format!("{key}={}", random_value(&mut r)),
            });
        }
        let text = if r.gen_range(0..4) == 0 { mutate_text(&mut r, base) } else { base.to_string() };
        let outcome = std::panic::catch_unwind(|| {
            let d = Deck::from_toml_with_overrides(&text, &overrides)?;
            // Everything downstream of an accepted deck must work too.
            let _ = (d.hash(), d.to_toml(), d.time_step_bound().explain(), d.material_law(), d.watchdog());
            d.check_time_step(false).map(|_| ())
        });
        match outcome {
            Err(_) => panic!("case {case} panicked: text {text:?}, overrides {overrides:?}"),
            Ok(Ok(())) => accepted += 1,
            Ok(Err(e)) => {
                refused += 1;
                let msg = e.to_string();
                assert!(names_the_problem(&msg), "case {case}: refusal without a key: {msg}\n{overrides:?}");
            }
        }
    }
    eprintln!("deck fuzz: {cases} cases (seed {seed}): {accepted} accepted, {refused} refused with a named key");
    assert!(accepted > 0 && refused > 0, "the generator must produce both");
}
