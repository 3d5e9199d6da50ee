//! TEMPORARY (issue 28, removed once the old code is gone): runs the neighbour searches as
//! they were before they moved to `neighbor/` and as they are now, on the same inputs,
//! and asserts the same bytes.

mod old_deposition;

use crate::math::{Real, Vec2};
use crate::neighbor::{NeighborList, NO_BOND};
use crate::particles::{Group, Motion, ParticleSpec, Particles};
use crate::protocol::deposition::{deposit, DepositionBox, DepositionError, Disc};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::HashMap;

/// The engine's grid as it was.
struct OldGrid {
    origin: Vec2,
    cell: Real,
    nx: usize,
    ny: usize,
    sorted: Vec<u32>,
    cell_start: Vec<u32>,
}

impl OldGrid {
    fn build(pos: &[Vec2], active: &[bool], cell: Real) -> OldGrid {
        let (lo, hi) = pos.par_iter().zip(active.par_iter()).filter(|(_, &a)| a).map(|(p, _)| (*p, *p)).reduce(
            || (Vec2::new(Real::INFINITY, Real::INFINITY), Vec2::new(-Real::INFINITY, -Real::INFINITY)),
            |a, b| (Vec2::new(a.0.x.min(b.0.x), a.0.y.min(b.0.y)), Vec2::new(a.1.x.max(b.1.x), a.1.y.max(b.1.y))),
        );
        if !lo.x.is_finite() {
            return OldGrid { origin: Vec2::ZERO, cell, nx: 1, ny: 1, sorted: vec![], cell_start: vec![0, 0] };
        }
        let nxf = ((hi.x - lo.x) / cell).floor() + 1.0;
        let nyf = ((hi.y - lo.y) / cell).floor() + 1.0;
        let (nx, ny) = (nxf as usize, nyf as usize);
        let origin = lo;
        let mut keys: Vec<u64> = pos
            .par_iter()
            .enumerate()
            .filter(|(i, _)| active[*i])
            .map(|(i, p)| {
                let cx = (((p.x - origin.x) / cell) as usize).min(nx - 1);
                let cy = (((p.y - origin.y) / cell) as usize).min(ny - 1);
                (((cy * nx + cx) as u64) << 32) | i as u64
            })
            .collect();
        keys.par_sort_unstable();
        let ncell = nx * ny;
        let cell_start: Vec<u32> =
            (0..=ncell).into_par_iter().map(|c| keys.partition_point(|k| (k >> 32) < c as u64) as u32).collect();
        let sorted = keys.par_iter().map(|k| (*k & 0xffff_ffff) as u32).collect();
        OldGrid { origin, cell, nx, ny, sorted, cell_start }
    }
    fn cell_of(&self, p: Vec2) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) / self.cell).max(0.0) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) / self.cell).max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }
    fn members(&self, cx: usize, cy: usize) -> &[u32] {
        let c = cy * self.nx + cx;
        &self.sorted[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
    }
}

/// The Verlet list's candidate pairs as they were.
fn old_verlet_pairs(p: &Particles, cell: Real, reach_skin: Real) -> Vec<(u32, u32)> {
    let grid = OldGrid::build(&p.pos, &p.active, cell);
    let is_wall = |k: usize| p.motion[k] != Motion::Dynamic && !p.bondable[k];
    let mut out = Vec::new();
    for i in 0..p.len() {
        let mut js = Vec::new();
        if !p.active[i] {
            continue;
        }
        let ri = p.pos[i];
        let (cx, cy) = grid.cell_of(ri);
        let wi = is_wall(i);
        for gy in cy.saturating_sub(1)..=(cy + 1).min(grid.ny - 1) {
            for gx in cx.saturating_sub(1)..=(cx + 1).min(grid.nx - 1) {
                for &j in grid.members(gx, gy) {
                    let ju = j as usize;
                    if ju <= i || (wi && is_wall(ju)) {
                        continue;
                    }
                    let cut = p.radius[i] + p.radius[ju] + reach_skin;
                    if (p.pos[ju] - ri).norm2() < cut * cut {
                        js.push(j);
                    }
                }
            }
        }
        js.sort_unstable();
        out.extend(js.into_iter().map(|j| (i as u32, j)));
    }
    out
}

/// The GPU batch's full lists as they were (`backend/batch.rs::full_lists`).
fn old_full_lists(nl: &NeighborList, n: usize) -> Vec<Vec<(u32, usize)>> {
    let mut lists: Vec<Vec<(u32, usize)>> = vec![Vec::new(); n];
    for (p, list) in lists.iter_mut().enumerate() {
        for &q in &nl.j_pairs[nl.j_start[p] as usize..nl.j_start[p + 1] as usize] {
            list.push((nl.pairs[q as usize].i, q as usize));
        }
        for q in nl.i_start[p] as usize..nl.i_start[p + 1] as usize {
            list.push((nl.pairs[q].j, q));
        }
    }
    lists
}

/// The validation network's pairs as they were (`validate/network.rs`, HashMap grid).
fn old_near_pairs(pos: &[Vec2], r_max: Real, free: &[bool]) -> Vec<(usize, usize)> {
    let cell = 2.0 * r_max + 1e-9;
    let key = |p: Vec2| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    let mut map: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in pos.iter().enumerate() {
        map.entry(key(*p)).or_default().push(i);
    }
    let mut out = Vec::new();
    for (i, p) in pos.iter().enumerate() {
        let (cx, cy) = key(*p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in map.get(&(cx + dx, cy + dy)).map(|v| v.as_slice()).unwrap_or(&[]) {
                    if j <= i || (!free[i] && !free[j]) {
                        continue;
                    }
                    out.push((i, j));
                }
            }
        }
    }
    out
}

/// Random particles: material and wall, some inactive, radii from equal to 4x apart,
/// centres in a box, on exact multiples of a length, or duplicated.
fn particles(seed: u64, n: usize) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r0 = rng.gen_range(0.5..2.0);
    let spread = [1.0, 1.5, 4.0][seed as usize % 3];
    let side = r0 * 2.5 * (n as Real).sqrt() + 1.0;
    let x0 = rng.gen_range(-100.0..100.0);
    let mut specs: Vec<ParticleSpec> = Vec::new();
    for k in 0..n {
        let r = r0 * rng.gen_range(1.0..=spread);
        let pos = match k % 11 {
            0 => Vec2::new(x0 + rng.gen_range(0..8) as Real * r0, rng.gen_range(-3..5) as Real * r0),
            1 if k > 0 => specs[rng.gen_range(0..k)].pos,
            _ => Vec2::new(x0 + rng.gen_range(0.0..side), rng.gen_range(-side / 2.0..side / 2.0)),
        };
        specs.push(if k % 5 == 0 {
            ParticleSpec::wall(pos, r, 1.0, Group::Bottom)
        } else {
            ParticleSpec::material(pos, r, 1.0)
        });
    }
    let mut p = Particles::from_specs(&specs);
    for k in 0..n {
        p.active[k] = rng.gen_range(0..13) != 0;
    }
    p
}

/// The engine's grid and Verlet pairs, and the batch's full lists, are the old ones.
#[test]
fn verlet_pairs_and_full_lists_are_the_old_ones() {
    for seed in 0..60u64 {
        let n = [0, 1, 2, 10, 150, 1200][seed as usize % 6];
        let p = particles(seed, n);
        let (skin, reach) = (0.1 + 0.01 * seed as Real, [0.0, 0.3, 1.0][seed as usize % 3]);
        let mut nl = NeighborList::new(skin, reach);
        nl.rebuild(&p, |_, _| NO_BOND).unwrap();
        let cell = nl.cell_side(&p);
        let new: Vec<(u32, u32)> = nl.pairs.iter().map(|q| (q.i, q.j)).collect();
        assert_eq!(new, old_verlet_pairs(&p, cell, reach + skin), "seed {seed}");
        let (g, o) = (
            crate::neighbor::CellGrid::build(&p.pos, &p.active, cell).unwrap(),
            OldGrid::build(&p.pos, &p.active, cell),
        );
        assert_eq!((g.origin, g.nx, g.ny, &g.sorted, &g.cell_start), (o.origin, o.nx, o.ny, &o.sorted, &o.cell_start));
        assert_eq!(nl.full_lists(), old_full_lists(&nl, n), "seed {seed}");
    }
}

/// The validation network's pairs, in order, are the old ones.
#[test]
fn network_pairs_are_the_old_ones() {
    for seed in 0..80u64 {
        let n = [1, 2, 9, 100, 700][seed as usize % 5];
        let p = particles(1000 + seed, n);
        let r_max = p.max_radius();
        let free: Vec<bool> = (0..n).map(|k| p.active[k] || seed % 4 == 0).collect();
        let mut new = Vec::new();
        crate::validate::network::for_each_near_pair(&p.pos, r_max, &free, |i, j| new.push((i, j))).unwrap();
        assert_eq!(new, old_near_pairs(&p.pos, r_max, &free), "seed {seed}");
        // Cell side from the radii, centres on its exact multiples (and next to them).
        let cell = 2.0 * r_max + 1e-9;
        let pos: Vec<Vec2> = p
            .pos
            .iter()
            .enumerate()
            .map(|(k, q)| {
                let m = Vec2::new((q.x / cell).round() * cell, (q.y / cell).round() * cell);
                match k % 3 {
                    0 => m,
                    1 => Vec2::new(m.x.next_down(), m.y.next_up()),
                    _ => *q,
                }
            })
            .collect();
        let mut new = Vec::new();
        crate::validate::network::for_each_near_pair(&pos, r_max, &free, |i, j| new.push((i, j))).unwrap();
        assert_eq!(new, old_near_pairs(&pos, r_max, &free), "seed {seed} on the lattice");
    }
}

fn same(a: &Result<Vec<Vec2>, DepositionError>, b: &Result<Vec<Vec2>, DepositionError>) -> bool {
    match (a, b) {
        (Ok(a), Ok(b)) => {
            a.len() == b.len()
                && a.iter().zip(b).all(|(p, q)| p.x.to_bits() == q.x.to_bits() && p.y.to_bits() == q.y.to_bits())
        }
        (Err(a), Err(b)) => a == b,
        _ => false,
    }
}

/// The deposition's centres are the old ones, bit for bit (or the same error).
#[test]
fn deposition_is_the_old_one() {
    let mut counted = (0, 0);
    for seed in 0..400u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = [1, 2, 7, 60, 400, 2000][seed as usize % 6];
        let r0: Real = [1.0, 10e-6, 0.37][seed as usize % 3];
        let spread: Real = [1.0, 1.0, 1.5, 3.0, 10.0][seed as usize % 5];
        let radii: Vec<Real> =
            (0..n).map(|_| if spread == 1.0 { r0 } else { r0 * rng.gen_range(1.0..=spread) }).collect();
        let rmax = radii.iter().copied().fold(0.0, Real::max);
        // Narrow, square-ish and wide (sparse: coarser cells) boxes.
        let width = 2.0 * rmax * [1.2, 5.0, (n as Real).sqrt(), 40.0, 3000.0][seed as usize % 7 % 5];
        let x_min = rng.gen_range(-5.0..5.0) * r0;
        let ceiling = if seed % 13 == 0 { 4.0 * rmax } else { 1e6 * rmax * n as Real };
        let bx = DepositionBox { x_min, x_max: x_min + width, y_floor: -r0, y_ceiling: -r0 + ceiling };
        let mut obst = Vec::new();
        if seed % 3 != 0 {
            // A floor row and side columns of wall discs, as the protocol lays them.
            let ro = r0 * [1.0, 0.5][seed as usize % 2];
            let cols = (width / (2.0 * ro)).ceil() as usize;
            for i in 0..=cols.min(5000) {
                obst.push(Disc { centre: Vec2::new(x_min + i as Real * 2.0 * ro, bx.y_floor - ro), radius: ro });
            }
            for j in 0..(n / 4).min(300) {
                for x in [x_min - ro, x_min + width + ro] {
                    obst.push(Disc { centre: Vec2::new(x, bx.y_floor + ro + j as Real * 2.0 * ro), radius: ro });
                }
            }
        }
        let s = rng.gen();
        let a = deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(s));
        let b = old_deposition::deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(s));
        assert!(same(&a, &b), "seed {seed}: {:?} vs {:?}", a.as_ref().err(), b.as_ref().err());
        if a.is_ok() {
            counted.0 += 1;
        } else {
            counted.1 += 1;
        }
    }
    // The protocol's own case (tests of protocol/deposition.rs), several seeds.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let radii: Vec<Real> = (0..4000).map(|_| rng.gen_range(10e-6..=15e-6)).collect();
    let mut obst = Vec::new();
    for i in 0..=63 {
        obst.push(Disc { centre: Vec2::new(i as Real * 20e-6, -10e-6), radius: 10e-6 });
    }
    for j in 0..126 {
        for x in [-10e-6, 1270e-6] {
            obst.push(Disc { centre: Vec2::new(x, 10e-6 + j as Real * 20e-6), radius: 10e-6 });
        }
    }
    let bx = DepositionBox { x_min: 0.0, x_max: 1260e-6, y_floor: 0.0, y_ceiling: 2520e-6 };
    for s in 0..6 {
        let a = deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(s));
        let b = old_deposition::deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(s));
        assert!(a.is_ok() && same(&a, &b), "big case seed {s}");
    }
    eprintln!("deposition: {} packings and {} errors compared", counted.0, counted.1);
    assert!(counted.0 > 300 && counted.1 > 10, "{counted:?}");
}

/// Measurement (run by hand): the 3 x 3 stencil, `for_each_near` with `Stencil::Columns`
/// and `Stencil::Rows` against the Verlet list's old per-cell loop (rows outer), one
/// thread, 250 000 particles.
#[test]
#[ignore]
fn time_stencil_orders() {
    use crate::neighbor::CellGrid;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let side = 500usize;
    let r = 1.0;
    let pos: Vec<Vec2> = (0..side * side)
        .map(|k| {
            let (a, b) = ((k % side) as Real, (k / side) as Real);
            Vec2::new(2.0 * r * a + r * (b as usize % 2) as Real + rng.gen_range(-0.05..0.05), 1.75 * r * b)
        })
        .collect();
    let active = vec![true; pos.len()];
    let cut = 2.0 * r + 0.2;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| {
        let g = CellGrid::build(&pos, &active, cut).unwrap();
        let (mut best_cols, mut best_rows, mut best_new_rows) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        for _ in 0..7 {
            let t = std::time::Instant::now();
            let mut n = 0usize;
            for (i, p) in pos.iter().enumerate() {
                g.for_each_near(*p, crate::neighbor::Stencil::Columns, |j| {
                    if j as usize > i && (pos[j as usize] - *p).norm2() < cut * cut {
                        n += 1;
                    }
                });
            }
            best_cols = best_cols.min(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            let mut k = 0usize;
            for (i, p) in pos.iter().enumerate() {
                g.for_each_near(*p, crate::neighbor::Stencil::Rows, |j| {
                    if j as usize > i && (pos[j as usize] - *p).norm2() < cut * cut {
                        k += 1;
                    }
                });
            }
            best_new_rows = best_new_rows.min(t.elapsed().as_secs_f64());
            assert_eq!(n, k);
            let t = std::time::Instant::now();
            let mut m = 0usize;
            for (i, p) in pos.iter().enumerate() {
                let (cx, cy) = g.cell_of(*p);
                for gy in cy.saturating_sub(1)..=(cy + 1).min(g.ny - 1) {
                    for gx in cx.saturating_sub(1)..=(cx + 1).min(g.nx - 1) {
                        for &j in g.members(gx, gy) {
                            if j as usize > i && (pos[j as usize] - *p).norm2() < cut * cut {
                                m += 1;
                            }
                        }
                    }
                }
            }
            best_rows = best_rows.min(t.elapsed().as_secs_f64());
            assert_eq!(n, m);
        }
        eprintln!(
            "stencil, {} particles: Columns {:.2} ms, Rows {:.2} ms, the old loop (rows outer) {:.2} ms",
            pos.len(),
            best_cols * 1e3,
            best_new_rows * 1e3,
            best_rows * 1e3
        );
    });
}

/// Measurement (run by hand): the deposition of the 4000-disc case with its bucket grid,
/// and with the old private grid, against the least a `CellGrid` would cost it: one build
/// per placed disc.
#[test]
#[ignore]
fn time_deposition_grids() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let radii: Vec<Real> = (0..4000).map(|_| rng.gen_range(10e-6..=15e-6)).collect();
    let mut obst = Vec::new();
    for i in 0..=63 {
        obst.push(Disc { centre: Vec2::new(i as Real * 20e-6, -10e-6), radius: 10e-6 });
    }
    for j in 0..126 {
        for x in [-10e-6, 1270e-6] {
            obst.push(Disc { centre: Vec2::new(x, 10e-6 + j as Real * 20e-6), radius: 10e-6 });
        }
    }
    let bx = DepositionBox { x_min: 0.0, x_max: 1260e-6, y_floor: 0.0, y_ceiling: 2520e-6 };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| {
        let mut best_dep = f64::INFINITY;
        let mut placed = Vec::new();
        for _ in 0..30 {
            let t = std::time::Instant::now();
            placed = deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(42)).unwrap();
            best_dep = best_dep.min(t.elapsed().as_secs_f64());
        }
        let mut best_old = f64::INFINITY;
        for _ in 0..30 {
            let t = std::time::Instant::now();
            let old = old_deposition::deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(42)).unwrap();
            best_old = best_old.min(t.elapsed().as_secs_f64());
            assert!(same(&Ok(old), &Ok(placed.clone())));
        }
        let mut all: Vec<Vec2> = obst.iter().map(|o| o.centre).collect();
        let t = std::time::Instant::now();
        let mut cells = 0;
        for p in &placed {
            all.push(*p);
            let g = crate::neighbor::CellGrid::build(&all, &vec![true; all.len()], 30e-6).unwrap();
            cells += g.nx * g.ny;
        }
        let rebuilds = t.elapsed().as_secs_f64();
        eprintln!(
            "deposition of 4000 discs: BucketGrid {:.2} ms in all (the old private grid {:.2} ms); one CellGrid build per disc {:.2} ms (builds alone, {cells} cells)",
            best_dep * 1e3,
            best_old * 1e3,
            rebuilds * 1e3
        );
    });
}

/// Measurement (run by hand): whether the order of the springs changes the bits of the
/// network's largest frequency (it is why the network keeps its order).
#[test]
#[ignore]
fn spring_order_changes_omega_bits() {
    use crate::validate::network::{for_each_near_pair, max_angular_frequency};
    let mut differ = 0;
    for seed in 0..20u64 {
        let p = particles(5000 + seed, 600);
        let r_max = p.max_radius();
        let free: Vec<bool> = (0..p.len()).map(|k| k % 5 != 0).collect();
        let mut springs = Vec::new();
        for_each_near_pair(&p.pos, r_max, &free, |i, j| {
            let d = p.pos[i] - p.pos[j];
            if d.norm() < p.radius[i] + p.radius[j] + 1e-9 && d.norm() > 0.0 {
                let u = d / d.norm();
                springs.push((i, j, [u.x * u.x, u.x * u.y, u.y * u.y]));
            }
        })
        .unwrap();
        let a = max_angular_frequency(&free, &p.mass, &springs, 1e6, 2000, 1e-10);
        springs.sort_by_key(|s| (s.0, s.1));
        let b = max_angular_frequency(&free, &p.mass, &springs, 1e6, 2000, 1e-10);
        if a.to_bits() != b.to_bits() {
            differ += 1;
        }
    }
    eprintln!("omega bits differ in {differ} of 20 networks when the springs are sorted by (i, j)");
}
