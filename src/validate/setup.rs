//! The initial state of every case, built from its definition through bdem's own
//! protocol: a case file is parsed without running anything ([`crate::validate::case`]),
//! and [`prepare`] then fills in the particles of a generated sample
//!
//! * `[sample]` ([`build_sample`]): deposition ([`crate::protocol::deposition`]), settling
//!   in bdem's dynamics, the top row seated on the sample;
//! * `[bonded_sample]` ([`bonded_state`]): the paper preset's preparation
//!   ([`crate::protocol::prepare`]: deposition, settling, bonding, relaxation,
//!   seating) with the case's values, and the state of its compression at the start
//!   ([`BondedState`]), cached per preparation deck within a process.
//!
//! Every other module of `validate/` reads a prepared case; none builds a state itself.

use super::case::{BondedSampleDef, Case, CaseKind, ParticleDef, SampleDef};
use crate::deck::{Deck, DeckError};
use crate::physics::bond::{BondList, BondState};
use crate::physics::boundary::WallLayout;
use crate::physics::damping::DampingModel;
use crate::physics::law::{ContactParams, RotationRule};
use crate::physics::math::{Real, Vec2};
use crate::physics::neighbor::NeighborList;
use crate::physics::particles::{Group, Motion, ParticleSpec, Particles};
use crate::physics::system::{EngineError, SimParams, System};
use crate::physics::timestep::{TimeStepBound, DEFAULT_FRACTION_OF_BOUND};
use crate::protocol::deposition::{deposit, DepositionBox, DepositionError, Disc};
use crate::protocol::generate::{draw_radii, sample_rng};
use crate::protocol::{prepare as prepare_deck, LoadingPhase, Quiet, RunOptions};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Verlet skin of the case runs (m); LIGGGHTS gets the same `neighbor` skin. It changes
/// when lists are rebuilt, never a force.
pub const SKIN_M: Real = 2e-6;

/// A case's state could not be built (deposition, settling or preparation failed).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The deposition of a `[sample]` failed.
    #[error("sample deposition: {0:?}")]
    Deposition(DepositionError),
    /// The engine refused the settling of a `[sample]`, or stopped in it.
    #[error("settling: {0}")]
    Settling(EngineError),
    /// No sample particle lies under the top row of a `[sample]`.
    #[error("sample: no particle under the top row")]
    NoParticleUnderTop,
    /// A bonded state was asked of a case without `[bonded_sample]`.
    #[error("case {case} has no `[bonded_sample]`")]
    NotBonded {
        /// The case.
        case: String,
    },
    /// The paper preset, the base of a bonded sample's deck, was refused.
    #[error("{0}")]
    Preset(DeckError),
    /// The deck of a bonded sample's preparation was refused.
    #[error("bonded_sample: {0}")]
    BondedDeck(DeckError),
    /// The preparation of a bonded sample failed (the run's message: its error is not
    /// [`Clone`]).
    #[error("bonded_sample: {0}")]
    Preparation(String),
    /// The engine refused the system of a bonded state.
    #[error("{0}")]
    Engine(EngineError),
    /// Tangential springs of the state outside the neighbour list of its system.
    #[error("{listed} of {total} tangential springs are within the neighbour list's reach")]
    SpringsOutOfReach {
        /// Springs found in the list.
        listed: usize,
        /// Springs of the state.
        total: usize,
    },
    /// Bonds of the state outside the neighbour list of its system.
    #[error("{listed} of {total} bonds are within the neighbour list's reach")]
    BondsOutOfReach {
        /// Bonds found in the list.
        listed: usize,
        /// Bonds of the state.
        total: usize,
    },
}

/// Fills in the particles and groups of a generated sample (`[sample]`,
/// `[bonded_sample]`); a case of particles is returned as parsed. The bonded state
/// itself stays in this module's cache ([`bonded_state`]).
pub fn prepare(mut case: Case) -> Result<Case, SetupError> {
    match case.kind() {
        CaseKind::Pair => {}
        CaseKind::Sample => {
            let def = case.sample.as_ref().expect("a sample case");
            let st = build_sample(def, case.density_kg_per_m3, &case.contact_params(RotationRule::Project))?;
            case.particles = st.particles;
            case.groups = st.groups;
        }
        CaseKind::BondedSample => {
            let st = bonded_state(&case)?;
            case.particles = (0..st.len())
                .map(|k| ParticleDef {
                    radius_m: st.radius[k],
                    position_m: [st.pos[k].x, st.pos[k].y],
                    velocity_m_per_s: [st.vel[k].x, st.vel[k].y],
                    driven: st.group[k] != Group::Material,
                    orbit: None,
                })
                .collect();
            case.groups = st.group.clone();
        }
    }
    Ok(case)
}

/// The prepared state of a `[bonded_sample]` case (built once per preparation deck, then
/// shared by every case of that sample within the process).
pub fn bonded_state(case: &Case) -> Result<Arc<BondedState>, SetupError> {
    let def = case.bonded_sample.as_ref().ok_or_else(|| SetupError::NotBonded { case: case.name.clone() })?;
    build_bonded(def, case)
}

/// The generated sample: particles in bdem's order (sample, then bottom, top, left,
/// right walls) and their groups.
#[derive(Clone, Debug)]
pub struct SampleState {
    /// The particles (walls are driven; the top row moves at `-wall_speed` in y).
    pub particles: Vec<ParticleDef>,
    /// The group of each particle.
    pub groups: Vec<Group>,
    /// Initial inner height h0 between the bottom and top rows' surfaces (m).
    pub h0_m: Real,
}

/// Builds a `[sample]` (see [`crate::validate::sample`]): deposition, `settle_steps` of
/// bdem dynamics with `law`, then the top row lowered onto the sample (its first
/// contact at gap 0, as `seat_on_bottom` does for the bottom).
pub fn build_sample(def: &SampleDef, density: Real, law: &ContactParams) -> Result<SampleState, SetupError> {
    let rw = def.r_min_m;
    let walls =
        WallLayout { width: def.box_width_m, height: def.box_height_m, radius: rw, spacing: 2.0 * rw, margin: 0.0 };
    let wall_specs = walls.particles(density);
    let mut rng = sample_rng(def.seed);
    let radii = draw_radii(&mut rng, def.n_particles, def.r_min_m, def.r_max_m);
    let obstacles: Vec<Disc> =
        wall_specs.iter().filter(|w| w.group != Group::Top).map(|w| Disc { centre: w.pos, radius: w.radius }).collect();
    let bx = DepositionBox { x_min: 0.0, x_max: def.box_width_m, y_floor: -rw, y_ceiling: def.box_height_m };
    let centres = deposit(&radii, &obstacles, &bx, &mut rng).map_err(SetupError::Deposition)?;
    // Settle without the top row (bdem's own walls and dynamics).
    let mut specs: Vec<ParticleSpec> =
        centres.iter().zip(&radii).map(|(&c, &r)| ParticleSpec::material(c, r, density)).collect();
    specs.extend(wall_specs.iter().filter(|w| w.group != Group::Top).copied());
    let dt = DEFAULT_FRACTION_OF_BOUND * TimeStepBound::new(def.r_min_m, density, law.k_r.max(law.k_t)).tau_max_s;
    let params =
        SimParams { material: *law, wall: *law, gravity: Vec2::new(0.0, -def.gravity_m_per_s2), dt, skin: SKIN_M };
    let mut sys = System::new(Particles::from_specs(&specs), params).map_err(SetupError::Settling)?;
    sys.set_damping(&def.damping());
    sys.run(def.settle_steps).map_err(SetupError::Settling)?;
    let n = def.n_particles;
    let (pos, vel) = (&sys.particles.pos[..n], &sys.particles.vel[..n]);
    // The top row comes down from above: it first touches where a sample particle's
    // contact height under a top-row particle is highest.
    let tops: Vec<Real> = wall_specs.iter().filter(|w| w.group == Group::Top).map(|w| w.pos.x).collect();
    let mut y_row = Real::NEG_INFINITY;
    for i in 0..n {
        for &x in &tops {
            let (dx, rs) = (pos[i].x - x, radii[i] + rw);
            if dx.abs() < rs {
                y_row = y_row.max(pos[i].y + (rs * rs - dx * dx).sqrt());
            }
        }
    }
    if !y_row.is_finite() {
        return Err(SetupError::NoParticleUnderTop);
    }
    let y_top = y_row - rw;
    let mut particles: Vec<ParticleDef> = (0..n)
        .map(|i| ParticleDef {
            radius_m: radii[i],
            position_m: [pos[i].x, pos[i].y],
            velocity_m_per_s: [vel[i].x, vel[i].y],
            driven: false,
            orbit: None,
        })
        .collect();
    let mut groups = vec![Group::Material; particles.len()];
    for w in &wall_specs {
        let top = w.group == Group::Top;
        particles.push(ParticleDef {
            radius_m: w.radius,
            position_m: [w.pos.x, if top { y_top + rw } else { w.pos.y }],
            velocity_m_per_s: [0.0, if top { -def.wall_speed_m_per_s } else { 0.0 }],
            driven: true,
            orbit: None,
        });
        groups.push(w.group);
    }
    // Bottom row centres at -R_w: the inner height is (y_top + R_w - R_w) - 0.
    Ok(SampleState { particles, groups, h0_m: y_top })
}

/// A bonded sample as both codes start from it: particles (sample first, then walls),
/// the intact bonds, the laws and the loading.
#[derive(Clone, Debug)]
pub struct BondedState {
    /// Centres (m).
    pub pos: Vec<Vec2>,
    /// Velocities (m/s): 0 for the sample and the fixed walls, (0, -v) for the top row.
    pub vel: Vec<Vec2>,
    /// Radii (m).
    pub radius: Vec<Real>,
    /// Masses 4/3 pi R^3 rho (kg).
    pub mass: Vec<Real>,
    /// Group of each particle (walls are driven).
    pub group: Vec<Group>,
    /// Viscous damping coefficient c_i (kg/s) of each particle (0 for walls).
    pub damping: Vec<Real>,
    /// Intact bonds (i < j) in bdem's order.
    pub bonds: Vec<(usize, usize)>,
    /// The tangential springs xi (m) of the listed pairs (i < j) that carry one: the
    /// prepared sample is in equilibrium with them, so both codes start from them (YADE
    /// gets the shear force they give).
    pub springs: Vec<((usize, usize), Vec2)>,
    /// Law between sample particles (d_crit: the bonding distance of the preparation).
    pub material: ContactParams,
    /// Law between sample and wall particles (never bonded).
    pub wall: ContactParams,
    /// Gravity g along -y (m/s^2).
    pub gravity: Real,
    /// Time step of the preparation (s).
    pub dt: Real,
    /// Verlet skin (m).
    pub skin: Real,
    /// The span of the platen stress (m), for sigma_yy = F_top,y / (w t): the box's inner
    /// width w, or the diametral test's disc diameter D.
    pub width: Real,
    /// Out-of-plane thickness t (m).
    pub thickness: Real,
    /// Inner height h0 at the start (m).
    pub h0: Real,
    /// Speed of the top row, downwards (m/s).
    pub wall_speed: Real,
    /// Density (kg/m^3).
    pub density: Real,
}

impl BondedState {
    /// The state of a compression that has just started: the active particles of its
    /// system (renumbered in order), the intact bonds, the sample at rest and the top row
    /// moving; the tangential springs are not carried (both codes start them at 0).
    pub fn from_compression(c: &LoadingPhase, deck: &Deck) -> BondedState {
        BondedState::from_system(&c.system, deck)
    }

    /// [`BondedState::from_compression`] from the system alone (h0 from the top and
    /// bottom rows).
    pub fn from_system(s: &System, deck: &Deck) -> BondedState {
        let p = &s.particles;
        let keep: Vec<usize> = (0..p.len()).filter(|&i| p.active[i]).collect();
        let mut new_index = vec![usize::MAX; p.len()];
        for (k, &i) in keep.iter().enumerate() {
            new_index[i] = k;
        }
        let bonds: Vec<(usize, usize)> = s
            .bonds
            .bonds
            .iter()
            .filter(|b| b.state == BondState::Intact)
            .map(|b| {
                let (i, j) = (new_index[b.i as usize], new_index[b.j as usize]);
                (i.min(j), i.max(j))
            })
            .collect();
        let speed = deck.loading.wall_speed_m_per_s;
        let springs: Vec<((usize, usize), Vec2)> = s
            .neighbors
            .pairs
            .iter()
            .filter(|pr| pr.state.xi != Vec2::ZERO && p.active[pr.i as usize] && p.active[pr.j as usize])
            .map(|pr| ((new_index[pr.i as usize], new_index[pr.j as usize]), pr.state.xi))
            .collect();
        BondedState {
            springs,
            pos: keep.iter().map(|&i| p.pos[i]).collect(),
            vel: keep
                .iter()
                .map(|&i| if p.group[i] == Group::Top { Vec2::new(0.0, -speed) } else { Vec2::ZERO })
                .collect(),
            radius: keep.iter().map(|&i| p.radius[i]).collect(),
            mass: keep.iter().map(|&i| p.mass[i]).collect(),
            group: keep.iter().map(|&i| p.group[i]).collect(),
            damping: keep.iter().map(|&i| p.damping[i]).collect(),
            bonds,
            material: s.params.material,
            wall: s.params.wall,
            gravity: -s.params.gravity.y,
            dt: s.params.dt,
            skin: s.params.skin,
            // The span the top platen's force is spread over: w, or the disc's D.
            width: crate::protocol::LoadingPlan::of(deck).span_m,
            thickness: deck.sample.thickness(),
            h0: {
                let y = |g: Group| (0..p.len()).find(|&i| p.group[i] == g).map(|i| (p.pos[i].y, p.radius[i]));
                match (y(Group::Top), y(Group::Bottom)) {
                    (Some((yt, rt)), Some((yb, rb))) => (yt - rt) - (yb + rb),
                    _ => Real::NAN,
                }
            },
            wall_speed: speed,
            density: deck.sample.density_kg_per_m3,
        }
    }

    /// Number of particles (sample and walls).
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Number of sample (material) particles.
    pub fn n_material(&self) -> usize {
        self.group.iter().filter(|g| **g == Group::Material).count()
    }

    /// Largest gap R_i + R_j - |r_i - r_j| < 0 of a bond, as a positive distance (m; 0 if
    /// every bond overlaps).
    pub fn max_bond_gap(&self) -> Real {
        self.bonds
            .iter()
            .map(|&(i, j)| (self.pos[i] - self.pos[j]).norm() - self.radius[i] - self.radius[j])
            .fold(0.0, Real::max)
    }

    /// bdem's system of this state with the given laws and time step: the sample dynamic,
    /// walls prescribed, the damping coefficients of the state, the bond list and
    /// the springs of the state set, and the forces of step 0 evaluated.
    pub fn to_system(&self, material: ContactParams, wall: ContactParams, dt: Real) -> Result<System, SetupError> {
        let specs: Vec<ParticleSpec> = (0..self.len())
            .map(|k| ParticleSpec {
                pos: self.pos[k],
                vel: self.vel[k],
                radius: self.radius[k],
                mass: self.mass[k],
                motion: if self.group[k] == Group::Material { Motion::Dynamic } else { Motion::Prescribed },
                bondable: self.group[k] == Group::Material,
                group: self.group[k],
            })
            .collect();
        let params = SimParams { material, wall, gravity: Vec2::new(0.0, -self.gravity), dt, skin: self.skin };
        let mut s = System::new(Particles::from_specs(&specs), params).map_err(SetupError::Engine)?;
        s.particles.damping.clone_from(&self.damping);
        let ij: Vec<(u32, u32)> = self.bonds.iter().map(|&(i, j)| (i as u32, j as u32)).collect();
        s.bonds = BondList::from_pairs(self.len(), &ij);
        // A fresh list: every pair is new, so the rebuild looks its bond up (bonded, xi = 0).
        s.neighbors = NeighborList::new(params.skin, material.d_crit.max(wall.d_crit));
        s.rebuild().map_err(SetupError::Engine)?;
        let xi: HashMap<(u32, u32), Vec2> = self.springs.iter().map(|&((i, j), x)| ((i as u32, j as u32), x)).collect();
        let mut set = 0;
        for pr in s.neighbors.pairs.iter_mut() {
            if let Some(x) = xi.get(&(pr.i, pr.j)) {
                pr.state.xi = *x;
                set += 1;
            }
        }
        if set != xi.len() {
            return Err(SetupError::SpringsOutOfReach { listed: set, total: xi.len() });
        }
        s.refresh_forces();
        let listed = s.neighbors.pairs.iter().filter(|p| p.state.bonded == 1).count();
        if listed != self.bonds.len() {
            return Err(SetupError::BondsOutOfReach { listed, total: self.bonds.len() });
        }
        Ok(s)
    }
}

/// The deck of the preparation: the paper preset with this sample, the case's law
/// (k_r = k_a = k_n, k_t, mu, the bonding d_crit, keep-norm) and damping.
pub fn bonded_deck(def: &BondedSampleDef, case: &Case) -> Result<Deck, SetupError> {
    let text = crate::deck::presets::preset("paper").expect("the paper preset");
    let mut d = Deck::from_toml(text).map_err(SetupError::Preset)?;
    let l = &case.law;
    d.sample.n_particles = def.n_particles;
    d.sample.r_min_m = def.r_min_m;
    d.sample.r_max_m = def.r_max_m;
    d.sample.box_width_m = def.box_width_m;
    d.sample.box_height_m = def.box_height_m;
    d.sample.seed = def.seed;
    d.sample.density_kg_per_m3 = case.density_kg_per_m3;
    d.contact.k_r_n_per_m = l.k_n_n_per_m;
    d.contact.k_a_n_per_m = l.k_n_n_per_m;
    d.contact.k_t_over_k_r = l.k_t_n_per_m / l.k_n_n_per_m;
    d.contact.d_crit_over_r_max = def.bonding_d_crit_m.unwrap_or(l.d_crit_m) / def.r_max_m;
    d.contact.mu = l.mu;
    d.contact.mu_wall = None;
    d.contact.tangential_rotation = RotationRule::KeepNorm;
    d.damping.model = DampingModel::RadiusProportional;
    d.damping.c_per_radius_kg_per_s_m = def.damping_c_per_radius_kg_per_s_m;
    d.gravity.g_m_per_s2 = def.gravity_m_per_s2;
    d.loading.confinement = def.confinement;
    d.loading.wall_speed_m_per_s = def.wall_speed_m_per_s;
    d.loading.test = def.test;
    d.loading.diameter_m = def.diameter_m;
    d.validate().map_err(SetupError::BondedDeck)?;
    Ok(d)
}

/// Prepares the sample (cached per definition and law: every case of a sample shares
/// one preparation within a process).
fn build_bonded(def: &BondedSampleDef, case: &Case) -> Result<Arc<BondedState>, SetupError> {
    static CACHE: OnceLock<Mutex<HashMap<String, Arc<BondedState>>>> = OnceLock::new();
    let deck = bonded_deck(def, case)?;
    let key = deck.hash();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(s) = cache.lock().expect("cache").get(&key) {
        return Ok(s.clone());
    }
    let prep =
        prepare_deck(&deck, &RunOptions::default(), &mut Quiet).map_err(|e| SetupError::Preparation(e.to_string()))?;
    let c = LoadingPhase::start(prep, &deck).map_err(|e| SetupError::Preparation(e.to_string()))?;
    let st = Arc::new(BondedState::from_compression(&c, &deck));
    cache.lock().expect("cache").insert(key, st.clone());
    Ok(st)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = r#"
description = "small granular sample"
dt_over_bound = 0.8
steps = 10
output_every = 1
density_kg_per_m3 = 2630.0
[law]
k_n_n_per_m = 1.28e6
k_t_n_per_m = 1.28e6
mu = 0.3
tangential_rotation = "project"
[sample]
n_particles = 30
r_min_m = 10e-6
r_max_m = 15e-6
box_width_m = 160e-6
box_height_m = 400e-6
seed = 1
wall_speed_m_per_s = 0.2
gravity_m_per_s2 = 9.81
damping_c_kg_per_s = 1e-4
settle_steps = 20
[[compare]]
quantity = "wall_forces"
tolerance = 1e-12
why = "test"
"#;

    /// Parsing a sample case runs nothing (no particles yet); `prepare` builds them,
    /// the same on every call, the walls driven and the sample free.
    #[test]
    fn a_sample_is_built_by_prepare_not_by_parsing() {
        let parsed = Case::from_toml("s", SAMPLE).unwrap();
        assert_eq!(parsed.kind(), CaseKind::Sample);
        assert!(parsed.particles.is_empty() && parsed.groups.is_empty());
        let a = prepare(parsed.clone()).unwrap();
        let b = prepare(parsed).unwrap();
        assert_eq!(a.groups.iter().filter(|g| **g == Group::Material).count(), 30);
        assert_eq!(a.particles.len(), a.groups.len());
        assert!(a.particles.iter().zip(&a.groups).all(|(p, g)| p.driven == (*g != Group::Material)));
        let pos = |c: &Case| c.particles.iter().map(|p| p.position_m).collect::<Vec<_>>();
        assert_eq!(pos(&a), pos(&b));
    }
}
