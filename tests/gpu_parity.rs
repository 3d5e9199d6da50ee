//! Parity of the two implementations of the law: `bdem::physics::law::evaluate_pair` (Rust, CPU)
//! and `bdem_evaluate_pair` of `kernels/law.cuh` (CUDA, through `law_eval_f64`).
//!
//! 10^5 random pair states cover bonded and unbonded pairs, overlap and gap, sticking and
//! sliding, tension and shear breaks (in contact and open), coincident centres, springs
//! that project to zero, tau = 0, and both rotation rules; the generator's coverage is
//! checked on the CPU alone, so it is tested everywhere. On a GPU both implementations
//! evaluate the same states and every output bit must agree: forces, f_n, delta, normal,
//! break decision and the updated history. A second test runs 2,000 pairs for 100 steps,
//! feeding each side's history back into itself.
//!
//! Expected result: bitwise identical (both sides use only correctly rounded IEEE
//! operations in the same order; the kernels are compiled with --fmad=false). The test
//! always reports the number of bitwise-identical pairs and the largest relative
//! difference. It fails on any differing bit; with `BDEM_PARITY_ALLOW_ROUNDING=1` it
//! accepts a relative difference <= 1e-12 instead, break decisions still identical.
//!
//! Without a usable CUDA device the GPU part prints `SKIPPED <test>: no CUDA device`
//! (tests/common/skip.rs) and passes, unless `BDEM_REQUIRE_GPU=1`, which makes it fail.

#[path = "common/skip.rs"]
mod skip;
#[path = "common/tol.rs"]
mod tol;

use bdem::backend::cuda;
use bdem::backend::{KernelPairOutcome, PairInput};
use bdem::physics::law::tangential::rotate_spring;
use bdem::physics::law::{evaluate_pair, BreakMode, ContactParams, PairState, RotationRule};
use bdem::physics::math::{Real, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Number of random pairs of the single-step test.
pub const N_PAIRS: usize = 100_000;
/// Largest relative difference accepted with `BDEM_PARITY_ALLOW_ROUNDING=1`.
pub const REL_TOL: Real = 1e-12;

/// A batch of independent pair evaluations.
pub struct Cases {
    /// Parameter table.
    pub params: Vec<ContactParams>,
    /// One input per pair.
    pub inputs: Vec<PairInput>,
    /// One state per pair (before the evaluation).
    pub states: Vec<PairState>,
}

fn params_table(rng: &mut ChaCha8Rng) -> Vec<ContactParams> {
    (0..32)
        .map(|k| {
            let k_r = 1.28e6 * rng.gen_range(0.5..2.0);
            ContactParams {
                k_r,
                k_a: k_r * rng.gen_range(0.3..1.2),
                // One set without tangential stiffness, the others 0.2 to 1 k_r.
                k_t: if k == 5 { 0.0 } else { k_r * rng.gen_range(0.2..1.0) },
                d_crit: 0.5e-6 * rng.gen_range(0.5..2.0),
                // A few frictionless sets.
                mu: if k % 8 == 0 { 0.0 } else { rng.gen_range(0.05..1.0) },
                rotation: if k % 2 == 0 { RotationRule::KeepNorm as u32 } else { RotationRule::Project as u32 },
                _pad: 0,
            }
        })
        .collect()
}

/// `n` random cases from `seed` (deterministic).
pub fn generate(n: usize, seed: u64) -> Cases {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let params = params_table(&mut rng);
    let mut inputs = Vec::with_capacity(n);
    let mut states = Vec::with_capacity(n);
    for _ in 0..n {
        let param = rng.gen_range(0..params.len() as u32);
        let p = params[param as usize];
        let radius_sum: Real = rng.gen_range(10e-6..30e-6);
        let angle: Real = rng.gen_range(0.0..std::f64::consts::TAU);
        let kind = rng.gen_range(0..100u32);
        // Target overlap delta (m) and spring length |xi| (m) by scenario.
        let small_overlap = |rng: &mut ChaCha8Rng| rng.gen_range(1e-9..0.3e-6);
        let (bonded, delta, xi_len): (bool, Real, Real) = match kind {
            // Bonded and intact, in compression and in tension.
            0..=11 => (true, small_overlap(&mut rng), rng.gen_range(0.0..0.7) * p.d_crit),
            12..=23 => (true, -rng.gen_range(0.0..0.98) * p.d_crit, rng.gen_range(0.0..0.7) * p.d_crit),
            // Tension break (beyond d_crit, and at it).
            24..=33 => (true, -rng.gen_range(1.0..2.0) * p.d_crit, rng.gen_range(0.0..0.7) * p.d_crit),
            34..=35 => (true, -p.d_crit, rng.gen_range(0.0..0.7) * p.d_crit),
            // Around the shear limit, in contact and in a gap.
            36..=49 => (true, small_overlap(&mut rng), rng.gen_range(0.8..1.3) * p.d_crit),
            50..=57 => (true, -rng.gen_range(0.0..0.95) * p.d_crit, rng.gen_range(0.8..1.3) * p.d_crit),
            // Unbonded in contact: below, around and above the Coulomb limit (filled below).
            58..=85 => (false, small_overlap(&mut rng), Real::NAN),
            // Unbonded and open.
            _ => (false, -rng.gen_range(0.0..2.0) * p.d_crit, rng.gen_range(0.0..1.0) * p.d_crit),
        };
        let xi_len = if xi_len.is_nan() {
            // Coulomb limit of the spring, mu f_n / k_t, with f_n ~ k_r delta.
            let lim = if p.k_t > 0.0 { p.mu * p.k_r * delta / p.k_t } else { 1e-7 };
            let lim = if lim > 0.0 { lim } else { 1e-8 };
            lim * rng.gen_range(0.0..3.0)
        } else {
            xi_len
        };
        let dist = radius_sum - delta;
        let (s, c) = angle.sin_cos();
        let mut d = Vec2::new(dist * c, dist * s);
        // xi: roughly in the old contact plane (tilted up to ~3 degrees), either sense.
        let tilt = angle + std::f64::consts::FRAC_PI_2 + rng.gen_range(-0.05..0.05);
        let sense = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        let mut xi = Vec2::new(tilt.cos(), tilt.sin()) * (xi_len * sense);
        if rng.gen_bool(0.04) {
            xi = Vec2::ZERO;
        }
        // Axis-aligned pair with xi along the normal: xi . t is exactly 0.
        if rng.gen_bool(0.03) {
            d = Vec2::new(if rng.gen_bool(0.5) { dist } else { -dist }, 0.0);
            xi = Vec2::new(xi_len * sense, 0.0);
        }
        // Coincident centres.
        if rng.gen_bool(0.005) {
            d = Vec2::ZERO;
        }
        let speed: Real = if rng.gen_bool(0.05) { 0.0 } else { rng.gen_range(0.0..1.5) };
        let v_rel = Vec2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)) * speed;
        let tau = if rng.gen_bool(0.03) { 0.0 } else { rng.gen_range(1e-9..6e-8) };
        inputs.push(PairInput { d, v_rel, radius_sum, tau, param, _pad: 0 });
        states.push(PairState { xi, bonded: bonded as u32, _pad: 0 });
    }
    Cases { params, inputs, states }
}

/// The CPU side: `evaluate_pair` on each case, states updated in place.
pub fn eval_cpu(params: &[ContactParams], inputs: &[PairInput], states: &mut [PairState]) -> Vec<KernelPairOutcome> {
    inputs
        .iter()
        .zip(states.iter_mut())
        .map(|(i, s)| evaluate_pair(&params[i.param as usize], i.d, i.radius_sum, i.v_rel, i.tau, s).into())
        .collect()
}

/// What a case exercised, from its state before and its CPU outcome after.
#[derive(Default, Debug)]
struct Coverage {
    coincident: usize,
    bonded_compression: usize,
    bonded_tension: usize,
    tension_break: usize,
    shear_break_contact: usize,
    shear_break_open: usize,
    unbonded_open: usize,
    sticking: usize,
    sliding: usize,
    zero_projection: usize,
    tau_zero: usize,
    keep_norm: usize,
    project: usize,
}

fn coverage(c: &Cases, out: &[KernelPairOutcome]) -> Coverage {
    let mut cov = Coverage::default();
    for ((i, s), o) in c.inputs.iter().zip(&c.states).zip(out) {
        let p = &c.params[i.param as usize];
        let keep = p.rotation_rule() == RotationRule::KeepNorm;
        if keep {
            cov.keep_norm += 1;
        } else {
            cov.project += 1;
        }
        if i.tau == 0.0 {
            cov.tau_zero += 1;
        }
        if i.d == Vec2::ZERO {
            cov.coincident += 1;
            continue;
        }
        if s.xi != Vec2::ZERO && rotate_spring(s.xi, o.normal, keep) == Vec2::ZERO {
            cov.zero_projection += 1;
        }
        match (s.bonded != 0, o.break_mode()) {
            (_, Some(BreakMode::Tension)) => cov.tension_break += 1,
            (_, Some(BreakMode::Shear)) if o.delta > 0.0 => cov.shear_break_contact += 1,
            (_, Some(BreakMode::Shear)) => cov.shear_break_open += 1,
            (true, None) if o.delta > 0.0 => cov.bonded_compression += 1,
            (true, None) => cov.bonded_tension += 1,
            (false, _) if o.delta <= 0.0 => cov.unbonded_open += 1,
            (false, _) => {
                let n = o.normal;
                let v_t = i.v_rel - n * n.dot(i.v_rel);
                let trial = rotate_spring(s.xi, n, keep) + v_t * i.tau;
                let limit = p.mu * o.f_n;
                if (trial * p.k_t).norm2() > limit * limit {
                    cov.sliding += 1;
                } else {
                    cov.sticking += 1;
                }
            }
        }
    }
    cov
}

#[test]
fn the_random_cases_cover_every_branch_of_the_law() {
    let c = generate(N_PAIRS, 0xB0DE);
    let mut st = c.states.clone();
    let out = eval_cpu(&c.params, &c.inputs, &mut st);
    let cov = coverage(&c, &out);
    println!("{cov:#?}");
    let need = |name: &str, got: usize, min: usize| assert!(got >= min, "only {got} cases of {name} (want >= {min})");
    need("coincident centres", cov.coincident, 200);
    need("bonded in compression", cov.bonded_compression, 5_000);
    need("bonded in tension", cov.bonded_tension, 5_000);
    need("tension breaks", cov.tension_break, 5_000);
    need("shear breaks in contact", cov.shear_break_contact, 2_000);
    need("shear breaks in a gap", cov.shear_break_open, 1_000);
    need("unbonded open", cov.unbonded_open, 5_000);
    need("sticking", cov.sticking, 5_000);
    need("sliding", cov.sliding, 5_000);
    need("springs projecting to zero", cov.zero_projection, 500);
    need("tau = 0", cov.tau_zero, 1_000);
    need("keep-norm rotation", cov.keep_norm, 30_000);
    need("projection rotation", cov.project, 30_000);
    assert!(out.iter().all(|o| o.force.is_finite() && o.f_n.is_finite()), "non-finite CPU result");
}

/// Whether a CUDA device is there; records a skip if not, and fails if one is required.
fn gpu_or_skip() -> bool {
    match cuda::device() {
        Ok(d) => {
            println!(
                "device 0: {} (compute {}.{}, driver CUDA {}.{}, {})",
                d.name,
                d.compute_capability.0,
                d.compute_capability.1,
                d.driver_version / 1000,
                (d.driver_version % 1000) / 10,
                d.driver_library.display()
            );
            if let Ok(n) = cuda::nvrtc() {
                println!("NVRTC {}.{} from {}", n.version.0, n.version.1, n.library.display());
            }
            true
        }
        Err(e) => {
            if std::env::var("BDEM_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("BDEM_REQUIRE_GPU=1 but no usable CUDA device:\n{e}");
            }
            println!("no CUDA device: {}", e.to_string().lines().next().unwrap_or("").trim_end_matches(':'));
            skip::skip("no CUDA device");
            false
        }
    }
}

/// Comparison of the two sides over a batch.
#[derive(Debug, Default)]
struct Diff {
    pairs: usize,
    bitwise_equal: usize,
    decisions_differ: usize,
    max_rel: Real,
    first: Vec<String>,
}

fn compare(
    cpu: &[KernelPairOutcome],
    gpu: &[KernelPairOutcome],
    cpu_st: &[PairState],
    gpu_st: &[PairState],
    diff: &mut Diff,
    label: &str,
) {
    assert_eq!(cpu.len(), gpu.len());
    for k in 0..cpu.len() {
        let (a, b) = (&cpu[k], &gpu[k]);
        let (sa, sb) = (&cpu_st[k], &gpu_st[k]);
        let fa = [a.force.x, a.force.y, a.f_n, a.delta, a.normal.x, a.normal.y, sa.xi.x, sa.xi.y];
        let fb = [b.force.x, b.force.y, b.f_n, b.delta, b.normal.x, b.normal.y, sb.xi.x, sb.xi.y];
        let same_bits = fa.iter().zip(&fb).all(|(x, y)| x.to_bits() == y.to_bits())
            && a.broke == b.broke
            && a._pad == b._pad
            && sa.bonded == sb.bonded
            && sa._pad == sb._pad;
        diff.pairs += 1;
        if same_bits {
            diff.bitwise_equal += 1;
            continue;
        }
        if a.broke != b.broke || sa.bonded != sb.bonded {
            diff.decisions_differ += 1;
        }
        let r = fa.iter().zip(&fb).map(|(x, y)| tol::rel_to_larger(*x, *y)).fold(0.0, Real::max);
        diff.max_rel = diff.max_rel.max(r);
        if diff.first.len() < 5 {
            diff.first.push(format!("{label} pair {k}:\n  cpu {a:?} {sa:?}\n  gpu {b:?} {sb:?}"));
        }
    }
}

fn judge(diff: &Diff) {
    println!(
        "bitwise identical: {}/{} pairs; break decisions differ: {}; max relative difference: {:e}",
        diff.bitwise_equal, diff.pairs, diff.decisions_differ, diff.max_rel
    );
    for f in &diff.first {
        println!("{f}");
    }
    assert_eq!(diff.decisions_differ, 0, "the CPU and the GPU break different bonds");
    if std::env::var("BDEM_PARITY_ALLOW_ROUNDING").is_ok_and(|v| v == "1") {
        assert!(diff.max_rel <= REL_TOL, "relative difference {:e} > {REL_TOL:e}", diff.max_rel);
        println!("accepted: relative differences <= {REL_TOL:e} (BDEM_PARITY_ALLOW_ROUNDING=1)");
    } else {
        assert_eq!(diff.bitwise_equal, diff.pairs, "the GPU differs from the CPU in some bits");
        println!("result: bitwise identical");
    }
}

#[test]
fn gpu_matches_cpu_bit_for_bit_on_random_pairs() {
    if !gpu_or_skip() {
        return;
    }
    let c = generate(N_PAIRS, 0xB0DE);
    let mut cpu_st = c.states.clone();
    let cpu = eval_cpu(&c.params, &c.inputs, &mut cpu_st);
    let mut gpu_st = c.states.clone();
    let t = std::time::Instant::now();
    let gpu = cuda::eval_pairs_gpu(&c.params, &c.inputs, &mut gpu_st).unwrap_or_else(|e| panic!("GPU evaluation: {e}"));
    println!(
        "GPU evaluation of {} pairs: {:.1} ms (first call: compile, load, copy)",
        N_PAIRS,
        t.elapsed().as_secs_f64() * 1e3
    );
    let mut diff = Diff::default();
    compare(&cpu, &gpu, &cpu_st, &gpu_st, &mut diff, "random");
    judge(&diff);
}

#[test]
fn gpu_matches_cpu_over_many_steps_of_history() {
    if !gpu_or_skip() {
        return;
    }
    let c = generate(2_000, 0x5EED);
    let mut inputs = c.inputs.clone();
    let mut cpu_st = c.states.clone();
    let mut gpu_st = c.states.clone();
    let mut diff = Diff::default();
    for step in 0..100 {
        let cpu = eval_cpu(&c.params, &inputs, &mut cpu_st);
        let gpu = cuda::eval_pairs_gpu(&c.params, &inputs, &mut gpu_st).unwrap_or_else(|e| panic!("step {step}: {e}"));
        compare(&cpu, &gpu, &cpu_st, &gpu_st, &mut diff, &format!("step {step}"));
        // Move the pairs: d += v_rel tau, so the normal turns and the overlap changes.
        for i in inputs.iter_mut() {
            i.d += i.v_rel * (i.tau * 20.0);
        }
    }
    judge(&diff);
}
