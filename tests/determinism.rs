//! Determinism: the same deck and seed give byte-identical CSV and JSON whatever the
//! thread count (pair forces are summed per particle in a fixed order, no atomics).

use bdem::deck::{presets::preset, Deck};
use bdem::output::run_dir::write_run;
use bdem::protocol::{run, Quiet, RunOptions};

fn run_with_threads(threads: usize, dir: &std::path::Path) {
    let deck = Deck::from_toml_with_overrides(
        preset("small").unwrap(),
        &[
            "loading.eps_max=0.022".into(),
            "loading.wall_speed_m_per_s=0.4".into(),
            "loading.stop_below_peak_fraction=0".into(),
        ],
    )
    .unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let r = pool.install(|| run(&deck, &RunOptions::default(), &mut Quiet)).unwrap();
    assert!(r.summary.broken_shear + r.summary.broken_tension > 0, "the case must include bond breaks");
    write_run(dir, &r).unwrap();
}

#[test]
fn same_bytes_with_one_and_two_threads() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    run_with_threads(1, a.path());
    run_with_threads(2, b.path());
    for f in ["stress_strain.csv", "breaks.csv", "summary.json", "deck.toml"] {
        let x = std::fs::read(a.path().join(f)).unwrap();
        let y = std::fs::read(b.path().join(f)).unwrap();
        assert!(!x.is_empty());
        assert!(x == y, "{f} differs between 1 and 2 threads");
    }
}
