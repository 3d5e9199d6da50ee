//! Tests of the parent module.

use super::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A source with given drop x values (clamped into the allowed range) and a fixed coin.
struct Fixed {
    xs: Vec<Real>,
    next: usize,
    coin: bool,
}

impl DropSource for Fixed {
    fn drop_x(&mut self, lo: Real, hi: Real) -> Real {
        let x = self.xs[self.next % self.xs.len()];
        self.next += 1;
        x.max(lo).min(hi)
    }
    fn coin(&mut self) -> bool {
        self.coin
    }
}

fn drop_at(radii: &[Real], xs: &[Real], obstacles: &[Disc], bx: &DepositionBox) -> Result<Vec<Vec2>, DepositionError> {
    let mut src = Fixed { xs: xs.to_vec(), next: 0, coin: true };
    run(radii, obstacles, bx, &mut src)
}

fn close(a: Real, b: Real, tol: Real) -> bool {
    (a - b).abs() <= tol
}

/// A single disc lands on the floor at y = y_floor + R (within 1e-15 R) at its drop x;
/// a second disc at least as large, dropped onto it anywhere, rolls off and rests on the
/// floor touching it: |x2 - x1| = 2 sqrt(R1 R2), y2 = y_floor + R2 (within 1e-12 R).
#[test]
fn disc_on_floor_and_roll_off_a_floor_disc() {
    let bx = DepositionBox { x_min: -10.0, x_max: 10.0, y_floor: 0.5, y_ceiling: 20.0 };
    let p = drop_at(&[1.0], &[0.3], &[], &bx).unwrap();
    assert!(close(p[0].y, 1.5, 1e-15) && p[0].x == 0.3, "{:?}", p[0]);

    let cases: [(Real, Real); 3] = [(1.0, 1.0), (1.0, 2.0), (0.7, 1.3)];
    for &(r1, r2) in &cases {
        let expect = 2.0 * (r1 * r2).sqrt();
        for &x in &[-1.2, -0.3, -1e-3, 0.0, 1e-3, 0.5, 1.9] {
            let x2 = 2.0 + x * (r1 + r2) / 2.2;
            let p = drop_at(&[r1, r2], &[2.0, x2], &[], &bx).unwrap();
            assert!(close(p[0].y, 0.5 + r1, 1e-15 * r1));
            let off = (p[1].x - p[0].x).abs();
            assert!(close(off, expect, 1e-12 * r2), "r1 {r1} r2 {r2} off {off} expect {expect}");
            assert!(close(p[1].y, 0.5 + r2, 1e-12 * r2), "{:?}", p[1]);
            let dist = (p[1] - p[0]).norm();
            assert!(close(dist, r1 + r2, 1e-12 * r2));
        }
    }

    // Through the public API: a floor obstacle of radius 1 and a radius-2 disc. The drop
    // x is replayed from the same seed: drops with |x| < 2 sqrt(2) land on the obstacle
    // and must end at x = +-2 sqrt(2) (the side of the drop), others fall to the floor.
    let bx = DepositionBox { x_min: -4.9, x_max: 4.9, y_floor: 0.0, y_ceiling: 10.0 };
    let obst = [Disc { centre: Vec2::new(0.0, 1.0), radius: 1.0 }];
    for seed in 0..20 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = deposit(&[2.0], &obst, &bx, &mut rng).unwrap();
        let x_drop: Real = ChaCha8Rng::seed_from_u64(seed).gen_range(-2.9..=2.9);
        let expect = if x_drop.abs() < 8.0_f64.sqrt() { 8.0_f64.sqrt().copysign(x_drop) } else { x_drop };
        assert!(close(p[0].x, expect, 1e-12), "{:?} drop {x_drop}", p[0]);
        assert!(close(p[0].y, 2.0, 1e-12), "{:?}", p[0]);
    }
}

/// A disc smaller than the floor disc it lands on rolls to that disc's equator and
/// falls from there (no rolling below the equator): it rests on the floor at a
/// horizontal distance R1 + R2 from it (within 1e-12 R).
#[test]
fn small_disc_falls_from_the_equator() {
    let bx = DepositionBox { x_min: -10.0, x_max: 10.0, y_floor: 0.0, y_ceiling: 20.0 };
    let obst = [Disc { centre: Vec2::new(0.0, 2.0), radius: 2.0 }];
    let p = drop_at(&[1.0], &[0.5], &obst, &bx).unwrap();
    assert!(close(p[0].x, 3.0, 1e-12) && close(p[0].y, 1.0, 1e-12), "{:?}", p[0]);
}

/// A disc landing on a disc next to a side plane rolls towards the plane and rests
/// against it: x = x_max - R and distance R + R_j to the disc (within 1e-12 R).
#[test]
fn disc_rests_against_side_plane() {
    let bx = DepositionBox { x_min: -10.0, x_max: 1.5, y_floor: 0.0, y_ceiling: 20.0 };
    let obst = [Disc { centre: Vec2::new(0.0, 1.0), radius: 1.0 }];
    let p = drop_at(&[1.0], &[0.2], &obst, &bx).unwrap();
    assert!(close(p[0].x, 0.5, 1e-12), "{:?}", p[0]);
    assert!(close((p[0] - obst[0].centre).norm(), 2.0, 1e-12), "{:?}", p[0]);
    assert!(close(p[0].y, 1.0 + 3.75_f64.sqrt(), 1e-12));
}

/// Two equal discs (R) on the floor with centres 2a apart, 2R < 2a < 4R: a third disc
/// of radius R3 dropped between them rests touching both, at x = 0 and
/// y = R + sqrt((R + R3)^2 - a^2) (within 1e-12 R), whatever the drop x.
#[test]
fn third_disc_rests_between_two_floor_discs() {
    let cases: [(Real, Real, Real); 4] = [(1.0, 1.6, 1.0), (1.0, 1.9, 1.0), (1.0, 1.2, 0.6), (0.5, 0.9, 0.7)];
    for &(r, a, r3) in &cases {
        let bx = DepositionBox { x_min: -a - r, x_max: a + r, y_floor: 0.0, y_ceiling: 10.0 };
        let obst = [Disc { centre: Vec2::new(-a, r), radius: r }, Disc { centre: Vec2::new(a, r), radius: r }];
        let y_expect = r + ((r + r3) * (r + r3) - a * a).sqrt();
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let p = deposit(&[r3], &obst, &bx, &mut rng).unwrap()[0];
            if p.x.abs() > a {
                // Drops beyond an obstacle's centre (possible when r3 < r) roll outwards.
                continue;
            }
            assert!(close(p.x, 0.0, 1e-12 * r), "{p:?}");
            assert!(close(p.y, y_expect, 1e-12 * r), "{p:?} vs {y_expect}");
            for o in &obst {
                assert!(close((p - o.centre).norm(), r + r3, 1e-12 * r));
            }
        }
        // Same with the two floor discs deposited first (drops at -a and a).
        let p = drop_at(&[r, r, r3], &[-a, a, 0.1 * a], &[], &bx).unwrap();
        assert!(close(p[2].x, 0.0, 1e-12 * r) && close(p[2].y, y_expect, 1e-12 * r));
    }
}

/// The 4000-disc test case: radii uniform in [10, 15] um (seed 7), box 1260 um wide,
/// floor 0, ceiling 2520 um, a floor row of 10 um obstacles and two side columns.
fn big_case() -> (Vec<Real>, Vec<Disc>, DepositionBox) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let radii: Vec<Real> = (0..4000).map(|_| rng.gen_range(10e-6..=15e-6)).collect();
    let mut obst = Vec::new();
    for i in 0..=63 {
        obst.push(Disc { centre: Vec2::new(i as Real * 20e-6, -10e-6), radius: 10e-6 });
    }
    for j in 0..126 {
        let y = 10e-6 + j as Real * 20e-6;
        for x in [-10e-6, 1270e-6] {
            obst.push(Disc { centre: Vec2::new(x, y), radius: 10e-6 });
        }
    }
    let bx = DepositionBox { x_min: 0.0, x_max: 1260e-6, y_floor: 0.0, y_ceiling: 2520e-6 };
    (radii, obst, bx)
}

/// Area (m^2) of the disc (centre y `yc`, radius `r`) below the line y = t.
fn area_below(yc: Real, r: Real, t: Real) -> Real {
    let u = ((t - yc) / r).clamp(-1.0, 1.0);
    r * r * (PI - u.acos() + u * (1.0 - u * u).sqrt())
}

/// 4000 polydisperse discs in the big box: no overlap beyond 1e-9 R (discs and
/// obstacles), all inside the planes (within 1e-12 R) and below the ceiling; every
/// disc rests on the floor or is held in equilibrium by at least 2 supports (bodies
/// placed before it, or side planes, touching within 1e-9 R): two contact normals
/// whose cone contains the vertical (slack 1e-9). Most such discs have both contacts
/// below or beside the centre; the others are wedged between a support below and an
/// earlier disc overhanging them, which the stability rule also accepts (counts are
/// printed). The bulk packing fraction (exact disc area inside the band from the floor
/// up to 4 R_max below the lowest point of the free surface, over the band's area)
/// exceeds 0.75. Prints the packing fraction and the deposition time.
#[test]
fn four_thousand_discs_pack_densely_without_overlap() {
    let (radii, obst, bx) = big_case();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let t0 = std::time::Instant::now();
    let pos = deposit(&radii, &obst, &bx, &mut rng).unwrap();
    let elapsed = t0.elapsed();
    assert_eq!(pos.len(), radii.len());

    let mut all: Vec<(Vec2, Real)> = obst.iter().map(|o| (o.centre, o.radius)).collect();
    all.extend(pos.iter().copied().zip(radii.iter().copied()));
    let n_obst = obst.len();
    let mut worst_overlap: Real = 0.0;
    let (mut n_floor, mut n_two_below, mut n_wedged) = (0usize, 0usize, 0usize);
    for (i, (&p, &r)) in pos.iter().zip(&radii).enumerate() {
        let tol = 1e-9 * r;
        assert!(p.x - r >= bx.x_min - 1e-12 * r && p.x + r <= bx.x_max + 1e-12 * r);
        assert!(p.y - r >= bx.y_floor - 1e-12 * r && p.y + r <= bx.y_ceiling);
        // Unit contact normals (from the contact towards the centre) of the supports:
        // bodies in place before disc i (obstacles, earlier discs, side planes).
        let mut normals: Vec<Vec2> = Vec::new();
        for (j, &(q, rq)) in all.iter().enumerate() {
            if j == n_obst + i {
                continue;
            }
            let dist = (p - q).norm();
            let gap = dist - (r + rq);
            worst_overlap = worst_overlap.max(-gap / r);
            assert!(gap >= -tol, "disc {i} overlaps body {j} by {:e} R", -gap / r);
            if gap <= tol && (j < n_obst || j - n_obst < i) {
                normals.push((p - q) / dist);
            }
        }
        if (p.x - r - bx.x_min).abs() <= tol {
            normals.push(Vec2::new(1.0, 0.0));
        }
        if (bx.x_max - p.x - r).abs() <= tol {
            normals.push(Vec2::new(-1.0, 0.0));
        }
        if (p.y - r - bx.y_floor).abs() <= tol {
            n_floor += 1;
            continue;
        }
        // Contact point not above the centre (within 1e-9 R): normal y >= -1e-9.
        if normals.iter().filter(|n| n.y >= -1e-9).count() >= 2 {
            n_two_below += 1;
        }
        // Equilibrium: (0, 1) = alpha a + beta b with alpha, beta >= 0 for two normals,
        // i.e. a.x >= 0 >= b.x and a x b > 0 (slack 1e-9).
        let mut held = None;
        for a in &normals {
            for b in &normals {
                if a.x >= -1e-9 && b.x <= 1e-9 && a.cross(*b) > 1e-9 {
                    held = Some(a.y.min(b.y));
                }
            }
        }
        match held {
            None => panic!("disc {i} at {p:?} is not held by its supports {normals:?}"),
            Some(lowest) if lowest < -1e-9 => n_wedged += 1,
            Some(_) => {}
        }
    }
    assert!(n_two_below + n_floor + n_wedged >= pos.len());

    // Free surface: highest disc top in columns 4 R_max wide; band up to 4 R_max below
    // its lowest point.
    let rmax = 15e-6;
    let width = bx.x_max - bx.x_min;
    let nb = (width / (4.0 * rmax)).floor() as usize;
    let mut tops = vec![Real::NEG_INFINITY; nb];
    for (p, r) in pos.iter().zip(&radii) {
        let b = (((p.x - bx.x_min) / width * nb as Real) as usize).min(nb - 1);
        tops[b] = tops[b].max(p.y + r);
    }
    let surf_min = tops.iter().copied().fold(Real::INFINITY, Real::min);
    let surf_mean = tops.iter().sum::<Real>() / nb as Real;
    let band = surf_min - 4.0 * rmax;
    let inside: Real = pos.iter().zip(&radii).map(|(p, &r)| area_below(p.y, r, band)).sum();
    let phi_bulk = inside / (width * (band - bx.y_floor));
    let total: Real = radii.iter().map(|r| PI * r * r).sum();
    let phi_mean_surface = total / (width * (surf_mean - bx.y_floor));
    eprintln!(
        "4000 discs: deposition {:.2} ms, bulk packing fraction {phi_bulk:.4} \
         (band 0..{:.0} um), total area / (width x mean surface height {:.0} um) = \
         {phi_mean_surface:.4}, worst overlap {worst_overlap:.2e} R; {n_floor} on the floor, {n_two_below} on 2+ \
         supports not above the centre, {n_wedged} wedged under an overhang",
        elapsed.as_secs_f64() * 1e3,
        band * 1e6,
        surf_mean * 1e6
    );
    assert!(phi_bulk > 0.75, "packing fraction {phi_bulk}");
}

/// Two runs with the same inputs and the same ChaCha8 seed give bitwise identical
/// centres (tolerance 0); a different seed gives a different packing.
#[test]
fn deterministic_for_same_seed() {
    let (radii, obst, bx) = big_case();
    let a = deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let b = deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let c = deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p.x.to_bits(), q.x.to_bits());
        assert_eq!(p.y.to_bits(), q.y.to_bits());
    }
    assert!(a.iter().zip(&c).any(|(p, q)| p != q));
}

/// A box too low for the pile gives AboveCeiling (with y_top > ceiling); bad radii,
/// obstacles or boxes give InvalidInput before anything is placed.
#[test]
fn error_cases() {
    let (radii, obst, mut bx) = big_case();
    bx.y_ceiling = 1000e-6;
    let err = deposit(&radii, &obst, &bx, &mut ChaCha8Rng::seed_from_u64(1)).unwrap_err();
    match err {
        DepositionError::AboveCeiling { particle, y_top, ceiling } => {
            assert!(particle > 0 && particle < radii.len());
            assert!(y_top > ceiling && ceiling == 1000e-6);
        }
        e => panic!("expected AboveCeiling, got {e:?}"),
    }
    assert!(!err.to_string().is_empty());

    let small = DepositionBox { x_min: 0.0, x_max: 10.0, y_floor: 0.0, y_ceiling: 1.5 };
    let e = deposit(&[1.0], &[], &small, &mut ChaCha8Rng::seed_from_u64(1)).unwrap_err();
    assert!(matches!(e, DepositionError::AboveCeiling { particle: 0, .. }), "{e:?}");

    let good = DepositionBox { x_min: 0.0, x_max: 10.0, y_floor: 0.0, y_ceiling: 10.0 };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for bad in [0.0, -1.0, Real::NAN, Real::INFINITY, 5.0, 6.0] {
        let e = deposit(&[1.0, bad], &[], &good, &mut rng).unwrap_err();
        assert!(matches!(e, DepositionError::InvalidInput(_)), "{bad}: {e:?}");
    }
    let bad_obst = [Disc { centre: Vec2::new(1.0, Real::NAN), radius: 1.0 }];
    let e = deposit(&[1.0], &bad_obst, &good, &mut rng).unwrap_err();
    assert!(matches!(e, DepositionError::InvalidInput(_)));
    let zero_obst = [Disc { centre: Vec2::new(1.0, 1.0), radius: 0.0 }];
    let e = deposit(&[1.0], &zero_obst, &good, &mut rng).unwrap_err();
    assert!(matches!(e, DepositionError::InvalidInput(_)));
    for b in [
        DepositionBox { x_max: -1.0, ..good },
        DepositionBox { y_ceiling: -1.0, ..good },
        DepositionBox { x_min: Real::NAN, ..good },
        DepositionBox { y_floor: Real::NEG_INFINITY, ..good },
        DepositionBox { x_min: -Real::MAX, x_max: Real::MAX, ..good },
    ] {
        let e = deposit(&[1.0], &[], &b, &mut rng).unwrap_err();
        assert!(matches!(e, DepositionError::InvalidInput(_)), "{b:?}: {e:?}");
        assert!(e.to_string().contains("invalid"));
    }
    assert_eq!(deposit(&[], &[], &good, &mut rng), Ok(Vec::new()));
}
