//! Tests of the parent module.

use super::*;
use crate::deck::presets::preset;
use crate::deck::Deck;
use crate::protocol::{prepare, LoadingPhase, Quiet, RunOptions};

fn small() -> (Deck, LoadingPhase) {
    let deck = Deck::from_toml_with_overrides(
        preset("small").unwrap(),
        &["sample.n_particles=60".into(), "packing.settle_max_steps=200".into()],
    )
    .unwrap();
    let prep = prepare(&deck, &RunOptions::default(), &mut Quiet).unwrap();
    let c = LoadingPhase::start(prep, &deck).unwrap();
    (deck, c)
}

fn setup(c: &LoadingPhase) -> SampleSetup {
    SampleSetup {
        eps_max: 0.1,
        stop_fraction: 0.6,
        stop_window: 0.002,
        stress_wall: false,
        thickness: 1e-5,
        limits: (1.0, 1.0),
        max_steps: 10,
        rec_capacity: 4,
        y_top_pre: c.system.particles.pos[c.top].y,
    }
}

/// Two copies of a sample in a batch: the second is the first shifted by its particle
/// count; the pair list read back equals the system's, history and bonds included; the
/// twin of every slot of a neighbour j < i is the pair's canonical slot, in j's list, and
/// twins point at each other.
#[test]
fn round_trip_keeps_the_system() {
    let (_, c) = small();
    let st = [setup(&c), setup(&c)];
    let b = build(&[&c, &c], &st).unwrap();
    let n = c.system.particles.len();
    assert_eq!(b.sample_of.len(), 2 * n);
    assert_eq!(b.params[1].p0 as usize, n);
    for s in 0..2 {
        let pairs = pairs_of(&b, s, &b.pair_state);
        assert_eq!(pairs, c.system.neighbors.pairs, "sample {s}");
    }
    let m = b.m as usize;
    for i in 0..2 * n {
        let (p0, p1) = if i < n { (0, n) } else { (n, 2 * n) };
        for k in 0..b.nb_split[i] as usize {
            let j = b.nb_j[slot_index(p0, p1, m, i, k)] as usize;
            let cs = b.nb_twin[slot_index(p0, p1, m, i, k)] as usize;
            assert!((p0 * m..p1 * m).contains(&cs), "the canonical slot lies in the sample's slots");
            assert_eq!(p0 + (cs - p0 * m) % (p1 - p0), j, "the canonical slot is one of j's");
            let row = (cs - p0 * m) / (p1 - p0);
            assert!(row >= b.nb_split[j] as usize && row < b.nb_count[j] as usize);
            assert_eq!(b.nb_j[cs] as usize, i);
        }
        for k in 0..b.nb_count[i] as usize {
            let at = slot_index(p0, p1, m, i, k);
            assert_eq!(b.nb_twin[b.nb_twin[at] as usize] as usize, at, "twins point at each other");
        }
    }
    assert!(c.system.bonds.intact() > 0);
    assert_eq!(b.params[1].ev_offset as usize, c.system.bonds.intact());
}

/// The slots of a sample are its own and each is used once: slot_index maps
/// [p0, p1) x [0, M) one to one onto [p0 M, p1 M), row k contiguous.
#[test]
fn slot_index_is_a_bijection_onto_the_samples_slots() {
    let (p0, p1, m) = (7usize, 20usize, 24usize);
    let mut seen = vec![false; p1 * m];
    for i in p0..p1 {
        for k in 0..m {
            let at = slot_index(p0, p1, m, i, k);
            assert!((p0 * m..p1 * m).contains(&at) && !seen[at], "i {i} k {k} -> {at}");
            seen[at] = true;
        }
    }
    assert!(seen[p0 * m..].iter().all(|&x| x));
    assert_eq!(slot_index(p0, p1, m, p0 + 1, 3) - slot_index(p0, p1, m, p0, 3), 1, "row k is contiguous");
}

/// Every struct has the size that kernels/batch.cuh asserts.
#[test]
fn struct_sizes_match_the_header() {
    let header = include_str!("../../../kernels/batch.cuh");
    for (name, size) in batch_layout() {
        let line = format!("static_assert(sizeof({name}) == {size}, \"{name} layout\");");
        assert!(header.contains(&line), "kernels/batch.cuh lacks `{line}`");
    }
}

#[test]
fn slot_limit_matches_the_kernel() {
    let k = include_str!("../../../kernels/neighbor_list.cuh");
    assert!(k.contains(&format!("#define BDEM_MAX_SLOTS {MAX_SLOTS}")));
}

#[test]
fn slots_leave_room() {
    assert_eq!(slots_for(0), 24);
    assert_eq!(slots_for(17), 32);
    assert_eq!(slots_for(30), 40);
}
