//! YADE as a peer: a Python script written from a case by our own code (nothing is copied
//! from YADE's examples or sources), run with `yade -j1 -n -x script.py` in a work folder,
//! and the parser of the output file it writes at full precision (Python `repr`).
//!
//! How the script makes YADE 2023.02a (Debian `yade`) compute bdem's bonded law
//! (measured; validation/README.md, "How YADE computes bdem's law"):
//!
//! * One `CohFrictMat` per particle with `young = k_n / R` and `poisson = k_t / k_n`:
//!   `Ip2_CohFrictMat_CohFrictMat_CohFrictPhys` then gives every contact kn = k_n and
//!   ks = k_t (harmonic means of E R and E R nu). `frictionAngle = atan(mu)`. YADE has
//!   one kn in compression and tension, so bdem's k_a = k_r = k_n.
//! * `Ig2_Sphere_Sphere_ScGeom6D(avoidGranularRatcheting=False)` (the default scales the
//!   relative velocity by (R1+R2)/|r1-r2|) and `Law2_ScGeom6D_CohFrictPhys_CohesionMoment`:
//!   f_n = kn (penetrationDepth - unp) with unp = 0, so the rest length is the touching
//!   distance, as in bdem.
//! * Bonds: one evaluation with `newton.dead = True`, `setCohesionNow = True` and
//!   detection factors 1 + 1.01 d_crit / (2 R_min) creates the interactions; then, per
//!   interaction, the pairs of bdem's bond list get `normalAdhesion = k_n d_crit`,
//!   `shearAdhesion = k_t d_crit`, `fragile`, `cohesionDisablesFriction = True` (the
//!   bond carries no friction while intact); the others `cohesionBroken`, adhesions 0.
//!   `O.forces.f(0, sync=True)` after that step: without it the forces of the bonding
//!   step are added to the next one (ForceResetter zeroes only the synced array).
//! * Breaking: YADE breaks in tension when -f_n > k_n d_crit and in shear when
//!   |f_s| > k_t d_crit (strict), bdem at delta <= -d_crit and |xi| >= d_crit
//!   (non-strict). The cases put the crossing in the middle of a step, so both give the
//!   same step (`break_step`). After a shear break both slide at mu f_n in the same step.
//! * 2D: `blockedDOFs = 'zXYZ'` for free particles (no rotation, angVel = 0); driven
//!   particles are `fixed` (`'xyzXYZ'`) with `state.vel`: NewtonIntegrator moves them as
//!   pos += dt vel, exactly bdem's prescribed drift. Masses are set to bdem's 4/3 pi R^3 rho.
//! * `NewtonIntegrator(damping=0)` (its default 0.2 is Cundall's non-viscous damping).
//!   Viscous damping: `LinearDragEngine` with nu = c_per_radius / (6 pi) (F = -6 pi nu R v)
//!   for bdem's `radius-proportional`, a `PyRunner` adding -c v for `constant`. Both use
//!   `state.vel` = v^{n-1/2} at force time, bdem's level (it damps with v^{n+1/2} of the
//!   previous step's half kick, the same number).
//! * Integration: YADE's leapfrog v_{n+1/2} = v_{n-1/2} + dt F(x_n, v_{n-1/2}) / m,
//!   x_{n+1} = x_n + dt v_{n+1/2}, is bdem's velocity Verlet step for step. Its shear
//!   increment at the step that evaluates x_n is vel dt = x_n - x_{n-1}; if the first live
//!   step evaluated x_0 it would add a spurious x_0 - x_{-1} that bdem (xi = 0 at step 0)
//!   does not have. So the bonding evaluation runs at x_0 with every velocity 0 (it gives
//!   F_0, bdem's frame 0, with zero shear), and the script then does the first half step
//!   itself, v_{1/2} = v_0 + dt/2 (F_0 - c v_0)/m, x_1 = x_0 + dt v_{1/2} (the usual
//!   leapfrog start v_{-1/2} = v_0 - a_0 dt/2 advanced by one step); every later step is
//!   YADE's. The full-step velocity written for step n is (v_{n-1/2} + v_{n+1/2}) / 2,
//!   bdem's v^n.
//! * Rotation of the shear force: YADE turns it by F -= F x (n_old x n_new), a first-order
//!   rotation that grows |F| by a factor sqrt(1 + sin^2 theta) <= 1 + theta^2/2 per step
//!   (theta the turn of the normal in the step); bdem's keep-norm rule keeps the norm, so
//!   while the spring sticks |f_t| of YADE exceeds bdem's by at most sum theta_k^2 / 2.
//!   The report prints that bound for every case with k_t > 0 and asserts it is below the
//!   tolerance of the force checks.
//! * Output: for every output step, one line per particle `step id x y vx vy fx fy` with
//!   `repr` (round-trip exact), the force being the sum of the interaction forces
//!   (normalForce + shearForce) on the body, i.e. the contact and bond force without the
//!   damping, as bdem's `contact_force`; one line `break step i j mode` per broken bond.

use super::{debian_package_version, find_peer, Peer, PeerOutput, PeerParseError};
use crate::io_error::IoError;
use crate::physics::damping::DampingModel;
use crate::physics::law::BreakMode;
use crate::physics::law::ContactParams;
use crate::physics::math::{Real, Vec2};
use crate::physics::particles::Group;
use crate::validate::bdem::BdemSide;
use crate::validate::case::{Case, CaseCheckError, CaseError, CaseKind, PeerName};
use crate::validate::compare::CaseComparison;
use crate::validate::engine::BreakEvent;
use crate::validate::error::{io_err, ValidateError};
use crate::validate::pair::compare_yade_case;
use crate::validate::references::ProvenanceText;
use crate::validate::result::CaseResult;
use crate::validate::setup::BondedState;
use crate::validate::trajectory::{num, Frame, Trajectory};
use crate::validate::yade_sample;
use crate::validate::yade_sample::{case_laws, group_code, state_of, stop_ratio, SERIES};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Where the YADE cases live, relative to the repository root.
pub const CASES_DIR: &str = "validation/cases/yade";
/// Where the YADE reference outputs live, relative to the repository root.
pub const REFERENCES_DIR: &str = "reference_inputs/yade";
/// File name of the generated script.
pub const SCRIPT_FILE: &str = "script.py";
/// File name of the output the script writes.
pub const OUTPUT_FILE: &str = "yade_out.txt";
/// File name of YADE's captured screen output.
pub const LOG_FILE: &str = "log.yade";
/// The files stored per case in a reference folder.
pub const REFERENCE_FILES: [&str; 3] = [SCRIPT_FILE, OUTPUT_FILE, LOG_FILE];
/// The arguments bdem gives the binary (in the work folder): one thread, no GUI, exit
/// after the script.
pub const ARGS: [&str; 4] = ["-j1", "-n", "-x", SCRIPT_FILE];
/// The Debian package that provides the binary.
pub const DEBIAN_PACKAGE: &str = "yade";
/// Name of the peer in tables and file names.
pub const YADE: &str = "YADE";

/// c_i (kg/s) of every particle in bdem (0 for driven ones and without damping).
fn damping_coefficients(case: &Case) -> Vec<Real> {
    let masses = case.masses();
    let d = case.damping.as_ref().map(|d| d.damping());
    case.particles
        .iter()
        .zip(&masses)
        .map(|(p, &m)| match (&d, p.driven) {
            (Some(d), false) => d.coefficient(m, p.radius_m, case.law.k_n_n_per_m),
            _ => 0.0,
        })
        .collect()
}

/// The YADE script of a case (see the module documentation for each block); `bonds` is
/// bdem's bond list.
pub fn script(case: &Case, bonds: &[(usize, usize)]) -> String {
    let l = &case.law;
    let masses = case.masses();
    let cs = damping_coefficients(case);
    let r_min = case.particles.iter().map(|p| p.radius_m).fold(Real::INFINITY, Real::min);
    let mut s = String::new();
    let _ =
        writeln!(s, "# Generated by `bdem validate yade` from validation/cases/yade/{}.toml; do not edit.", case.name);
    for line in case.description.lines().filter(|l| !l.trim().is_empty()).take(1) {
        let _ = writeln!(s, "# {}", line.trim());
    }
    let _ = writeln!(s, "# Run: yade {}   (writes {OUTPUT_FILE})", ARGS.join(" "));
    let _ = writeln!(s, "import math");
    let _ = writeln!(s, "from yade import *");
    let _ = writeln!(s, "from yade import utils\n");
    let _ = writeln!(s, "DT = {}", num(case.dt()));
    let _ = writeln!(s, "STEPS = {}", case.steps);
    let _ = writeln!(s, "EVERY = {}", case.output_every);
    let _ = writeln!(s, "KN = {}", num(l.k_n_n_per_m));
    let _ = writeln!(s, "KT = {}", num(l.k_t_n_per_m));
    let _ = writeln!(s, "MU = {}", num(l.mu));
    let _ = writeln!(s, "DCRIT = {}", num(l.d_crit_m));
    let _ = writeln!(s, "RHO = {}", num(case.density_kg_per_m3));
    let _ = writeln!(s, "BONDED = {}", if l.bonded { "True" } else { "False" });
    let _ = writeln!(s, "# x (m), y (m), R (m), mass 4/3 pi R^3 rho (kg), vx, vy (m/s), driven, c_i (kg/s)");
    let _ = writeln!(s, "P = [");
    for (k, p) in case.particles.iter().enumerate() {
        let _ = writeln!(
            s,
            "    ({}, {}, {}, {}, {}, {}, {}, {}),",
            num(p.position_m[0]),
            num(p.position_m[1]),
            num(p.radius_m),
            num(masses[k]),
            num(p.velocity_m_per_s[0]),
            num(p.velocity_m_per_s[1]),
            if p.driven { "True" } else { "False" },
            num(cs[k])
        );
    }
    let _ = writeln!(s, "]");
    let list: Vec<String> = bonds.iter().map(|(i, j)| format!("({i}, {j})")).collect();
    let _ = writeln!(s, "# bdem's bond list (pairs with delta > -d_crit at step 0)");
    let _ = writeln!(s, "BONDS = [{}]", list.join(", "));
    let (drag, nu) = match case.damping.as_ref().map(|d| (d.model, d.c_per_radius_kg_per_s_m)) {
        Some((DampingModel::RadiusProportional, cr)) => ("linear-drag", cr / (6.0 * std::f64::consts::PI)),
        Some((DampingModel::Constant, _)) => ("pyrunner", 0.0),
        _ => ("none", 0.0),
    };
    let _ = writeln!(s, "DAMPING = '{drag}'");
    let _ = writeln!(s, "NU = {}  # LinearDragEngine: F = -6 pi nu R v, nu = c_per_radius / (6 pi)", num(nu));
    let _ =
        writeln!(s, "FDET = {}  # detection factor of the bonding step", num(1.0 + 1.01 * l.d_crit_m / (2.0 * r_min)));
    s.push_str(PAIR_SCRIPT_BODY);
    s
}

/// The case-independent part of the script.
/// The body of every pair script, after its data block (`yade_pair.py`).
const PAIR_SCRIPT_BODY: &str = include_str!("yade_pair.py");

/// Parses the output file of the script: `step id x y vx vy fx fy` rows, `break step i j
/// mode` rows and a final `end` (a file without it is an unfinished run).
pub fn parse_output(text: &str, n: usize) -> Result<PeerOutput, PeerParseError> {
    let mut out = PeerOutput::default();
    let mut ended = false;
    for (ln, line) in text.lines().enumerate() {
        let v: Vec<&str> = line.split_whitespace().collect();
        let bad = || PeerParseError::Unreadable { line: ln + 1, text: line.to_string() };
        match v.first().copied() {
            None => continue,
            Some("end") => {
                ended = true;
                continue;
            }
            Some("break") => {
                if v.len() != 5 {
                    return Err(bad());
                }
                let mode = match v[4] {
                    "tension" => BreakMode::Tension,
                    "shear" => BreakMode::Shear,
                    _ => return Err(bad()),
                };
                let int = |s: &str| s.parse::<usize>().map_err(|_| bad());
                out.breaks.push(BreakEvent { step: int(v[1])? as u64, i: int(v[2])?, j: int(v[3])?, mode });
                continue;
            }
            Some(_) => {}
        }
        if v.len() != 8 {
            return Err(bad());
        }
        let step: u64 = v[0].parse().map_err(|_| bad())?;
        let id: usize = v[1].parse().map_err(|_| bad())?;
        let x: Vec<Real> = v[2..].iter().map(|t| t.parse::<Real>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let frames = &mut out.trajectory.frames;
        if id == 0 {
            frames.push(Frame {
                step,
                pos: vec![Vec2::ZERO; n],
                vel: vec![Vec2::ZERO; n],
                force: vec![Vec2::ZERO; n],
                series: Vec::new(),
            });
        }
        let f = frames.last_mut().filter(|f| f.step == step && id < n).ok_or_else(bad)?;
        f.pos[id] = Vec2::new(x[0], x[1]);
        f.vel[id] = Vec2::new(x[2], x[3]);
        f.force[id] = Vec2::new(x[4], x[5]);
    }
    if !ended {
        return Err(PeerParseError::Unfinished);
    }
    Ok(out)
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
pub fn bonded_script(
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
    // The path is the generator's before it moved here: the stored scripts keep their bytes.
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
    s.push_str(BONDED_SCRIPT_BODY);
    s
}

/// The state-independent part of the script.
/// The body of every bonded-sample script, after its data block (`yade_bonded.py`).
const BONDED_SCRIPT_BODY: &str = include_str!("yade_bonded.py");

/// Parses the script's output (`step` and the [`SERIES`] values per row, optional `stop`
/// line, final `end`).
pub fn parse_bonded_output(text: &str) -> Result<Trajectory, PeerParseError> {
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
            return Err(PeerParseError::Columns { line: ln + 1, found: v.len(), expected: SERIES.len() + 1 });
        }
        let step: u64 = v[0].parse().map_err(|_| PeerParseError::BadStep { line: ln + 1, text: v[0].to_string() })?;
        let series: Vec<Real> = v[1..]
            .iter()
            .map(|x| x.parse::<Real>().map_err(|_| PeerParseError::BadNumber { line: ln + 1, text: x.to_string() }))
            .collect::<Result<_, _>>()?;
        t.frames.push(Frame { step, pos: vec![], vel: vec![], force: vec![], series });
    }
    if !ended {
        return Err(PeerParseError::Unfinished);
    }
    Ok(t)
}

/// The script of a bonded-sample case.
pub fn case_script(case: &Case, e0: Real) -> String {
    let st = state_of(case);
    let (m, w) = case_laws(case);
    let mode = Mode::Case { steps: case.steps, output_every: case.output_every, stop_ratio: stop_ratio(case), e0 };
    let title = format!("bdem validate yade: case validation/cases/yade/{}.toml", case.name);
    bonded_script(&st, &m, &w, case.dt(), mode, &title)
}

/// The YADE peer ([`Peer`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Yade;

impl Peer for Yade {
    fn name(&self) -> &'static str {
        YADE
    }

    fn subcommand(&self) -> &'static str {
        "yade"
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
            peer: "YADE",
            subcommand: "yade",
            files: &REFERENCE_FILES,
            contents: format!(
                "Each folder holds, for one case of `validation/cases/yade/`, the Python script generated by bdem \
                 (`{SCRIPT_FILE}`),\nthe output it made YADE write (`{OUTPUT_FILE}`) and YADE's screen output (`{LOG_FILE}`)."
            ),
            test: "tests/yade_reference.rs",
            debian_package: DEBIAN_PACKAGE,
            command: format!("`yade {}` (stdout and stderr captured as `{LOG_FILE}`)", ARGS.join(" ")),
            compared: "the script is",
        }
    }

    fn package_version(&self) -> Option<String> {
        debian_package_version(DEBIAN_PACKAGE)
    }

    /// `explicit`, else env `BDEM_YADE`, else `yade` on PATH.
    fn find(&self, explicit: Option<&Path>) -> Result<PathBuf, ValidateError> {
        find_peer(
            explicit,
            "BDEM_YADE",
            "yade",
            YADE,
            "install it with `apt-get install --no-install-recommends yade` (Debian/Ubuntu, YADE 2023.02a), \
             or give its path with --yade PATH or env BDEM_YADE",
        )
    }

    /// The version line, e.g. `Yade version: 2023.02a`, from `yade --version`.
    fn version(&self, binary: &Path) -> Result<String, ValidateError> {
        let o = Command::new(binary)
            .arg("--version")
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| ValidateError::Io(IoError::at(binary, e)))?;
        let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        text.lines().find(|l| l.contains("Yade version")).map(|l| l.trim().to_string()).ok_or_else(|| {
            ValidateError::PeerFailed {
                case: "-".into(),
                message: format!("`{} --version` printed no version", binary.display()),
            }
        })
    }

    /// A case run against YADE needs `peer = "yade"`.
    fn accepts(&self, case: &Case) -> Result<(), ValidateError> {
        if case.peer != PeerName::Yade {
            return Err(ValidateError::Case(CaseError::Invalid {
                file: case.name.clone(),
                error: CaseCheckError::Rule("a case run against YADE needs `peer = \"yade\"`"),
            }));
        }
        Ok(())
    }

    /// The script: of the pair with bdem's bond list, or of the bonded sample with its
    /// energy at step 0.
    fn inputs(&self, case: &Case, bdem: &BdemSide) -> Vec<(&'static str, String)> {
        let text = match case.kind() {
            CaseKind::BondedSample => case_script(case, bdem.e0),
            _ => script(case, &bdem.run.bonds),
        };
        vec![(SCRIPT_FILE, text)]
    }

    /// Runs YADE in `dir` (its screen output kept as the log) and parses its output; a
    /// run that exits with an error or without finishing the output file is
    /// [`ValidateError::PeerFailed`].
    fn run(&self, binary: &Path, case: &Case, dir: &Path) -> Result<(PeerOutput, f64), ValidateError> {
        let io = |p: &Path, e: std::io::Error| ValidateError::Io(IoError::at(p, e));
        for f in [OUTPUT_FILE, LOG_FILE] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        let t0 = std::time::Instant::now();
        let o = Command::new(binary)
            .args(ARGS)
            .current_dir(dir)
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| io(binary, e))?;
        let seconds = t0.elapsed().as_secs_f64();
        let log = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        std::fs::write(dir.join(LOG_FILE), &log).map_err(|e| io(&dir.join(LOG_FILE), e))?;
        let text = std::fs::read_to_string(dir.join(OUTPUT_FILE)).unwrap_or_default();
        if !o.status.success() || !text.contains("\nend\n") {
            let tail: Vec<&str> = log.lines().rev().take(8).collect();
            return Err(ValidateError::PeerFailed {
                case: case.name.clone(),
                message: format!(
                    "yade exited with {} in {} without finishing: {}",
                    o.status,
                    dir.display(),
                    tail.into_iter().rev().collect::<Vec<_>>().join(" | ")
                ),
            });
        }
        Ok((parse(case, &text, &dir.join(OUTPUT_FILE))?, seconds))
    }

    fn parse_stored(&self, case: &Case, dir: &Path) -> Result<PeerOutput, ValidateError> {
        let path = dir.join(OUTPUT_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| io_err(&path, e))?;
        parse(case, &text, &path)
    }

    /// Pairs: the shared comparison, the break checks and the rotation bound
    /// ([`compare_yade_case`]); bonded samples: [`yade_sample::compare_bonded`].
    fn compare(&self, case: &Case, bdem: &BdemSide, peer: &PeerOutput) -> CaseComparison {
        match case.kind() {
            CaseKind::BondedSample => {
                yade_sample::compare_bonded(case, &bdem.run.trajectory, &peer.trajectory, bdem.e0, YADE)
            }
            _ => compare_yade_case(case, &bdem.run, &bdem.breaks, &peer.trajectory, &peer.breaks, YADE),
        }
    }

    /// The series tables of a bonded sample (`bdem_series.csv`, `yade_series.csv`).
    fn write_extras(&self, dir: &Path, r: &CaseResult) -> Result<(), ValidateError> {
        if r.case.kind() == CaseKind::BondedSample {
            yade_sample::write_series(dir, r)?;
        }
        Ok(())
    }
}

/// The output file `text` (read from `path`) of a case's script.
fn parse(case: &Case, text: &str, path: &Path) -> Result<PeerOutput, ValidateError> {
    let parse_error = |error| ValidateError::PeerOutput { path: path.display().to_string(), error };
    match case.kind() {
        CaseKind::BondedSample => parse_bonded_output(text)
            .map(|trajectory| PeerOutput { trajectory, breaks: Vec::new() })
            .map_err(parse_error),
        _ => parse_output(text, case.particles.len()).map_err(parse_error),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::pair::break_checks;

    const PAIR: &str = r#"
description = "pair"
peer = "yade"
dt_s = 1e-10
steps = 2
density_kg_per_m3 = 2630.0
[law]
k_n_n_per_m = 1.28e6
k_t_n_per_m = 0.64e6
mu = 0.1
tangential_rotation = "keep-norm"
bonded = true
d_crit_m = 1e-7
[[particle]]
radius_m = 1.25e-5
position_m = [0.0, 0.0]
driven = true
[[particle]]
radius_m = 1.25e-5
position_m = [2.48e-5, 0.0]
driven = true
[[compare]]
quantity = "break_step"
tolerance = 0.5
why = "test"
"#;

    /// The script names every case value and bdem's bond list.
    #[test]
    fn script_carries_the_case() {
        let c = Case::from_toml("t", PAIR).unwrap();
        let s = script(&c, &[(0, 1)]);
        assert!(s.contains("KN = 1.28e6") && s.contains("BONDS = [(0, 1)]") && s.contains("DT = 1e-10"), "{s}");
        assert!(s.contains("avoidGranularRatcheting=False") && s.contains("O.forces.f(0, sync=True)"));
    }

    /// YADE cases must use the keep-norm rule; `[damping]` and `break_step` are refused
    /// in LIGGGHTS cases; a bonded YADE case may have k_t > 0.
    #[test]
    fn yade_case_rules() {
        assert!(Case::from_toml("t", PAIR).is_ok());
        let e = Case::from_toml("t", &PAIR.replace("\"keep-norm\"", "\"project\"")).unwrap_err().to_string();
        assert!(e.contains("keep-norm"), "{e}");
        let lig = PAIR.replace("peer = \"yade\"\n", "").replace("\"keep-norm\"", "\"project\"");
        let e = Case::from_toml("t", &lig).unwrap_err().to_string();
        assert!(e.contains("k_t_n_per_m` = 0"), "{e}");
        let lig = lig.replace("k_t_n_per_m = 0.64e6", "k_t_n_per_m = 0.0");
        let e = Case::from_toml("t", &lig).unwrap_err().to_string();
        assert!(e.contains("`break_step` is for YADE cases"), "{e}");
        let damped = format!("{PAIR}\n[damping]\nmodel = \"dimensionless\"\n");
        let e = Case::from_toml("t", &damped).unwrap_err().to_string();
        assert!(e.contains("\"constant\" or \"radius-proportional\""), "{e}");
    }

    /// The output parser reads every digit of repr, the break rows, and refuses an
    /// unfinished file.
    #[test]
    fn output_is_parsed_at_full_precision() {
        let text = "0 0 0.0 0.0 0.0 0.0 -0.12800000000000003 0.0\n0 1 2.48e-05 0.0 5.0 0.0 0.12800000000000003 0.0\n\
break 1 0 1 tension\n1 0 0.0 0.0 0.0 0.0 0.0 0.0\n1 1 2.48005e-05 0.0 5.0 0.0 0.0 0.0\nend\n";
        let o = parse_output(text, 2).unwrap();
        assert_eq!(o.trajectory.frames.len(), 2);
        assert_eq!(o.trajectory.frames[0].force[0].x, -0.12800000000000003);
        assert_eq!(o.trajectory.frames[1].pos[1].x, 2.48005e-05);
        assert_eq!(o.breaks, vec![BreakEvent { step: 1, i: 0, j: 1, mode: BreakMode::Tension }]);
        assert!(parse_output(&text.replace("end\n", ""), 2).unwrap_err().to_string().contains("did not finish"));
        assert!(parse_output(&text.replace("\n1 1 ", "\n1 2 "), 2).is_err());
    }

    /// The break checks: the same step and mode pass; one step apart fails with
    /// tolerance 0.5; a break in only one code fails.
    #[test]
    fn break_checks_compare_step_and_mode() {
        let c = Case::from_toml("t", PAIR).unwrap();
        let a = [BreakEvent { step: 10, i: 0, j: 1, mode: BreakMode::Shear }];
        let b = [BreakEvent { step: 11, ..a[0] }];
        assert!(break_checks(&c, 0.5, &a, &a).iter().all(|k| k.pass));
        assert!(!break_checks(&c, 0.5, &a, &b)[0].pass);
        assert!(!break_checks(&c, 0.5, &a, &[])[0].pass);
    }

    /// The output parser reads full-precision rows and the stop line, and refuses an
    /// unfinished file or a short row.
    #[test]
    fn output_is_parsed() {
        let row = |n: u64| format!("{n} {}\n", vec!["1.0000000000000002"; SERIES.len()].join(" "));
        let text = format!("{}{}stop 1 energy ratio 123.0\nend\n", row(0), row(1));
        let t = parse_bonded_output(&text).unwrap();
        assert_eq!(t.frames.len(), 2);
        assert_eq!(t.frames[1].series[3], 1.0000000000000002);
        assert!(t.stopped.unwrap().contains("YADE stopped at step 1"));
        assert!(parse_bonded_output(&text.replace("end\n", "")).unwrap_err().to_string().contains("did not finish"));
        assert!(parse_bonded_output("0 1.0 2.0\nend\n").is_err());
    }
}
