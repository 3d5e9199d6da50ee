//! `packing.particle_order = "morton"` relabels the sample and changes no physics
//! (src/protocol/order.rs): the same deck run in deposition order and in Morton order gives
//! the same radii, the same bonds, the same breaks at the same steps and the same curve.
//!
//! Reference: the deposition-order run itself (a closed-form statement: a permutation of
//! the particles leaves every equation of docs/model.md unchanged). Only the order of each
//! particle's force sum differs, i.e. rounding, of relative size ~1e-16 per step, which
//! the dynamics carries over the ~1e5 steps of settling, relaxation and compression.
//! Measured on this case (2026-12-20; the `small` preset to eps = 0.03, 9 breaks): stress
//! columns within 4.4e-12 of their largest value, sigma_c and E within 3.6e-13, break
//! centres within 6.5e-18 m (the whole `small` run to eps = 0.1, 100 breaks: 2.4e-12,
//! 3.1e-13 and 3.1e-17 m). The bounds below (1e-9 relative, 1e-12 m = 1e-7 R_min) leave a
//! margin of over 200 on that and stay
//! far below what a change of physics gives: one bond more or less among the sample's
//! ~590 moves the stress by ~1e-3, and a break a step earlier or later fails the exact
//! step comparison.

mod common;

use bdem::deck::{presets::preset, Deck, ParticleOrder};
use bdem::physics::particles::Group;
use bdem::protocol::{compress, prepare, Quiet, RunOptions};
use common::tol::{assert_rel, rel_to_expected};

fn deck(order: &str) -> Deck {
    Deck::from_toml_with_overrides(
        preset("small").unwrap(),
        &[
            "loading.eps_max=0.03".into(),
            "loading.stop_below_peak_fraction=0".into(),
            format!("packing.particle_order={order}"),
        ],
    )
    .unwrap()
}

/// Relative difference of two columns against the larger magnitude of the first.
fn column_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let d = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    if scale > 0.0 {
        d / scale
    } else {
        d
    }
}

#[test]
fn morton_order_is_a_relabelling_of_the_same_run() {
    let (dep, mor) = (deck("deposition"), deck("morton"));
    assert_eq!(mor.packing.particle_order, ParticleOrder::Morton);
    assert_ne!(dep.hash(), mor.hash(), "the order is part of the deck");

    // The same discs: the material radii are a permutation, in a different order.
    let opts = RunOptions::default();
    let pa = prepare(&dep, &opts, &mut Quiet).unwrap();
    let pb = prepare(&mor, &opts, &mut Quiet).unwrap();
    let radii = |s: &bdem::physics::system::System| -> Vec<f64> {
        let p = &s.particles;
        (0..p.len()).filter(|&i| p.group[i] == Group::Material).map(|i| p.radius[i]).collect()
    };
    let (ra, rb) = (radii(&pa.system), radii(&pb.system));
    assert_ne!(ra, rb, "Morton order must move particles on this sample");
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v
    };
    assert_eq!(sorted(ra), sorted(rb), "the same radii");
    assert_eq!(pa.n_bonds, pb.n_bonds, "the same number of bonds");

    let a = compress(pa, &dep, &mut Quiet).unwrap();
    let b = compress(pb, &mor, &mut Quiet).unwrap();
    assert!(!a.breaks.is_empty(), "the case must break bonds");
    assert_eq!(a.records.len(), b.records.len());
    // Steps, bond counts and break counts exactly; the stresses to rounding.
    for (x, y) in a.records.iter().zip(&b.records) {
        assert_eq!(
            (x.step, x.bonds_intact, x.broken_tension, x.broken_shear),
            (y.step, y.bonds_intact, y.broken_tension, y.broken_shear)
        );
    }
    type Column = fn(&bdem::protocol::Record) -> f64;
    let columns: [(&str, Column); 5] = [
        ("eps_yy", |r| r.eps_yy),
        ("sigma_yy_contacts", |r| r.sigma_yy_contacts_pa),
        ("sigma_yy_wall", |r| r.sigma_yy_wall_pa),
        ("sigma_xx_contacts", |r| r.sigma_xx_contacts_pa),
        ("sigma_xy_contacts", |r| r.sigma_xy_contacts_pa),
    ];
    for (name, f) in columns {
        let d = column_diff(&a.records.iter().map(f).collect::<Vec<_>>(), &b.records.iter().map(f).collect::<Vec<_>>());
        println!("{name}: max difference {d:.2e} of the largest value");
        assert!(d <= 1e-9, "{name}: deposition and Morton order differ by {d:e} of the largest value");
    }
    // The same bonds break at the same steps and places (the indices are relabelled).
    let key = |r: &bdem::physics::bond::BreakRecord| (r.step, r.mode as u8, r.x_m, r.y_m);
    let mut ba: Vec<_> = a.breaks.iter().map(key).collect();
    let mut bb: Vec<_> = b.breaks.iter().map(key).collect();
    ba.sort_by(|p, q| (p.0, p.1, p.2).partial_cmp(&(q.0, q.1, q.2)).unwrap());
    bb.sort_by(|p, q| (p.0, p.1, p.2).partial_cmp(&(q.0, q.1, q.2)).unwrap());
    assert_eq!(ba.len(), bb.len());
    let mut worst = 0.0f64;
    for (p, q) in ba.iter().zip(&bb) {
        assert_eq!((p.0, p.1), (q.0, q.1), "a break at another step or in another mode");
        worst = worst.max((p.2 - q.2).abs()).max((p.3 - q.3).abs());
    }
    println!("{} breaks, centres within {worst:.2e} m", ba.len());
    assert!(worst <= 1e-12, "break centres differ by {worst:e} m");
    let (sa, sb) = (&a.summary, &b.summary);
    // Relative to the Morton-order run's value (the denominator this test has used).
    assert_rel(sa.sigma_c_pa, sb.sigma_c_pa, 1e-9, "sigma_c, deposition order against Morton order");
    let (ea, eb) = (sa.youngs_modulus_pa.unwrap(), sb.youngs_modulus_pa.unwrap());
    assert_rel(ea, eb, 1e-9, "E, deposition order against Morton order");
    println!(
        "sigma_c {:.2e}, E {:.2e} relative",
        rel_to_expected(sa.sigma_c_pa, sb.sigma_c_pa),
        rel_to_expected(ea, eb)
    );
}

/// A value off the list is refused with the key and the allowed values; the default is
/// left out of the resolved deck, so the hash of every deck written before the key
/// existed (and of the study runs stored under it) stays the same, while "morton" is
/// written out and changes the hash.
#[test]
fn particle_order_key_is_checked_and_the_default_keeps_old_hashes() {
    let e = Deck::from_toml_with_overrides(preset("small").unwrap(), &["packing.particle_order=hilbert".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("packing.particle_order") && e.contains("hilbert") && e.contains("`deposition` or `morton`"),
        "{e}"
    );
    let plain = Deck::from_toml(preset("small").unwrap()).unwrap();
    assert!(!plain.to_toml().contains("particle_order"), "{}", plain.to_toml());
    let explicit =
        Deck::from_toml_with_overrides(preset("small").unwrap(), &["packing.particle_order=deposition".into()])
            .unwrap();
    assert_eq!(plain.hash(), explicit.hash());
    assert!(deck("morton").to_toml().contains("particle_order = \"morton\""));
    // A deck written before the key existed reads as deposition order.
    assert_eq!(Deck::from_toml(&plain.to_toml()).unwrap().packing.particle_order, ParticleOrder::Deposition);
}
