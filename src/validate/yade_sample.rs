//! Bonded samples in YADE: a sample prepared by bdem's own protocol (deposition, settling,
//! bonding, relaxation, seating, top row placed and moving), exported with its positions,
//! radii, walls and bond list into a YADE script written by our code, and run in both codes
//! from the same state.
//!
//! The state ([`BondedState`], built by [`setup::bonded_state`]) is taken from bdem's
//! [`crate::protocol::uniaxial::Compression::start`] system; both
//! codes then start from it (bdem: a fresh
//! [`System`] with the bond list and the tangential springs xi set,
//! [`BondedState::to_system`]; YADE: the bonding evaluation of `yade.rs` with the bond list,
//! then every interaction's `shearForce` set to bdem's tangential force of step 0) and with
//! the sample at rest, the top row moving down at the wall speed. (Starting with every
//! spring at 0 instead releases the shear forces that hold the relaxed sample: net forces
//! of ~2e-2 N per particle at step 0, a shock of up to 10 m/s.)
//!
//! How YADE computes the sample (on top of the two-particle recipe of [`crate::validate::peer::yade`]):
//!
//! * walls are `fixed` spheres (`'xyzXYZ'`, the top row with `state.vel`), sample spheres
//!   `'zXYZ'`; `groupMask` 3 for walls and 1 for the sample with the collider's
//!   `avoidSelfInteractionMask = 2`, so that wall-wall pairs never interact (bdem lists
//!   none);
//! * the bonding evaluation detects every pair closer than the largest bond gap
//!   (detection factor 1 + 1.01 g_max / (2 R_min)); the pairs of bdem's list get the
//!   adhesions k_n d_crit and k_t d_crit, every other detected pair is made unbonded and,
//!   if it has a gap, its (tensile) bonding-step force is zeroed: it is erased at the next
//!   step, and bdem has no force on an unbonded gap;
//! * damping: `LinearDragEngine` (F = -6 pi nu R v), bdem's `radius-proportional` model
//!   with c_per_radius = 6 pi nu; gravity by `NewtonIntegrator(gravity=...)`;
//! * per output step the script writes the contact force sums of the four wall rows
//!   (`O.forces.f` of the wall bodies: walls get no drag and gravity is not a force in
//!   YADE), `utils.getStress(1.0)` (sum over real interactions of
//!   (F_n + F_s) (x) (x_1 - x_2), F on body 2, the negative of bdem's
//!   [`System::pair_virial`]: the parser negates it), the kinetic energy and the centre of
//!   mass height of the sample at the full step (velocities (v_{n-1/2} + v_{n+1/2}) / 2),
//!   and the number of intact bonds (real interactions with `cohesionBroken == False`).
//!
//! The same generator writes the benchmark script of `scripts/bench-vs-peers.sh`
//! ([`Mode::Bench`]): the prepared paper sample, timed over a number of steps.

use super::case::{BondedSampleDef, Case, Expect, Quantity};
use super::compare::{
    common_frames, component_info, norm_check, relative_error, two_code_plot, wall_row_check, CaseComparison, Check,
};
use super::engine::BdemRun;
use super::error::ValidateError;
use super::network::{self, for_each_near_pair, Spring};
use super::peer::yade::{ARGS, YADE};
use super::result::CaseResult;
use super::setup::{self, BondedState};
use super::stability::{push_energy_checks, EnergyCheck, EnergyTrace};
use super::trajectory::{num, Frame, Trajectory};
use crate::law::{ContactParams, RotationRule};
use crate::math::{Real, Vec2};
use crate::measure::curve_properties;
use crate::output::csv::{sci_seq, write_table};
use crate::particles::Group;
use crate::system::System;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Names of the per-step outputs of a bonded-sample case, in [`Frame::series`] order.
/// The virial is bdem's [`System::pair_virial`] (YADE: minus `getStress(1.0)`).
pub const SERIES: [&str; 16] = [
    "top_fx",
    "top_fy",
    "bottom_fx",
    "bottom_fy",
    "left_fx",
    "left_fy",
    "right_fx",
    "right_fy",
    "w_xx",
    "w_xy",
    "w_yx",
    "w_yy",
    "ke",
    "y_cm",
    "bonds_intact",
    "step_seconds",
];
const W0: usize = 8;
const KE: usize = 12;
const YCM: usize = 13;
const INTACT: usize = 14;
/// The wall rows in [`SERIES`] order, with the group code of the script.
const ROWS: [(Group, &str, u8); 4] =
    [(Group::Top, "top", 2), (Group::Bottom, "bottom", 1), (Group::Left, "left", 3), (Group::Right, "right", 4)];

fn group_code(g: Group) -> u8 {
    ROWS.iter().find(|r| r.0 == g).map_or(0, |r| r.2)
}

/// The prepared state of a bonded-sample case (built by [`setup::prepare`] when the case
/// was loaded, then taken from its cache).
fn state_of(case: &Case) -> std::sync::Arc<BondedState> {
    setup::bonded_state(case).expect("a bonded-sample case prepared by setup::prepare")
}

/// The laws of a bonded-sample case: k_r = k_a = k_n, k_t, mu, the case's d_crit (the
/// break threshold), keep-norm; walls the same, unbonded.
pub fn case_laws(case: &Case) -> (ContactParams, ContactParams) {
    let m = case.contact_params(RotationRule::KeepNorm);
    (m, ContactParams { d_crit: 0.0, ..m })
}

/// Elastic energy at step 0 (J): 1/2 k_n delta^2 + 1/2 k_t |xi|^2 over the bonds and the
/// overlapping unbonded pairs.
pub fn initial_elastic_energy(s: &System) -> Real {
    let p = &s.particles;
    let mut e = 0.0;
    for pr in &s.neighbors.pairs {
        let (i, j) = (pr.i as usize, pr.j as usize);
        let d = p.radius[i] + p.radius[j] - (p.pos[i] - p.pos[j]).norm();
        let k = if pr.class == 0 { s.params.material.k_r } else { s.params.wall.k_r };
        let kt = if pr.class == 0 { s.params.material.k_t } else { s.params.wall.k_t };
        if pr.state.bonded == 1 || d > 0.0 {
            e += 0.5 * k * d * d + 0.5 * kt * pr.state.xi.norm2();
        }
    }
    e
}

fn series(s: &System) -> Vec<Real> {
    let mut out = Vec::with_capacity(SERIES.len());
    for (g, _, _) in ROWS {
        let f = s.group_force(g);
        out.extend([f.x, f.y]);
    }
    let w = s.pair_virial();
    out.extend([w.xx, w.xy, w.yx, w.yy]);
    let p = &s.particles;
    let (mut ke, mut my, mut m) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        if p.group[i] == Group::Material {
            ke += 0.5 * p.mass[i] * p.vel[i].norm2();
            my += p.mass[i] * p.pos[i].y;
            m += p.mass[i];
        }
    }
    out.extend([ke, my / m, s.bonds.intact() as Real, 0.0]);
    out
}

/// E_k / (E_k0 + U_0 + W_top + W_g) of each frame (see [`energy_ratio`]), computed on the
/// fly by both codes to stop a diverging run.
struct EnergyInput {
    e0: Real,
    mass: Real,
    w_top: Real,
    last_fy: Option<Real>,
    y0: Option<Real>,
}

impl EnergyInput {
    fn ratio(&mut self, fr: &[Real], steps: Real, tau: Real, v: Real, g: Real) -> Real {
        if let Some(f) = self.last_fy {
            self.w_top += steps * tau * v * 0.5 * (f + fr[1]);
        }
        self.last_fy = Some(fr[1]);
        let y0 = *self.y0.get_or_insert(fr[YCM]);
        let input = self.e0 + self.w_top + self.mass * g * (y0 - fr[YCM]);
        if input > 0.0 {
            fr[KE] / input
        } else if fr[KE] == 0.0 {
            0.0
        } else {
            Real::INFINITY
        }
    }
}

/// The energy put in and its ratio: E_k / (E_k0 + U_0 + W_top + W_g) per frame, W_top the
/// work of the top row (trapezoid over the frames, which must be every step), W_g the
/// work of gravity, U_0 the elastic energy at step 0 (from bdem: both codes start from
/// the same state).
pub fn energy_ratio(case: &Case, e0: Real, frames: &[Frame]) -> Vec<Real> {
    let st = state_of(case);
    let mass: Real = (0..st.len()).filter(|&k| st.group[k] == Group::Material).map(|k| st.mass[k]).sum();
    let mut acc = EnergyInput { e0, mass, w_top: 0.0, last_fy: None, y0: None };
    let mut prev = 0;
    frames
        .iter()
        .map(|f| {
            let r =
                acc.ratio(&f.series, (f.step - prev) as Real, case.dt(), st.wall_speed, def_of(case).gravity_m_per_s2);
            prev = f.step;
            r
        })
        .collect()
}

fn def_of(case: &Case) -> &BondedSampleDef {
    case.bonded_sample.as_ref().expect("a bonded-sample case")
}

/// The energy ratio above which a diverging case stops (both codes): 10 x its
/// `diverge_ratio` (the check needs `diverge_ratio`), `None` for other cases.
fn stop_ratio(case: &Case) -> Option<Real> {
    case.stability.as_ref().filter(|s| s.expect == Expect::Diverges).map(|s| 10.0 * s.diverge_ratio)
}

/// Runs a bonded-sample case in bdem: the series every `output_every` steps. A diverging
/// case stops once its energy ratio passes the stop ratio (or the engine refuses to go
/// on). Returns the run and U_0.
pub fn run_bdem_bonded(case: &Case) -> Result<(BdemRun, Real), ValidateError> {
    let st = state_of(case);
    let (m, w) = case_laws(case);
    let mut s =
        st.to_system(m, w, case.dt()).map_err(|message| ValidateError::Engine { case: case.name.clone(), message })?;
    let e0 = initial_elastic_energy(&s);
    let bonds = st.bonds.clone();
    let mut traj = Trajectory {
        frames: vec![Frame { step: 0, pos: vec![], vel: vec![], force: vec![], series: series(&s) }],
        stopped: None,
    };
    let mass: Real = (0..st.len()).filter(|&k| st.group[k] == Group::Material).map(|k| st.mass[k]).sum();
    let mut acc = EnergyInput { e0, mass, w_top: 0.0, last_fy: None, y0: None };
    let (tau, v, g) = (case.dt(), st.wall_speed, def_of(case).gravity_m_per_s2);
    acc.ratio(&traj.frames[0].series, 0.0, tau, v, g);
    let stop = stop_ratio(case);
    for k in 1..=case.steps {
        if let Err(e) = s.step() {
            traj.stopped = Some(format!("bdem stopped at step {k}: {e}"));
            break;
        }
        if k % case.output_every == 0 {
            let fr = series(&s);
            let r = acc.ratio(&fr, case.output_every as Real, tau, v, g);
            traj.frames.push(Frame { step: k, pos: vec![], vel: vec![], force: vec![], series: fr });
            if let Some(limit) = stop {
                if r.is_nan() || r >= limit {
                    traj.stopped =
                        Some(format!("bdem stopped at step {k}: E_k / energy put in = {r:.3e} >= {limit:.1e}"));
                    break;
                }
            }
        }
    }
    Ok((BdemRun { trajectory: traj, bonds, rule: RotationRule::KeepNorm, models_part_at: None }, e0))
}

/// What a generated script does after the bonding evaluation.
#[derive(Clone, Copy, Debug)]
pub enum Mode {
    /// A validation case: `steps` steps, the series every `output_every` steps, stopping
    /// once E_k / (E_0 + W) >= `stop_ratio` (diverging cases).
    Case {
        /// Steps run.
        steps: u64,
        /// Output interval.
        output_every: u64,
        /// Energy ratio at which the run stops (none: never).
        stop_ratio: Option<Real>,
        /// U_0 + E_k0 (J), the energy at step 0.
        e0: Real,
    },
    /// The benchmark: `warmup` steps, then `steps` timed steps; prints one `BENCH` line.
    Bench {
        /// Untimed steps first.
        warmup: u64,
        /// Timed steps.
        steps: u64,
    },
}

/// The YADE script of a bonded state run with `material` / `wall` laws and time step
/// `dt` (see the module documentation); `title` is the first comment line.
pub fn script(
    st: &BondedState,
    material: &ContactParams,
    wall: &ContactParams,
    dt: Real,
    mode: Mode,
    title: &str,
) -> String {
    let r_min = st.radius.iter().copied().fold(Real::INFINITY, Real::min);
    let gap = st.max_bond_gap().max(1e-3 * r_min);
    // The tangential force of every spring at step 0, as bdem evaluates it: the force on j
    // from i, f_ij minus its normal part (YADE's shearForce is the force on body 2).
    let shear: Vec<(usize, usize, Vec2)> = match st.to_system(*material, *wall, dt) {
        Ok(sys) => {
            let p = &sys.particles;
            sys.neighbors
                .pairs
                .iter()
                .zip(&sys.pair_force)
                .filter(|(pr, _)| pr.state.xi != Vec2::ZERO)
                .map(|(pr, f)| {
                    let (i, j) = (pr.i as usize, pr.j as usize);
                    let d = p.pos[i] - p.pos[j];
                    let n = d / d.norm();
                    let ft = *f - n * f.dot(n);
                    (i, j, ft * -1.0)
                })
                .filter(|(_, _, f)| *f != Vec2::ZERO)
                .collect()
        }
        Err(_) => Vec::new(),
    };
    let c_over_r: Vec<Real> =
        (0..st.len()).filter(|&k| st.group[k] == Group::Material).map(|k| st.damping[k] / st.radius[k]).collect();
    let c_mean = c_over_r.iter().sum::<Real>() / c_over_r.len().max(1) as Real;
    let exact = c_over_r.iter().all(|&c| (c - c_mean).abs() <= 1e-12 * c_mean.abs());
    let mut s = String::new();
    let _ = writeln!(s, "# {title}");
    let _ = writeln!(s, "# Generated by bdem (src/validate/yade_sample.rs); do not edit.");
    let _ = writeln!(s, "# Run: yade {}", ARGS.join(" "));
    if !exact {
        let _ = writeln!(
            s,
            "# bdem's damping is not proportional to R here: LinearDragEngine uses the mean c_i / R_i (timing only)"
        );
    }
    let _ = writeln!(s, "import math, time");
    let _ = writeln!(s, "from yade import *");
    let _ = writeln!(s, "from yade import utils\n");
    let _ = writeln!(s, "DT = {}", num(dt));
    let _ = writeln!(s, "KN = {}", num(material.k_r));
    let _ = writeln!(s, "KT = {}", num(material.k_t));
    let _ = writeln!(s, "MU = {}", num(material.mu));
    let _ = writeln!(s, "MU_WALL = {}", num(wall.mu));
    let _ = writeln!(s, "DCRIT = {}", num(material.d_crit));
    let _ = writeln!(s, "G = {}", num(st.gravity));
    let _ = writeln!(
        s,
        "NU = {}  # LinearDragEngine: F = -6 pi nu R v, nu = c_per_radius / (6 pi)",
        num(c_mean / (6.0 * std::f64::consts::PI))
    );
    let _ = writeln!(
        s,
        "FDET = {}  # detection factor of the bonding step: 1 + 1.01 g_max / (2 R_min)",
        num(1.0 + 1.01 * gap / (2.0 * r_min))
    );
    match mode {
        Mode::Case { steps, output_every, stop_ratio, e0 } => {
            let _ = writeln!(s, "MODE = 'case'");
            let _ = writeln!(s, "STEPS = {steps}");
            let _ = writeln!(s, "EVERY = {output_every}");
            let _ = writeln!(s, "STOP = {}", stop_ratio.map_or("None".to_string(), num));
            let _ = writeln!(s, "E0 = {}", num(e0));
            let _ = writeln!(s, "V_TOP = {}", num(st.wall_speed));
        }
        Mode::Bench { warmup, steps } => {
            let _ = writeln!(s, "MODE = 'bench'");
            let _ = writeln!(s, "WARMUP = {warmup}");
            let _ = writeln!(s, "STEPS = {steps}");
        }
    }
    let _ = writeln!(
        s,
        "# x (m), y (m), R (m), mass (kg), vx, vy (m/s), group (0 sample, 1 bottom, 2 top, 3 left, 4 right)"
    );
    let _ = writeln!(s, "P = [");
    for k in 0..st.len() {
        let _ = writeln!(
            s,
            "({}, {}, {}, {}, {}, {}, {}),",
            num(st.pos[k].x),
            num(st.pos[k].y),
            num(st.radius[k]),
            num(st.mass[k]),
            num(st.vel[k].x),
            num(st.vel[k].y),
            group_code(st.group[k])
        );
    }
    let _ = writeln!(s, "]");
    let _ = writeln!(s, "# bdem's intact bonds (i < j)");
    let list: Vec<String> = st.bonds.iter().map(|(i, j)| format!("({i},{j})")).collect();
    let _ = writeln!(s, "BONDS = [");
    for chunk in list.chunks(16) {
        let _ = writeln!(s, "{},", chunk.join(","));
    }
    let _ = writeln!(s, "]");
    let _ = writeln!(s, "# bdem's tangential force at step 0 on j from i (N) of the pairs (i, j) with a spring");
    let _ = writeln!(s, "SHEAR = {{");
    for (i, j, f) in &shear {
        let _ = writeln!(s, "({i},{j}): ({}, {}),", num(f.x), num(f.y));
    }
    let _ = writeln!(s, "}}");
    s.push_str(SCRIPT_BODY);
    s
}

/// The state-independent part of the script.
const SCRIPT_BODY: &str = r#"
O.dt = DT
ids = []
for (x, y, R, m, vx, vy, grp) in P:
    wall = grp != 0
    mat = O.materials.append(CohFrictMat(young=KN / R, poisson=KT / KN, density=1000.0,
        frictionAngle=math.atan(MU_WALL if wall else MU), isCohesive=True, fragile=True,
        normalCohesion=1e30, shearCohesion=1e30, momentRotationLaw=False))
    b = utils.sphere((x, y, 0.0), R, material=mat, fixed=wall)
    b.state.blockedDOFs = 'xyzXYZ' if wall else 'zXYZ'
    b.state.mass = m
    b.groupMask = 3 if wall else 1
    ids.append(O.bodies.append(b))
FREE = [k for k in ids if P[k][6] == 0]
ROWS = [[k for k in ids if P[k][6] == g] for g in (2, 1, 3, 4)]
MASS = sum(P[k][3] for k in FREE)

engines = [ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=FDET, label='bo1')], avoidSelfInteractionMask=2, label='coll'),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=FDET, avoidGranularRatcheting=False, label='ig2')],
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False, label='ip2')],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(label='law2')])]
if NU > 0:
    engines.append(LinearDragEngine(ids=FREE, nu=NU))
# getStress(1.0) of an output step at x_n, before NewtonIntegrator moves the bodies to x_{n+1}.
WANT = [False]
STRESS = [None]
def grab():
    if WANT[0]:
        STRESS[0] = utils.getStress(1.0)
        WANT[0] = False
if MODE == 'case':
    engines.append(PyRunner(command='grab()', iterPeriod=1, label='grabber'))
engines.append(NewtonIntegrator(damping=0.0, gravity=(0, -G, 0), label='newton'))
O.engines = engines

# Bonding evaluation at x_0 with every velocity 0 (no shear increment).
for b in O.bodies:
    b.state.vel = Vector3(0, 0, 0)
newton.dead = True
O.step()
O.forces.f(0, sync=True)
bonds = set(BONDS)
found = set()
found_shear = set()
for i in O.interactions:
    if not i.isReal:
        continue
    key = (min(i.id1, i.id2), max(i.id1, i.id2))
    p = i.phys
    p.kn = KN
    p.ks = KT
    p.shearForce = Vector3(0, 0, 0)
    if key in SHEAR:
        sign = 1.0 if i.id2 == key[1] else -1.0
        p.shearForce = Vector3(sign * SHEAR[key][0], sign * SHEAR[key][1], 0)
        found_shear.add(key)
    if key in bonds:
        p.cohesionBroken = False
        p.fragile = True
        p.cohesionDisablesFriction = True
        p.unp = 0
        p.normalAdhesion = KN * DCRIT
        p.shearAdhesion = KT * DCRIT
        found.add(key)
    else:
        p.cohesionBroken = True
        p.normalAdhesion = 0
        p.shearAdhesion = 0
        if i.geom.penetrationDepth <= 0:
            p.normalForce = Vector3(0, 0, 0)
if found != bonds:
    raise RuntimeError('bonds not detected by YADE: %r' % sorted(bonds - found)[:10])
if len(found_shear) != len(SHEAR):
    raise RuntimeError('pairs with a tangential spring not detected by YADE: %r' % sorted(set(SHEAR) - found_shear)[:10])
ip2.setCohesionNow = False
bo1.aabbEnlargeFactor = 1.0
ig2.interactionDetectionFactor = 1.0
newton.dead = False
F0 = [Vector3(0, 0, 0) for k in ids]
for i in O.interactions:
    if i.isReal:
        g = i.phys.normalForce + i.phys.shearForce
        F0[i.id1] = F0[i.id1] - g
        F0[i.id2] = F0[i.id2] + g
S0 = utils.getStress(1.0)
x0 = [Vector3(b.state.pos) for b in O.bodies]
v0 = [Vector3(P[k][4], P[k][5], 0) for k in ids]
# First half step by the script: v_1/2 = v_0 + dt/2 (F_0 - c v_0)/m + dt/2 g, x_1 = x_0 + dt v_1/2.
CD = [6 * math.pi * NU * P[k][2] for k in ids]
for k in ids:
    b = O.bodies[k]
    if P[k][6] != 0:
        v = v0[k]
    else:
        v = v0[k] + (F0[k] - CD[k] * v0[k]) * (0.5 * DT / P[k][3]) + Vector3(0, -G, 0) * (0.5 * DT)
    b.state.vel = v
    b.state.pos = x0[k] + v * DT

def intact():
    n = 0
    for i in O.interactions:
        if i.isReal and not i.phys.cohesionBroken:
            n += 1
    return n

if MODE == 'bench':
    O.run(WARMUP, True)
    t0 = time.time()
    O.run(STEPS, True)
    secs = time.time() - t0
    print('BENCH steps %d seconds %r free %d bodies %d interactions %d intact %d' % (STEPS, secs, len(FREE), len(ids), len([i for i in O.interactions if i.isReal]), intact()))
else:
    out = open('yade_out.txt', 'w')
    def row(n, fs, xs, vs, s, secs):
        vals = []
        for r in ROWS:
            vals += [sum(fs[k][0] for k in r), sum(fs[k][1] for k in r)]
        vals += [-s[0, 0], -s[0, 1], -s[1, 0], -s[1, 1]]
        ke = sum(0.5 * P[k][3] * vs[k].squaredNorm() for k in FREE)
        ycm = sum(P[k][3] * xs[k][1] for k in FREE) / MASS
        vals += [ke, ycm, intact(), secs]
        out.write('%d %s\n' % (n, ' '.join(repr(float(v)) for v in vals)))
        return vals
    v0 = [Vector3(0, 0, 0) if P[k][6] == 0 else v0[k] for k in ids]
    r0 = row(0, F0, x0, v0, S0, 0.0)
    e_in = E0
    w_top = 0.0
    last_fy = r0[1]
    y0 = r0[13]
    t0 = time.time()
    n = 0
    while n < STEPS:
        if EVERY > 1:
            O.run(EVERY - 1, True)
            n += EVERY - 1
        xb = [Vector3(O.bodies[k].state.pos) for k in ids]
        vb = [Vector3(O.bodies[k].state.vel) for k in ids]
        WANT[0] = True
        O.step()
        n += 1
        fs = [O.forces.f(k) for k in ids]
        vs = [vb[k] if P[k][6] != 0 else (vb[k] + O.bodies[k].state.vel) * 0.5 for k in ids]
        r = row(n, fs, xb, vs, STRESS[0], time.time() - t0)
        if STOP is not None:
            w_top += EVERY * DT * V_TOP * 0.5 * (last_fy + r[1])
            last_fy = r[1]
            inp = E0 + w_top + MASS * G * (y0 - r[13])
            ratio = r[12] / inp if inp > 0 else float('inf')
            if not (ratio < STOP):
                out.write('stop %d energy ratio %r\n' % (n, ratio))
                break
    out.write('end\n')
    out.close()
"#;

/// Parses the script's output (`step` and the [`SERIES`] values per row, optional `stop`
/// line, final `end`).
pub fn parse_output(text: &str) -> Result<Trajectory, String> {
    let mut t = Trajectory::default();
    let mut ended = false;
    for (ln, line) in text.lines().enumerate() {
        let v: Vec<&str> = line.split_whitespace().collect();
        match v.first().copied() {
            None => continue,
            Some("end") => {
                ended = true;
                continue;
            }
            Some("stop") => {
                t.stopped = Some(
                    format!("YADE stopped at step {}", v.get(1).unwrap_or(&"?"))
                        + &v[2..].join(" ").replace("energy ratio", ": E_k / energy put in ="),
                );
                continue;
            }
            Some(_) => {}
        }
        if v.len() != SERIES.len() + 1 {
            return Err(format!("line {}: {} columns, expected {}", ln + 1, v.len(), SERIES.len() + 1));
        }
        let step: u64 = v[0].parse().map_err(|_| format!("line {}: bad step `{}`", ln + 1, v[0]))?;
        let series: Vec<Real> = v[1..]
            .iter()
            .map(|x| x.parse::<Real>().map_err(|_| format!("line {}: bad number `{x}`", ln + 1)))
            .collect::<Result<_, _>>()?;
        t.frames.push(Frame { step, pos: vec![], vel: vec![], force: vec![], series });
    }
    if !ended {
        return Err("no `end` line: the script did not finish".into());
    }
    Ok(t)
}

/// The script of a bonded-sample case.
pub fn case_script(case: &Case, e0: Real) -> String {
    let st = state_of(case);
    let (m, w) = case_laws(case);
    let mode = Mode::Case { steps: case.steps, output_every: case.output_every, stop_ratio: stop_ratio(case), e0 };
    let title = format!("bdem validate yade: case validation/cases/yade/{}.toml", case.name);
    script(&st, &m, &w, case.dt(), mode, &title)
}

// Two curves and their labels: one argument per plot field reads best at the call sites.
/// Largest angular frequency omega_max (rad/s) of the bonded network at the initial
/// positions: every bond and every overlapping pair is a spring k_n n n^T + k_t t t^T
/// (a sticking contact's tangential spring included), walls fixed, sample masses; by
/// power iteration on M^-1/2 K M^-1/2. Velocity Verlet is stable for omega_max tau < 2.
pub fn max_angular_frequency(case: &Case) -> Real {
    let st = state_of(case);
    let free: Vec<bool> = st.group.iter().map(|g| *g == Group::Material).collect();
    let (kn, kt) = (case.law.k_n_n_per_m, case.law.k_t_n_per_m);
    let bonded: std::collections::HashSet<(usize, usize)> = st.bonds.iter().copied().collect();
    let r_max = st.radius.iter().copied().fold(0.0, Real::max);
    let mut springs: Vec<Spring> = Vec::new();
    for_each_near_pair(&st.pos, r_max, &free, |i, j| {
        let d = st.pos[i] - st.pos[j];
        let delta = st.radius[i] + st.radius[j] - d.norm();
        if bonded.contains(&(i, j)) || delta > 0.0 {
            let u = d / d.norm();
            // k_n u u^T + k_t t t^T with t = u turned by 90 degrees.
            let b = [kn * u.x * u.x + kt * u.y * u.y, (kn - kt) * u.x * u.y, kn * u.y * u.y + kt * u.x * u.x];
            springs.push((i, j, b));
        }
    });
    network::max_angular_frequency(&free, &st.mass, &springs, 1.0, 5000, 1e-12)
}

/// Compares bdem's run of a bonded-sample case with YADE's (`e0`: U_0 at step 0).
pub fn compare_bonded(case: &Case, bdem: &Trajectory, peer: &Trajectory, e0: Real) -> CaseComparison {
    let name = case.name.as_str();
    let st = state_of(case);
    let mut out = CaseComparison::default();
    let Some(common) = common_frames(&mut out, case, bdem, peer, YADE) else {
        return out;
    };
    let (fa, fb) = (&bdem.frames, &peer.frames);
    let (a, b) = (&fa[..common], &fb[..common]);
    let steps: Vec<Real> = a.iter().map(|f| f.step as Real).collect();
    let sel = |fr: &[Frame], r: std::ops::Range<usize>| -> Vec<Vec<Real>> {
        fr.iter().map(|f| f.series[r.clone()].to_vec()).collect()
    };
    let wt = st.width * st.thickness;
    let eps_of =
        |fr: &[Frame]| -> Vec<Real> { fr.iter().map(|f| st.wall_speed * case.dt() * f.step as Real / st.h0).collect() };
    let sigma = |fr: &[Frame]| -> Vec<Real> { fr.iter().map(|f| f.series[1] / wt).collect() };
    let (ea, eb) = (eps_of(fa), eps_of(fb));
    let (sa, sb) = (sigma(fa), sigma(fb));
    let (pa, pb) = (curve_properties(&ea, &sa), curve_properties(&eb, &sb));
    let n_bonds = st.bonds.len() as Real;
    for c in &case.compares {
        let tol = c.tolerance;
        match c.quantity {
            Quantity::WallForces => {
                for (r, (g, row, _)) in ROWS.iter().enumerate() {
                    if !st.group.contains(g) {
                        continue;
                    }
                    let (va, vb) = (sel(a, 2 * r..2 * r + 2), sel(b, 2 * r..2 * r + 2));
                    wall_row_check(&mut out, name, row, &steps, &va, &vb, tol, YADE);
                }
            }
            Quantity::Virial => {
                let (va, vb) = (sel(a, W0..W0 + 4), sel(b, W0..W0 + 4));
                norm_check(&mut out, name, "contact stress sum pair_virial vs -getStress(1)", &steps, &va, &vb, tol);
                component_info(&mut out, name, "stress sum", &["xx", "xy", "yx", "yy"], &steps, &va, &vb);
                out.plots.push(two_code_plot(
                    "stress_sum_yy.png",
                    format!("{name}: contact stress sum W_yy"),
                    "step",
                    "W_yy (N m)",
                    (&steps, va.iter().map(|v| v[3]).collect()),
                    YADE,
                    (&steps, vb.iter().map(|v| v[3]).collect()),
                ));
            }
            Quantity::StressStrain => {
                // Up to the peer's peak: max |sigma_a - sigma_b| / sigma_c(peer).
                let kmax = pb.map_or(common - 1, |p| p.peak_index.min(common - 1));
                let peak = sb[..=kmax].iter().copied().fold(0.0, Real::max);
                let mut worst = (0.0, 0);
                for k in 0..=kmax {
                    let e = relative_error(sa[k], sb[k], peak);
                    if e > worst.0 || e.is_nan() {
                        worst = (e, k);
                    }
                }
                let k = worst.1;
                out.checks.push(Check::from_error(
                    name,
                    format!("sigma_yy(eps) up to YADE's peak at eps {:.5} (worst eps {:.5})", eb[kmax], eb[k]),
                    sa[k],
                    sb[k],
                    worst.0,
                    tol,
                ));
                out.plots.push(two_code_plot(
                    "stress_strain.png",
                    format!("{name}: sigma_yy = F_top / (w t)"),
                    "eps_yy",
                    "sigma_yy (Pa)",
                    (&ea, sa.clone()),
                    YADE,
                    (&eb, sb.clone()),
                ));
            }
            Quantity::PeakStress => {
                let (va, vb) = (pa.map_or(Real::NAN, |p| p.sigma_c_pa), pb.map_or(Real::NAN, |p| p.sigma_c_pa));
                let (ka, kb) = (pa.map_or(0.0, |p| p.eps_at_peak), pb.map_or(0.0, |p| p.eps_at_peak));
                out.checks.push(Check::relative(
                    name,
                    format!("sigma_c (at eps {ka:.5} / {kb:.5})"),
                    va,
                    vb,
                    vb.abs(),
                    tol,
                ));
            }
            Quantity::YoungsModulus => {
                let e = |p: Option<crate::measure::CurveProperties>| {
                    p.and_then(|p| p.youngs_modulus_pa).unwrap_or(Real::NAN)
                };
                let (va, vb) = (e(pa), e(pb));
                out.checks.push(Check::relative(
                    name,
                    "E (fit sigma_c/4..3 sigma_c/4 before the peak)".into(),
                    va,
                    vb,
                    vb.abs(),
                    tol,
                ));
            }
            Quantity::BrokenBonds => {
                let broken = |f: &Frame| n_bonds - f.series[INTACT];
                let kb = pb.map_or(common - 1, |p| p.peak_index.min(common - 1));
                for (label, k) in [("at YADE's peak", kb), ("at the end", common - 1)] {
                    let (x, y) = (broken(&a[k]), broken(&b[k]));
                    out.checks.push(Check::relative(
                        name,
                        format!("broken bonds {label} (step {})", a[k].step),
                        x,
                        y,
                        y.abs(),
                        tol,
                    ));
                }
                out.plots.push(two_code_plot(
                    "broken_bonds.png",
                    format!("{name}: broken bonds"),
                    "eps_yy",
                    "bonds broken",
                    (&ea, fa.iter().map(broken).collect()),
                    YADE,
                    (&eb, fb.iter().map(broken).collect()),
                ));
            }
            _ => out
                .checks
                .push(Check::failed(name, format!("`{}` is not defined for bonded-sample cases", c.quantity.name()))),
        }
    }
    if let Some(stab) = &case.stability {
        let (ra, rb) = (energy_ratio(case, e0, a), energy_ratio(case, e0, b));
        let net =
            EnergyCheck::of_case(case, max_angular_frequency(case), "bonded network", "E_k / (E_0 + W_top + W_g)");
        let (ta, tb) = (EnergyTrace::of(&steps, &ra, bdem), EnergyTrace::of(&steps, &rb, peer));
        push_energy_checks(&mut out, name, stab, &net, ta, YADE, tb);
    }
    out
}

/// One row of a bonded-sample case's series table (`bdem_series.csv`, `yade_series.csv`):
/// an output step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SeriesRow<'a> {
    /// `step`: the output step.
    pub step: u64,
    /// One column per name of [`SERIES`], `{:e}`: the walls' forces (N), the virial (N m),
    /// `ke` (J), `y_cm` (m), `bonds_intact` (count), `step_seconds` (s).
    #[serde(serialize_with = "sci_seq")]
    pub series: &'a [Real],
}

/// The series of a code's frames as CSV ([`SeriesRow`]), one row per output step.
pub fn series_csv(t: &Trajectory) -> String {
    let rows = t.frames.iter().map(|f| SeriesRow { step: f.step, series: &f.series });
    write_table(std::iter::once("step").chain(SERIES), rows)
}

/// Writes both codes' series of a bonded-sample case as `bdem_series.csv` and
/// `yade_series.csv` in `dir` ([`SeriesRow`]: step, then the [`SERIES`] columns).
pub fn write_series(dir: &Path, r: &CaseResult) -> Result<(), ValidateError> {
    for (file, t) in [("bdem_series.csv", &r.bdem.trajectory), ("yade_series.csv", &r.peer)] {
        crate::output::write_atomic(&dir.join(file), series_csv(t).as_bytes())
            .map_err(|e| ValidateError::Io { path: dir.join(file).display().to_string(), message: e.to_string() })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = r#"
description = "small bonded sample"
peer = "yade"
dt_over_bound = 0.8
steps = 20
output_every = 10
density_kg_per_m3 = 2630.0
[law]
k_n_n_per_m = 1.28e6
k_t_n_per_m = 1.28e6
mu = 0.1
tangential_rotation = "keep-norm"
bonded = true
d_crit_m = 5e-6
[bonded_sample]
n_particles = 60
r_min_m = 10e-6
r_max_m = 15e-6
box_width_m = 160e-6
box_height_m = 320e-6
seed = 2
confinement = "confined"
wall_speed_m_per_s = 0.2
gravity_m_per_s2 = 9.81
damping_c_per_radius_kg_per_s_m = 300.0
bonding_d_crit_m = 0.75e-6
[[compare]]
quantity = "wall_forces"
tolerance = 1e-6
why = "test"
"#;

    /// The case is built from bdem's preparation: walls driven, the sample free, every
    /// bond and spring of the state in the rebuilt system (its forces at step 0 equal the
    /// prepared system's), and the script carries every particle, bond and spring.
    #[test]
    fn bonded_sample_case_carries_the_prepared_state() {
        let c = setup::prepare(Case::from_toml("small", SMALL).unwrap()).unwrap();
        let st = setup::bonded_state(&c).unwrap();
        assert_eq!(st.n_material(), 60);
        assert_eq!(c.particles.len(), st.len());
        assert!(c.particles.iter().zip(&st.group).all(|(p, g)| p.driven == (*g != Group::Material)));
        assert!(!st.bonds.is_empty() && !st.springs.is_empty());
        let (m, w) = case_laws(&c);
        let s = st.to_system(m, w, c.dt()).unwrap();
        assert_eq!(s.bonds.intact(), st.bonds.len());
        let script = case_script(&c, initial_elastic_energy(&s));
        let bonds = script.split("BONDS = [\n").nth(1).unwrap().split("\n]").next().unwrap();
        assert_eq!(bonds.matches('(').count(), st.bonds.len());
        let shear = script.split("SHEAR = {\n").nth(1).unwrap().split("\n}").next().unwrap();
        assert!(shear.lines().count() > 0 && shear.lines().count() <= st.springs.len());
        assert!(script.contains("avoidSelfInteractionMask=2") && script.contains("MODE = 'case'"));
        // bdem's run: the frames at 0, 10, 20 with every series.
        let (run, _) = run_bdem_bonded(&c).unwrap();
        assert_eq!(run.trajectory.frames.iter().map(|f| f.step).collect::<Vec<_>>(), vec![0, 10, 20]);
        assert!(run.trajectory.frames.iter().all(|f| f.series.len() == SERIES.len()));
    }

    /// The series table through `csv` keeps the bytes of the hand-written format it
    /// replaces (commit fb742aa: `step`, then `{:e}` of each series value).
    #[test]
    fn series_table_keeps_the_hand_written_bytes() {
        let old = |t: &Trajectory| {
            let mut s = format!("step,{}\n", SERIES.join(","));
            for f in &t.frames {
                let vals: Vec<String> = f.series.iter().map(|v| format!("{v:e}")).collect();
                let _ = writeln!(s, "{},{}", f.step, vals.join(","));
            }
            s
        };
        let reals = [0.0, -0.0, 1e-3, -2.5e9, 587.0, 5e-324, f64::MAX, f64::NAN, f64::INFINITY];
        let frame = |step: u64| Frame {
            step,
            pos: vec![],
            vel: vec![],
            force: vec![],
            series: (0..SERIES.len()).map(|k| reals[(k + step as usize) % reals.len()]).collect(),
        };
        let mut t = Trajectory::default();
        assert_eq!(series_csv(&t), old(&t));
        t.frames = (0..20).map(frame).collect();
        assert_eq!(series_csv(&t), old(&t));
    }

    /// The output parser reads full-precision rows and the stop line, and refuses an
    /// unfinished file or a short row.
    #[test]
    fn output_is_parsed() {
        let row = |n: u64| format!("{n} {}\n", vec!["1.0000000000000002"; SERIES.len()].join(" "));
        let text = format!("{}{}stop 1 energy ratio 123.0\nend\n", row(0), row(1));
        let t = parse_output(&text).unwrap();
        assert_eq!(t.frames.len(), 2);
        assert_eq!(t.frames[1].series[3], 1.0000000000000002);
        assert!(t.stopped.unwrap().contains("YADE stopped at step 1"));
        assert!(parse_output(&text.replace("end\n", "")).unwrap_err().contains("did not finish"));
        assert!(parse_output("0 1.0 2.0\nend\n").is_err());
    }
}
