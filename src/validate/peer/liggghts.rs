//! LIGGGHTS as a peer: the input deck and data file written from a case by our own
//! code (nothing is copied from LIGGGHTS' examples), the run of the `liggghts` binary in
//! a work folder, and the parser of its dump at full precision ([`Liggghts`], the
//! [`Peer`] of `bdem validate liggghts`).
//!
//! How the deck makes LIGGGHTS-PUBLIC 3.8.0 compute bdem's law (measured; see
//! validation/README.md, "How LIGGGHTS computes bdem's law"):
//!
//! * `pair_style gran model hooke/stiffness tangential history tangential_damping off`
//!   with `kn`, `kt` absolute (N/m), `gamman = gammat = 0` (no damping) and
//!   `coefficientFriction` = mu. Its tangential spring is turned by plain projection
//!   (bdem's `tangential_rotation = "project"`) and reset to -F_t/k_t when sliding.
//! * 2D (`dimension 2`, `fix enforce2d`, z periodic); masses set atom by atom with
//!   `set atom ID mass m` to bdem's 4/3 pi R^3 rho (the data file's density alone would
//!   give pi R^2 rho in 2D).
//! * Free particles: `fix nve` (not `nve/sphere`: no rotation, omega stays 0). Driven
//!   particles at rest: in no integrator. Moving: `fix move linear vx vy NULL`
//!   (x = x0 + v t). Orbiting: `fix move variable` with the circle as displacement and
//!   the chord velocity, as bdem is driven.
//! * Bonded cases: `atom_style hybrid granular molecular`, every atom in molecule 1,
//!   `neigh_modify exclude molecule all` (no granular pair inside the molecule) and
//!   `bond_style harmonic` with K = k_n/2 (LAMMPS' E = K (r - r0)^2) and
//!   r0 = R_i + R_j, one bond type per distinct r0.
//! * Output: `dump custom` of id x y vx vy fx fy every `output_every` steps with
//!   `%.17g` (round-trip exact), sorted by id. The forces of a dump are the pair and bond
//!   forces of that step (the dump comes after the final integration).
//!
//! (About 730 lines, over the ~700 of the other files: the writers of both case kinds,
//! particles and granular samples, share the header, box and atom writers of the deck and
//! data file, and their parsers the dump reader, so they stay in one file with the
//! [`Peer`] implementation that uses them.)

use super::{debian_package_version, find_on_path, find_peer, Peer, PeerOutput, PeerParseError};
use crate::io_error::IoError;
use crate::physics::math::{Real, Vec2};
use crate::physics::particles::Group;
use crate::validate::bdem::BdemSide;
use crate::validate::case::{Case, CaseKind, Expect};
use crate::validate::compare::CaseComparison;
use crate::validate::error::{io_err, ValidateError};
use crate::validate::pair::compare_case;
use crate::validate::references::ProvenanceText;
use crate::validate::sample::{ROWS, SERIES};
use crate::validate::setup::SKIN_M;
use crate::validate::trajectory::{num, Frame, Trajectory};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// File name of the generated input deck.
pub const DECK_FILE: &str = "in.liggghts";
/// File name of the generated data file.
pub const DATA_FILE: &str = "data.liggghts";
/// File name of LIGGGHTS' dump.
pub const DUMP_FILE: &str = "dump.liggghts";
/// File name of LIGGGHTS' log.
pub const LOG_FILE: &str = "log.liggghts";
/// The arguments bdem gives the binary (in the work folder). Its screen output is
/// captured, line-buffered through `stdbuf -oL` where coreutils has it: an error that
/// ends in MPI_Abort (`ERROR on proc 0: ...`) never reaches the fully buffered log, only
/// the screen.
pub const ARGS: [&str; 6] = ["-in", DECK_FILE, "-log", LOG_FILE, "-echo", "none"];
/// The Debian package that provides the binary.
pub const DEBIAN_PACKAGE: &str = "liggghts";

/// Distinct bond rest lengths r0 = R_i + R_j (m) of the bonds, in order of first
/// appearance; bond type t (1-based) has r0 = `types[t - 1]`.
pub fn bond_types(case: &Case, bonds: &[(usize, usize)]) -> Vec<Real> {
    let mut types: Vec<Real> = Vec::new();
    for &(i, j) in bonds {
        let r0 = case.particles[i].radius_m + case.particles[j].radius_m;
        if !types.contains(&r0) {
            types.push(r0);
        }
    }
    types
}

/// The simulation box: the bounding box of the particles over every prescribed position
/// (start, end of linear motion, orbit circle) plus 50 R_max on each side; z is
/// [-2 R_max, 2 R_max] (periodic, 2D: no images in z).
pub fn box_bounds(case: &Case) -> ([Real; 2], [Real; 2], [Real; 2]) {
    let r_max = case.particles.iter().map(|p| p.radius_m).fold(0.0, Real::max);
    let (mut lo, mut hi) = ([Real::INFINITY; 2], [Real::NEG_INFINITY; 2]);
    let mut add = |x: Real, y: Real, r: Real| {
        lo[0] = lo[0].min(x - r);
        lo[1] = lo[1].min(y - r);
        hi[0] = hi[0].max(x + r);
        hi[1] = hi[1].max(y + r);
    };
    let t_end = case.dt() * case.steps as Real;
    for (k, p) in case.particles.iter().enumerate() {
        let [x, y] = p.position_m;
        add(x, y, p.radius_m);
        if p.driven {
            if let Some(o) = &p.orbit {
                let (r, _) = case.orbit_radius_phase(k);
                add(o.center_m[0], o.center_m[1], r + p.radius_m);
            } else {
                add(x + p.velocity_m_per_s[0] * t_end, y + p.velocity_m_per_s[1] * t_end, p.radius_m);
            }
        }
    }
    let m = 50.0 * r_max;
    ([lo[0] - m, hi[0] + m], [lo[1] - m, hi[1] + m], [-2.0 * r_max, 2.0 * r_max])
}

/// The box lines of a LIGGGHTS data file and the heading of its Atoms section.
pub fn box_and_atoms_heading(
    s: &mut String,
    (bx, by, bz): ([Real; 2], [Real; 2], [Real; 2]),
    num: &impl Fn(Real) -> String,
) {
    let _ = writeln!(
        s,
        "\n{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi",
        num(bx[0]),
        num(bx[1]),
        num(by[0]),
        num(by[1]),
        num(bz[0]),
        num(bz[1])
    );
    let _ = writeln!(s, "\nAtoms\n");
}

/// The LIGGGHTS data file of a case: atoms (diameter, density, position), velocities
/// and, for bonded cases, the bonds that bdem formed.
pub fn data_file(case: &Case, bonds: &[(usize, usize)]) -> String {
    if case.sample.is_some() {
        return sample_data_file(case);
    }
    let (bx, by, bz) = box_bounds(case);
    let types = bond_types(case, bonds);
    let mut s = String::new();
    let _ = writeln!(s, "LIGGGHTS data file written by bdem validate for case {}\n", case.name);
    let _ = writeln!(s, "{} atoms", case.particles.len());
    let _ = writeln!(s, "1 atom types");
    if case.law.bonded {
        let _ = writeln!(s, "{} bonds", bonds.len());
        let _ = writeln!(s, "{} bond types", types.len().max(1));
    }
    box_and_atoms_heading(&mut s, (bx, by, bz), &num);
    let rho = num(case.density_kg_per_m3);
    for (k, p) in case.particles.iter().enumerate() {
        let (d, x, y) = (num(2.0 * p.radius_m), num(p.position_m[0]), num(p.position_m[1]));
        if case.law.bonded {
            // hybrid granular molecular: id type x y z diameter density molecule
            let _ = writeln!(s, "{} 1 {x} {y} 0 {d} {rho} 1", k + 1);
        } else {
            // granular: id type diameter density x y z
            let _ = writeln!(s, "{} 1 {d} {rho} {x} {y} 0", k + 1);
        }
    }
    let _ = writeln!(s, "\nVelocities\n");
    for (k, p) in case.particles.iter().enumerate() {
        let _ = writeln!(s, "{} {} {} 0 0 0 0", k + 1, num(p.velocity_m_per_s[0]), num(p.velocity_m_per_s[1]));
    }
    if case.law.bonded && !bonds.is_empty() {
        let _ = writeln!(s, "\nBonds\n");
        for (b, &(i, j)) in bonds.iter().enumerate() {
            let r0 = case.particles[i].radius_m + case.particles[j].radius_m;
            let t = types.iter().position(|&v| v == r0).expect("listed") + 1;
            let _ = writeln!(s, "{} {t} {} {}", b + 1, i + 1, j + 1);
        }
    }
    s
}

/// The first lines of every generated LIGGGHTS deck: where it comes from and the first
/// line of the case's description as comments, then the setup both deck kinds share (SI
/// units, `atom_style`, a 2D box fixed in x and y and periodic in z, no Newton pairs,
/// ghost velocities, the data file, each atom's mass set to bdem's 4/3 pi R^3 rho, and
/// the neighbour skin [`SKIN_M`] binned).
pub(crate) fn deck_header(case: &Case, atom_style: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Generated by `bdem validate liggghts` from validation/cases/liggghts/{}.toml; do not edit.",
        case.name
    );
    for line in case.description.lines().filter(|l| !l.trim().is_empty()).take(1) {
        let _ = writeln!(s, "# {}", line.trim());
    }
    let _ = writeln!(s, "units si");
    let _ = writeln!(s, "atom_style {atom_style}");
    let _ = writeln!(s, "atom_modify map array");
    let _ = writeln!(s, "dimension 2");
    let _ = writeln!(s, "boundary f f p");
    let _ = writeln!(s, "newton off");
    let _ = writeln!(s, "communicate single vel yes");
    let _ = writeln!(s, "read_data {DATA_FILE}");
    let _ = writeln!(s, "# 3D sphere masses 4/3 pi R^3 rho, exactly bdem's");
    for (k, m) in case.masses().iter().enumerate() {
        let _ = writeln!(s, "set atom {} mass {}", k + 1, num(*m));
    }
    let _ = writeln!(s, "neighbor {} bin", num(SKIN_M));
    s
}

/// The LIGGGHTS input deck of a case (see the module documentation for each block).
pub fn deck(case: &Case, bonds: &[(usize, usize)]) -> String {
    if case.sample.is_some() {
        return sample_deck(case);
    }
    let l = &case.law;
    let dt = case.dt();
    let mut s = deck_header(case, if l.bonded { "hybrid granular molecular" } else { "granular" });
    let _ = writeln!(s, "neigh_modify delay 0{}", if l.bonded { " exclude molecule all" } else { "" });
    let _ = writeln!(s, "fix m1 all property/global kn peratomtypepair 1 {}", num(l.k_n_n_per_m));
    let _ = writeln!(s, "fix m2 all property/global kt peratomtypepair 1 {}", num(l.k_t_n_per_m));
    let _ = writeln!(s, "fix m3 all property/global gamman peratomtypepair 1 0");
    let _ = writeln!(s, "fix m4 all property/global gammat peratomtypepair 1 0");
    let _ = writeln!(s, "fix m5 all property/global coefficientFriction peratomtypepair 1 {}", num(l.mu));
    let _ = writeln!(s, "pair_style gran model hooke/stiffness tangential history tangential_damping off");
    let _ = writeln!(s, "pair_coeff * *");
    if l.bonded {
        let _ = writeln!(s, "# harmonic E = K (r - r0)^2: K = k_n / 2, r0 = R_i + R_j");
        let _ = writeln!(s, "bond_style harmonic");
        let types = bond_types(case, bonds);
        if types.is_empty() {
            let _ = writeln!(s, "bond_coeff 1 {} 1", num(0.5 * l.k_n_n_per_m));
        }
        for (t, r0) in types.iter().enumerate() {
            let _ = writeln!(s, "bond_coeff {} {} {}", t + 1, num(0.5 * l.k_n_n_per_m), num(*r0));
        }
    }
    let _ = writeln!(s, "timestep {}", num(dt));
    let _ = writeln!(s, "fix e2d all enforce2d");
    let free: Vec<String> = case.free_particles().iter().map(|k| (k + 1).to_string()).collect();
    if !free.is_empty() {
        let _ = writeln!(s, "group free id {}", free.join(" "));
        let _ = writeln!(s, "fix integ free nve");
    }
    for (k, p) in case.particles.iter().enumerate() {
        if !p.driven {
            continue;
        }
        let id = k + 1;
        if let Some(o) = &p.orbit {
            let (r, phi0) = case.orbit_radius_phase(k);
            // Every number in parentheses: the variable parser then never sees `--`.
            let pn = |v: Real| format!("({})", num(v));
            let (cx, cy, th) = (pn(o.center_m[0]), pn(o.center_m[1]), pn(o.rad_per_step));
            let (x0, y0, r, phi0) = (pn(p.position_m[0]), pn(p.position_m[1]), pn(r), pn(phi0));
            let _ = writeln!(
                s,
                "# atom {id} (case particle {k}): circle c + r (cos(phi0 + theta step), sin(...)), chord velocity"
            );
            let _ = writeln!(s, "group d{id} id {id}");
            let _ = writeln!(s, "variable dx{id} equal ({cx}+{r}*cos({phi0}+{th}*step))-{x0}");
            let _ = writeln!(s, "variable dy{id} equal ({cy}+{r}*sin({phi0}+{th}*step))-{y0}");
            let dtn = pn(dt);
            let _ =
                writeln!(s, "variable vx{id} equal ({r}*cos({phi0}+{th}*step)-{r}*cos({phi0}+{th}*(step-1)))/{dtn}");
            let _ =
                writeln!(s, "variable vy{id} equal ({r}*sin({phi0}+{th}*step)-{r}*sin({phi0}+{th}*(step-1)))/{dtn}");
            let _ = writeln!(s, "fix mv{id} d{id} move variable v_dx{id} v_dy{id} NULL v_vx{id} v_vy{id} NULL");
        } else if p.velocity_m_per_s != [0.0, 0.0] {
            let _ = writeln!(s, "group d{id} id {id}");
            let _ = writeln!(
                s,
                "fix mv{id} d{id} move linear {} {} NULL",
                num(p.velocity_m_per_s[0]),
                num(p.velocity_m_per_s[1])
            );
        } else {
            let _ = writeln!(s, "# atom {id} (case particle {k}): fixed (in no integrator)");
        }
    }
    let _ = writeln!(s, "dump d all custom {} {DUMP_FILE} id x y vx vy fx fy", case.output_every);
    let _ = writeln!(s, "dump_modify d sort id format \"%d %.17g %.17g %.17g %.17g %.17g %.17g\"");
    let _ = writeln!(s, "thermo {}", case.steps);
    let _ = writeln!(s, "run {}", case.steps);
    s
}

/// Parses a LIGGGHTS `dump custom` (frames of `ITEM: TIMESTEP`, `ITEM: NUMBER OF
/// ATOMS`, `ITEM: BOX BOUNDS`, `ITEM: ATOMS id x y vx vy fx fy`) into frames indexed by
/// particle (id - 1). Columns are found by name; every atom 1..=n must appear once.
pub fn parse_dump(text: &str, n: usize) -> Result<Trajectory, PeerParseError> {
    let mut frames = Vec::new();
    let mut lines = text.lines().enumerate().peekable();
    while let Some((ln, line)) = lines.next() {
        if line.trim().is_empty() {
            continue;
        }
        if line.trim() != "ITEM: TIMESTEP" {
            return Err(PeerParseError::NoTimestep { line: ln + 1, text: line.to_string() });
        }
        let mut next = |expected: &'static str| {
            lines.next().map(|(k, l)| (k, l.to_string())).ok_or(PeerParseError::DumpEnds { expected })
        };
        let (k, t) = next("the step")?;
        let step: u64 = t.trim().parse().map_err(|_| PeerParseError::BadStep { line: k + 1, text: t.clone() })?;
        let (k, h) = next("ITEM: NUMBER OF ATOMS")?;
        if h.trim() != "ITEM: NUMBER OF ATOMS" {
            return Err(PeerParseError::NoItem { line: k + 1, item: "ITEM: NUMBER OF ATOMS" });
        }
        let (k, c) = next("the atom count")?;
        let count: usize =
            c.trim().parse().map_err(|_| PeerParseError::BadAtomCount { line: k + 1, text: c.clone() })?;
        if count != n {
            return Err(PeerParseError::AtomCount { line: k + 1, found: count, expected: n });
        }
        let (k, b) = next("ITEM: BOX BOUNDS")?;
        if !b.starts_with("ITEM: BOX BOUNDS") {
            return Err(PeerParseError::NoItem { line: k + 1, item: "ITEM: BOX BOUNDS" });
        }
        for _ in 0..3 {
            next("box bounds")?;
        }
        let (k, a) = next("ITEM: ATOMS")?;
        let cols: Vec<&str> = a
            .strip_prefix("ITEM: ATOMS")
            .ok_or(PeerParseError::NoItem { line: k + 1, item: "ITEM: ATOMS" })?
            .split_whitespace()
            .collect();
        let col = |name: &'static str| cols.iter().position(|c| *c == name).ok_or(PeerParseError::NoColumn { name });
        let ci = [col("id")?, col("x")?, col("y")?, col("vx")?, col("vy")?, col("fx")?, col("fy")?];
        let mut f = Frame {
            step,
            pos: vec![Vec2::ZERO; n],
            vel: vec![Vec2::ZERO; n],
            force: vec![Vec2::ZERO; n],
            series: Vec::new(),
        };
        let mut seen = vec![false; n];
        for _ in 0..count {
            let (k, row) = next("an atom row")?;
            let v: Vec<&str> = row.split_whitespace().collect();
            let get = |c: usize| -> Result<Real, PeerParseError> {
                v.get(c)
                    .ok_or(PeerParseError::ShortRow { line: k + 1 })?
                    .parse::<Real>()
                    .map_err(|_| PeerParseError::BadRow { line: k + 1, text: row.clone() })
            };
            let id = get(ci[0])? as usize;
            if id == 0 || id > n || seen[id - 1] {
                return Err(PeerParseError::AtomId { line: k + 1, id });
            }
            seen[id - 1] = true;
            let a = id - 1;
            f.pos[a] = Vec2::new(get(ci[1])?, get(ci[2])?);
            f.vel[a] = Vec2::new(get(ci[3])?, get(ci[4])?);
            f.force[a] = Vec2::new(get(ci[5])?, get(ci[6])?);
        }
        frames.push(f);
    }
    Ok(Trajectory { frames, stopped: None })
}

/// The frames of a case from LIGGGHTS' dump and, for a sample case, its log (the
/// thermo series, [`parse_sample_outputs`]).
pub fn parse_outputs(case: &Case, dump: &str, log: &str) -> Result<Trajectory, PeerParseError> {
    let atoms = parse_dump(dump, case.particles.len());
    if case.sample.is_some() {
        // A diverging run may stop before its last dump: keep what the log has.
        let atoms = atoms.unwrap_or_default();
        parse_sample_outputs(log, &atoms)
    } else {
        atoms
    }
}

/// LIGGGHTS' `neigh_modify contact_distance_factor` of the sample decks.
///
/// With the default 1, LIGGGHTS' `pair gran` calls the contact model's `surfacesClose`
/// (which zeroes the tangential spring of `tangential history`) only for pairs with
/// (R_i + R_j)^2 <= r^2 < (f (R_i + R_j))^2, an empty band: a contact that opens keeps its
/// spring (and its contact flag, so `fix contact/history` carries it over neighbour-list
/// builds), and if it closes again it resumes from that spring plus v_t tau
/// (`pair_gran_base.h` L356-420, `tangential_model_history.h` `surfacesClose`). bdem
/// clears the spring when a contact opens (docs/model.md §3). With f > 1 the spring is zeroed
/// at the first step the pair is open, as in bdem, provided that step's gap is inside the
/// band: gap <= |v_rel| tau < (f - 1)(R_i + R_j). f = 1.01 gives a band of 0.2 um for the
/// smallest pair of 10 um particles, which a gap opening in one step (tau ~ 1e-9 s) reaches
/// only at |v_rel| > 200 m/s (the walls move at 0.2 m/s). Nothing else depends on f here:
/// the contact test is r^2 < (R_i + R_j)^2 whatever f, and the neighbour cut-off grows by
/// (f - 1)(R_i + R_j) (the skin is unchanged).
pub const CONTACT_DISTANCE_FACTOR: Real = 1.01;

/// LIGGGHTS atom type of a group: 1 sample, 2 fixed walls, 3 the moving top row.
pub fn atom_type(g: Group) -> u32 {
    match g {
        Group::Material => 1,
        Group::Top => 3,
        _ => 2,
    }
}

/// `id a:b` ranges (1-based) of the particles of a group (they are contiguous).
fn id_range(case: &Case, g: Group) -> String {
    let ids: Vec<usize> = (0..case.groups.len()).filter(|&k| case.groups[k] == g).map(|k| k + 1).collect();
    format!("{}:{}", ids[0], ids[ids.len() - 1])
}

/// The LIGGGHTS data file of a sample case ([`crate::validate::sample`]) (3 atom types, positions, radii, velocities).
pub fn sample_data_file(case: &Case) -> String {
    let (bx, by, bz) = box_bounds(case);
    let mut s = String::new();
    let _ = writeln!(s, "LIGGGHTS data file written by bdem validate for case {}\n", case.name);
    let _ = writeln!(s, "{} atoms", case.particles.len());
    let _ = writeln!(s, "3 atom types");
    box_and_atoms_heading(&mut s, (bx, by, bz), &num);
    let rho = num(case.density_kg_per_m3);
    for (k, p) in case.particles.iter().enumerate() {
        let (d, x, y) = (num(2.0 * p.radius_m), num(p.position_m[0]), num(p.position_m[1]));
        // granular: id type diameter density x y z
        let _ = writeln!(s, "{} {} {d} {rho} {x} {y} 0", k + 1, atom_type(case.groups[k]));
    }
    let _ = writeln!(s, "\nVelocities\n");
    for (k, p) in case.particles.iter().enumerate() {
        let _ = writeln!(s, "{} {} {} 0 0 0 0", k + 1, num(p.velocity_m_per_s[0]), num(p.velocity_m_per_s[1]));
    }
    s
}

/// The LIGGGHTS deck of a sample case.
pub fn sample_deck(case: &Case) -> String {
    let def = case.sample.as_ref().expect("a sample case");
    let l = &case.law;
    let mut s = deck_header(case, "granular");
    let _ = writeln!(s, "# type 1 sample, 2 fixed walls, 3 top row; no wall-wall pairs (bdem lists none)");
    let _ = writeln!(
        s,
        "# contact_distance_factor > 1: a pair that opens has its tangential spring zeroed (surfacesClose), as bdem does"
    );
    let _ = writeln!(
        s,
        "neigh_modify delay 0 contact_distance_factor {} exclude type 2 2 exclude type 2 3 exclude type 3 3",
        num(CONTACT_DISTANCE_FACTOR)
    );
    let nine = |v: Real| vec![num(v); 9].join(" ");
    let _ = writeln!(s, "fix m1 all property/global kn peratomtypepair 3 {}", nine(l.k_n_n_per_m));
    let _ = writeln!(s, "fix m2 all property/global kt peratomtypepair 3 {}", nine(l.k_t_n_per_m));
    let _ = writeln!(s, "fix m3 all property/global gamman peratomtypepair 3 {}", nine(0.0));
    let _ = writeln!(s, "fix m4 all property/global gammat peratomtypepair 3 {}", nine(0.0));
    let _ = writeln!(s, "fix m5 all property/global coefficientFriction peratomtypepair 3 {}", nine(l.mu));
    let _ = writeln!(s, "pair_style gran model hooke/stiffness tangential history tangential_damping off");
    let _ = writeln!(s, "pair_coeff * *");
    let _ = writeln!(s, "timestep {}", num(case.dt()));
    let _ = writeln!(s, "fix e2d all enforce2d");
    let _ = writeln!(s, "group free type 1");
    for (g, name) in ROWS {
        let _ = writeln!(s, "group {name} id {}", id_range(case, g));
    }
    let _ = writeln!(s, "# gravity then viscous: f = f_contact + m g - c v(n+1/2), bdem's order");
    let _ = writeln!(s, "fix grav free gravity {} vector 0 -1 0", num(def.gravity_m_per_s2));
    if def.damping_c_kg_per_s > 0.0 {
        let _ = writeln!(s, "fix visc free viscous {}", num(def.damping_c_kg_per_s));
    }
    let _ = writeln!(s, "fix integ free nve");
    let _ = writeln!(s, "fix mvtop top move linear 0 {} NULL", num(-def.wall_speed_m_per_s));
    let mut cols = vec!["step".to_string()];
    for (_, name) in ROWS {
        let _ = writeln!(s, "compute f{name} {name} reduce sum fx fy");
        cols.push(format!("c_f{name}[1] c_f{name}[2]"));
    }
    let _ = writeln!(s, "compute sa all stress/atom virial");
    let _ = writeln!(s, "compute vir all reduce sum c_sa[1] c_sa[2] c_sa[4]");
    let _ = writeln!(s, "compute ke free ke");
    let _ = writeln!(s, "compute com free com");
    let n = case.output_every;
    let _ = writeln!(s, "# mean of the top row's F_y over the steps of each record interval (n - {n}, n]");
    let _ = writeln!(s, "fix avtop all ave/time 1 {n} {n} c_ftop[2]");
    cols.push("c_vir[1] c_vir[2] c_vir[3] c_ke c_com[2] f_avtop".into());
    let _ = writeln!(s, "thermo_style custom {}", cols.join(" "));
    let _ = writeln!(s, "thermo_modify norm no format float %.17g");
    let _ = writeln!(s, "thermo {}", case.output_every);
    let _ = writeln!(s, "dump d all custom {} {DUMP_FILE} id x y vx vy fx fy", case.steps);
    let _ = writeln!(s, "dump_modify d sort id format \"%d %.17g %.17g %.17g %.17g %.17g %.17g\"");
    let _ = writeln!(s, "run {}", case.steps);
    s
}

/// Parses the thermo block of a LIGGGHTS log (header `Step c_ftop[1] ...`, rows until
/// `Loop time`) into frames with [`Frame::series`], and puts the dump's atoms into the
/// frames of the same step.
pub fn parse_sample_outputs(log: &str, dump: &Trajectory) -> Result<Trajectory, PeerParseError> {
    let mut frames: Vec<Frame> = Vec::new();
    let mut in_block = false;
    for (ln, line) in log.lines().enumerate() {
        let t = line.trim();
        if t.starts_with("Step ") && t.contains("ftop[") {
            in_block = true;
            continue;
        }
        if !in_block {
            continue;
        }
        if t.starts_with("Loop time") || t.is_empty() || t.starts_with("ERROR") || t.starts_with("WARNING") {
            if t.starts_with("Loop time") || t.starts_with("ERROR") {
                break;
            }
            continue;
        }
        let v: Vec<&str> = t.split_whitespace().collect();
        if v.len() != SERIES.len() + 1 {
            return Err(PeerParseError::LogColumns {
                line: ln + 1,
                found: v.len(),
                expected: SERIES.len() + 1,
                text: t.to_string(),
            });
        }
        let step: u64 =
            v[0].parse().map_err(|_| PeerParseError::LogBadStep { line: ln + 1, text: v[0].to_string() })?;
        let mut vals = Vec::with_capacity(SERIES.len());
        for x in &v[1..] {
            // LIGGGHTS prints an overflowed value as nan/inf.
            vals.push(
                x.parse::<Real>().map_err(|_| PeerParseError::LogBadNumber { line: ln + 1, text: x.to_string() })?,
            );
        }
        frames.push(Frame { step, pos: vec![], vel: vec![], force: vec![], series: vals });
    }
    if frames.is_empty() {
        return Err(PeerParseError::NoThermoRows);
    }
    for d in &dump.frames {
        if let Some(f) = frames.iter_mut().find(|f| f.step == d.step) {
            f.pos = d.pos.clone();
            f.vel = d.vel.clone();
            f.force = d.force.clone();
        }
    }
    Ok(Trajectory { frames, stopped: None })
}

/// The LIGGGHTS peer ([`Peer`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Liggghts;

/// Name of the peer in tables and file names.
pub const LIGGGHTS: &str = "LIGGGHTS";
/// Where the LIGGGHTS cases live, relative to the repository root.
pub const CASES_DIR: &str = "validation/cases/liggghts";
/// Where the LIGGGHTS reference outputs live, relative to the repository root.
pub const REFERENCES_DIR: &str = "reference_inputs/liggghts";
/// The files stored per case in a reference folder.
pub const REFERENCE_FILES: [&str; 4] = [DECK_FILE, DATA_FILE, DUMP_FILE, LOG_FILE];

impl Peer for Liggghts {
    fn name(&self) -> &'static str {
        LIGGGHTS
    }

    fn subcommand(&self) -> &'static str {
        "liggghts"
    }

    fn cases_dir(&self) -> &'static str {
        CASES_DIR
    }

    fn references_dir(&self) -> &'static str {
        REFERENCES_DIR
    }

    fn reference_files(&self) -> &'static [&'static str] {
        &REFERENCE_FILES
    }

    fn provenance(&self) -> ProvenanceText<'static> {
        ProvenanceText {
            peer: "LIGGGHTS",
            subcommand: "liggghts",
            files: &REFERENCE_FILES,
            contents: format!(
                "Each folder holds, for one case of `validation/cases/liggghts/`, the input deck and data file generated by\n\
                 bdem (`{DECK_FILE}`, `{DATA_FILE}`) and LIGGGHTS' outputs (`{DUMP_FILE}`, `{LOG_FILE}`)."
            ),
            test: "tests/liggghts_reference.rs",
            debian_package: DEBIAN_PACKAGE,
            command: format!(
                "`liggghts {}` (under `stdbuf -oL -eL` where coreutils has it, so that an ERROR before an MPI abort \
                 reaches the captured screen output)",
                ARGS.join(" ")
            ),
            compared: "the deck and data file are",
        }
    }

    fn package_version(&self) -> Option<String> {
        debian_package_version(DEBIAN_PACKAGE)
    }

    /// `explicit`, else env `BDEM_LIGGGHTS`, else `liggghts` on PATH.
    fn find(&self, explicit: Option<&Path>) -> Result<PathBuf, ValidateError> {
        find_peer(
            explicit,
            "BDEM_LIGGGHTS",
            "liggghts",
            "LIGGGHTS",
            "install it with `apt-get install liggghts` (Debian/Ubuntu, LIGGGHTS-PUBLIC 3.8.0), \
             or give its path with --liggghts PATH or env BDEM_LIGGGHTS",
        )
    }

    /// The version banner, the first line LIGGGHTS prints, e.g.
    /// `LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled ... )`, from `liggghts -log none
    /// -h` (which writes no log file).
    fn version(&self, binary: &Path) -> Result<String, ValidateError> {
        let o = Command::new(binary)
            .args(["-log", "none", "-h"])
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| ValidateError::Io(IoError::at(binary, e)))?;
        let text = String::from_utf8_lossy(&o.stdout);
        text.lines().find(|l| l.starts_with("LIGGGHTS")).map(|l| l.trim().to_string()).ok_or_else(|| {
            ValidateError::PeerFailed {
                case: "-".into(),
                message: format!("`{} -h` printed no LIGGGHTS banner", binary.display()),
            }
        })
    }

    /// The deck and the data file, with bdem's bond list.
    fn inputs(&self, case: &Case, bdem: &BdemSide) -> Vec<(&'static str, String)> {
        vec![(DECK_FILE, deck(case, &bdem.run.bonds)), (DATA_FILE, data_file(case, &bdem.run.bonds))]
    }

    /// Runs LIGGGHTS in `dir` and parses its dump (and log). A run that fails is an error
    /// unless the case expects its energy to diverge (then the frames it wrote are
    /// returned, `stopped` saying why).
    fn run(&self, binary: &Path, case: &Case, dir: &Path) -> Result<(PeerOutput, f64), ValidateError> {
        let io = |p: &Path, e: std::io::Error| ValidateError::Io(IoError::at(p, e));
        for f in [DUMP_FILE, LOG_FILE] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        let t0 = std::time::Instant::now();
        let stdbuf = find_on_path(Path::new("stdbuf"));
        let mut cmd = match &stdbuf {
            Some(sb) => {
                let mut c = Command::new(sb);
                c.arg("-oL").arg("-eL").arg(binary);
                c
            }
            None => Command::new(binary),
        };
        let out =
            cmd.args(ARGS).current_dir(dir).stdin(std::process::Stdio::null()).output().map_err(|e| io(binary, e))?;
        let seconds = t0.elapsed().as_secs_f64();
        let log = std::fs::read_to_string(dir.join(LOG_FILE)).unwrap_or_default();
        let dump = std::fs::read_to_string(dir.join(DUMP_FILE)).unwrap_or_default();
        let (stdout, stderr) =
            (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned());
        let mut errors: Vec<&str> =
            log.lines().chain(stdout.lines()).chain(stderr.lines()).filter(|l| l.contains("ERROR")).collect();
        errors.dedup();
        let diverging = case.stability.as_ref().is_some_and(|s| s.expect == Expect::Diverges);
        let failed = !out.status.success() || !errors.is_empty();
        if failed && !diverging {
            return Err(ValidateError::PeerFailed {
                case: case.name.clone(),
                message: format!("liggghts exited with {} in {}: {}", out.status, dir.display(), errors.join(" | ")),
            });
        }
        let mut trajectory = parse_outputs(case, &dump, &log).map_err(|error| ValidateError::PeerOutput {
            path: dir.join(if case.sample.is_some() { LOG_FILE } else { DUMP_FILE }).display().to_string(),
            error,
        })?;
        if failed {
            trajectory.stopped = Some(format!("LIGGGHTS stopped: {}", errors.join(" | ")));
        }
        Ok((PeerOutput { trajectory, breaks: Vec::new() }, seconds))
    }

    /// The stored dump and log; an ERROR line of the log is where LIGGGHTS stopped.
    fn parse_stored(&self, case: &Case, dir: &Path) -> Result<PeerOutput, ValidateError> {
        let dump_path = dir.join(DUMP_FILE);
        let dump = std::fs::read_to_string(&dump_path).map_err(|e| io_err(&dump_path, e))?;
        let log = std::fs::read_to_string(dir.join(LOG_FILE)).unwrap_or_default();
        let mut trajectory = parse_outputs(case, &dump, &log)
            .map_err(|error| ValidateError::PeerOutput { path: dump_path.display().to_string(), error })?;
        if let Some(l) = log.lines().find(|l| l.contains("ERROR")) {
            trajectory.stopped = Some(format!("LIGGGHTS stopped: {l}"));
        }
        Ok(PeerOutput { trajectory, breaks: Vec::new() })
    }

    /// Cases of particles: [`compare_case`]; granular samples:
    /// [`crate::validate::sample::compare_sample`].
    fn compare(&self, case: &Case, bdem: &BdemSide, peer: &PeerOutput) -> CaseComparison {
        match case.kind() {
            CaseKind::Sample => crate::validate::sample::compare_sample(case, &bdem.run, &peer.trajectory, LIGGGHTS),
            _ => compare_case(case, &bdem.run, &peer.trajectory, LIGGGHTS, bdem.other.as_ref()),
        }
    }
}

#[cfg(test)]
mod tests;
