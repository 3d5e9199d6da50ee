//! The benchmark side by side (`scripts/bench-vs-peers.sh`): the sample `bdem bench`
//! times, written as a LIGGGHTS deck and a YADE script that time the same step on the
//! same positions, radii, walls and bonds (our own generators; nothing is copied from the
//! peers).
//!
//! * LIGGGHTS, in its harmonic-bond form (validation/README.md, "How LIGGGHTS computes
//!   bdem's law" and "The peers in the side-by-side benchmark"): `atom_style hybrid granular molecular`, the bonds as `bond_style harmonic`
//!   with K = k_n / 2 and r0 = R_i + R_j (one bond type per distinct r0), the sample in
//!   molecule 1 with `neigh_modify exclude molecule free` (LIGGGHTS' bonded sample has no
//!   granular pairs inside the molecule and no bond tangential spring or breakage), the
//!   walls in molecule 0 interacting granularly with `hooke/stiffness` + `tangential
//!   history`, gravity, `fix viscous` with the mean of bdem's c_i, the top row by `fix move
//!   linear`. The loop time of the timed `run` is LIGGGHTS' own `Loop time` line.
//! * YADE: the bonded-sample script of [`super::yade_sample`] in [`Mode::Bench`]
//!   (CohFrictMat, ScGeom6D, CohesionMoment law, `LinearDragEngine` with the mean
//!   c_i / R_i: bdem's default damping c_i = gamma sqrt(k_r m_i) is not proportional to R,
//!   which changes no cost), timed with `time.time()` around `O.run(N, True)`.
//!
//! bdem's benchmark starts from the prepared state with its tangential springs; the peers
//! start it with every spring at 0. The cost of a step does not depend on that.

use super::peer::yade::{bonded_script, Mode};
use super::setup::BondedState;
use super::trajectory::num;
use crate::deck::Deck;
use crate::physics::math::Real;
use crate::physics::particles::Group;
use crate::physics::system::System;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// File name of the LIGGGHTS benchmark deck (in `DIR/liggghts/`).
pub const LIGGGHTS_DECK: &str = "in.bench";
/// File name of the LIGGGHTS benchmark data file.
pub const LIGGGHTS_DATA: &str = "bench.data";
/// File name of the YADE benchmark script (in `DIR/yade/`).
pub const YADE_SCRIPT: &str = "script.py";

/// LIGGGHTS atom type of a group: 1 sample, 2 fixed walls, 3 the moving top row.
fn atom_type(g: Group) -> u32 {
    match g {
        Group::Material => 1,
        Group::Top => 3,
        _ => 2,
    }
}

/// Distinct bond rest lengths r0 = R_i + R_j, in order of first appearance.
fn bond_types(st: &BondedState) -> Vec<Real> {
    let mut seen = std::collections::HashMap::new();
    let mut types = Vec::new();
    for &(i, j) in &st.bonds {
        let r0 = st.radius[i] + st.radius[j];
        seen.entry(r0.to_bits()).or_insert_with(|| {
            types.push(r0);
            types.len()
        });
    }
    types
}

/// The LIGGGHTS data file of the benchmark state (hybrid granular molecular: id type x y
/// z diameter density molecule; velocities; bonds).
pub fn liggghts_data(st: &BondedState) -> String {
    let r_max = st.radius.iter().copied().fold(0.0, Real::max);
    let (mut lo, mut hi) = ([Real::INFINITY; 2], [Real::NEG_INFINITY; 2]);
    for k in 0..st.len() {
        lo[0] = lo[0].min(st.pos[k].x);
        lo[1] = lo[1].min(st.pos[k].y);
        hi[0] = hi[0].max(st.pos[k].x);
        hi[1] = hi[1].max(st.pos[k].y);
    }
    let m = 10.0 * r_max;
    let types = bond_types(st);
    let index: std::collections::HashMap<u64, usize> =
        types.iter().enumerate().map(|(t, r)| (r.to_bits(), t + 1)).collect();
    let mut s = String::new();
    let _ = writeln!(s, "LIGGGHTS data file written by bdem bench --peer-inputs (the bdem bench sample)\n");
    let _ =
        writeln!(s, "{} atoms\n3 atom types\n{} bonds\n{} bond types", st.len(), st.bonds.len(), types.len().max(1));
    let _ = writeln!(
        s,
        "\n{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi",
        num(lo[0] - m),
        num(hi[0] + m),
        num(lo[1] - m),
        num(hi[1] + m),
        num(-2.0 * r_max),
        num(2.0 * r_max)
    );
    let _ = writeln!(s, "\nAtoms\n");
    let rho = num(st.density);
    for k in 0..st.len() {
        let mol = u32::from(st.group[k] == Group::Material);
        let _ = writeln!(
            s,
            "{} {} {} {} 0 {} {rho} {mol}",
            k + 1,
            atom_type(st.group[k]),
            num(st.pos[k].x),
            num(st.pos[k].y),
            num(2.0 * st.radius[k])
        );
    }
    let _ = writeln!(s, "\nVelocities\n");
    for k in 0..st.len() {
        let _ = writeln!(s, "{} {} {} 0 0 0 0", k + 1, num(st.vel[k].x), num(st.vel[k].y));
    }
    let _ = writeln!(s, "\nBonds\n");
    for (b, &(i, j)) in st.bonds.iter().enumerate() {
        let t = index[&(st.radius[i] + st.radius[j]).to_bits()];
        let _ = writeln!(s, "{} {t} {} {}", b + 1, i + 1, j + 1);
    }
    s
}

/// The LIGGGHTS deck of the benchmark: `warmup` untimed steps, then `steps` timed ones.
pub fn liggghts_deck(st: &BondedState, warmup: u64, steps: u64) -> String {
    let l = &st.material;
    let free: Vec<usize> = (0..st.len()).filter(|&k| st.group[k] == Group::Material).collect();
    let c_mean = free.iter().map(|&k| st.damping[k]).sum::<Real>() / free.len().max(1) as Real;
    let v_top = st.vel.iter().zip(&st.group).find(|(_, g)| **g == Group::Top).map_or(0.0, |(v, _)| v.y);
    let mut s = String::new();
    let _ = writeln!(s, "# The bdem bench sample in LIGGGHTS' harmonic-bond form. Generated by bdem; do not edit.");
    let _ = writeln!(s, "# Run: liggghts -in {LIGGGHTS_DECK} -log log.liggghts -echo none");
    let _ = writeln!(s, "units si\natom_style hybrid granular molecular\natom_modify map array");
    let _ = writeln!(s, "dimension 2\nboundary f f p\nnewton off\ncommunicate single vel yes");
    let _ = writeln!(s, "read_data {LIGGGHTS_DATA}");
    let _ = writeln!(s, "group free type 1\ngroup top type 3");
    let _ = writeln!(s, "# 3D sphere masses 4/3 pi R^3 rho, exactly bdem's");
    for k in 0..st.len() {
        let _ = writeln!(s, "set atom {} mass {}", k + 1, num(st.mass[k]));
    }
    let _ = writeln!(s, "neighbor {} bin", num(st.skin));
    let _ = writeln!(
        s,
        "# the bonded sample is molecule 1 (no granular pairs inside it), walls molecule 0; no wall-wall pairs"
    );
    let _ =
        writeln!(s, "neigh_modify delay 0 exclude molecule free exclude type 2 2 exclude type 2 3 exclude type 3 3");
    let nine = |v: Real| vec![num(v); 9].join(" ");
    let w = &st.wall;
    let _ = writeln!(s, "fix m1 all property/global kn peratomtypepair 3 {}", nine(w.k_r));
    let _ = writeln!(s, "fix m2 all property/global kt peratomtypepair 3 {}", nine(w.k_t));
    let _ = writeln!(s, "fix m3 all property/global gamman peratomtypepair 3 {}", nine(0.0));
    let _ = writeln!(s, "fix m4 all property/global gammat peratomtypepair 3 {}", nine(0.0));
    let _ = writeln!(s, "fix m5 all property/global coefficientFriction peratomtypepair 3 {}", nine(w.mu));
    let _ = writeln!(s, "pair_style gran model hooke/stiffness tangential history tangential_damping off");
    let _ = writeln!(s, "pair_coeff * *");
    let _ = writeln!(s, "# harmonic E = K (r - r0)^2: K = k_n / 2, r0 = R_i + R_j");
    let _ = writeln!(s, "bond_style harmonic");
    for (t, r0) in bond_types(st).iter().enumerate() {
        let _ = writeln!(s, "bond_coeff {} {} {}", t + 1, num(0.5 * l.k_r), num(*r0));
    }
    let _ = writeln!(s, "timestep {}", num(st.dt));
    let _ = writeln!(s, "fix e2d all enforce2d");
    let _ = writeln!(s, "fix grav free gravity {} vector 0 -1 0", num(st.gravity));
    if c_mean > 0.0 {
        let _ = writeln!(s, "# bdem's c_i vary with the particle; the mean (same cost)");
        let _ = writeln!(s, "fix visc free viscous {}", num(c_mean));
    }
    let _ = writeln!(s, "fix integ free nve");
    let _ = writeln!(s, "fix mvtop top move linear 0 {} NULL", num(v_top));
    let _ = writeln!(s, "thermo {}", warmup.max(1));
    let _ = writeln!(s, "run {warmup}");
    let _ = writeln!(s, "thermo {steps}");
    let _ = writeln!(s, "run {steps}");
    s
}

/// Writes `dir/liggghts/{in.bench, bench.data}` and `dir/yade/script.py` for the
/// benchmark system `sys` of `deck` (compression started); returns the files written.
pub fn write_peer_inputs(
    sys: &System,
    deck: &Deck,
    dir: &Path,
    liggghts_steps: u64,
    yade_steps: u64,
) -> std::io::Result<Vec<PathBuf>> {
    let st = BondedState::from_system(sys, deck);
    let (lig, yd) = (dir.join("liggghts"), dir.join("yade"));
    std::fs::create_dir_all(&lig)?;
    std::fs::create_dir_all(&yd)?;
    let files = vec![lig.join(LIGGGHTS_DECK), lig.join(LIGGGHTS_DATA), yd.join(YADE_SCRIPT)];
    std::fs::write(&files[0], liggghts_deck(&st, 200, liggghts_steps))?;
    std::fs::write(&files[1], liggghts_data(&st))?;
    let mode = Mode::Bench { warmup: 200, steps: yade_steps };
    let title = format!("bdem bench sample (deck hash {}) timed in YADE", &deck.hash()[..12]);
    std::fs::write(&files[2], bonded_script(&st, &st.material, &st.wall, st.dt, mode, &title))?;
    Ok(files)
}
