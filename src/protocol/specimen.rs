//! Protocol steps (1)-(3) of docs/model.md §8: the specimen, made from a deck and knowing
//! nothing of the test that loads it: generate the radii, pack them by deposition, settle,
//! cut the specimen's shape out of the packed assembly (the whole box, or the diametral
//! test's disc, [`Shape`]), bond, free the sides, relax and seat on the bottom row.

use super::deposition::{deposit, DepositionBox, Disc};
use super::error::RunError;
use super::generate::{draw_radii, sample_rng};
use super::observer::Observer;
use super::order;
use super::outcome::PhaseSteps;
use crate::deck::{Confinement, Deck, DeckError, LoadingTest};
use crate::physics::boundary::WallLayout;
use crate::physics::math::{Real, Vec2};
use crate::physics::particles::{Group, Motion, ParticleSpec, Particles};
use crate::physics::system::{EngineError, SimParams, System};
use crate::physics::watchdog::Watchdog;

/// Options of a run that are not part of the deck.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Run even with a time step above the bound (`--allow-unstable-dt`).
    pub allow_unstable_dt: bool,
}

/// A packed, bonded sample ready for compression.
pub struct Prepared {
    /// The system, top wall not yet placed.
    pub system: System,
    /// Wall layout.
    pub walls: WallLayout,
    /// Steps of settling and relaxation.
    pub steps: PhaseSteps,
    /// Bonds formed.
    pub n_bonds: usize,
    /// The shape cut from the packing.
    pub shape: Shape,
    /// Material particles removed by the cut (0 for the whole box).
    pub removed: usize,
}

/// Root-mean-square speed of the active material particles (m/s).
pub fn rms_speed(p: &Particles) -> Real {
    let (mut s, mut n) = (0.0, 0usize);
    for i in 0..p.len() {
        if p.active[i] && p.motion[i] == Motion::Dynamic {
            s += p.vel[i].norm2();
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        (s / n as Real).sqrt()
    }
}

/// Runs dynamics in chunks until the rms speed is below `target` (checked every 500
/// steps, at least one chunk) or `max_steps` are done. Returns the steps taken.
pub fn relax(
    sys: &mut System,
    max_steps: u64,
    target: Real,
    name: &str,
    obs: &mut dyn Observer,
) -> Result<u64, EngineError> {
    relax_watched(sys, max_steps, target, name, obs, None).map_err(|e| match e {
        RunError::Engine(e) => e,
        other => unreachable!("no watchdog, so no other error: {other}"),
    })
}

/// [`relax`] with the instability watchdog checking every few steps.
pub fn relax_watched(
    sys: &mut System,
    max_steps: u64,
    target: Real,
    name: &str,
    obs: &mut dyn Observer,
    mut dog: Option<&mut Watchdog>,
) -> Result<u64, RunError> {
    const CHUNK: u64 = 500;
    obs.phase_start(name, max_steps);
    let mut done = 0;
    while done < max_steps {
        let n = CHUNK.min(max_steps - done);
        for _ in 0..n {
            sys.step()?;
            done += 1;
            if let Some(d) = dog.as_deref_mut() {
                if d.due(done) {
                    d.check(sys).map_err(|what| RunError::Unstable { what, last_good: None })?;
                }
            }
        }
        let v = rms_speed(&sys.particles);
        obs.progress(done, &format!("rms speed {v:.3e} m/s"));
        if obs.stop_requested() {
            return Err(RunError::Interrupted { phase: name.to_string(), step: done });
        }
        if v < target {
            break;
        }
    }
    obs.phase_end(name, done);
    Ok(done)
}

/// The dynamics parameters of a deck (time step checked against the bound).
pub fn sim_params(deck: &Deck, opts: &RunOptions) -> Result<SimParams, DeckError> {
    let dt = deck.check_time_step(opts.allow_unstable_dt)?;
    Ok(SimParams {
        material: deck.material_law(),
        wall: deck.wall_law(),
        gravity: Vec2::new(0.0, -deck.gravity.g_m_per_s2),
        dt,
        skin: deck.neighbor.skin_over_r_min * deck.sample.r_min_m,
    })
}

/// Protocol steps (1)-(3) and the unconfined wall removal: generate, pack, settle, bond,
/// relax.
pub fn prepare(deck: &Deck, opts: &RunOptions, obs: &mut dyn Observer) -> Result<Prepared, RunError> {
    deck.validate()?;
    let params = sim_params(deck, opts)?;
    let s = &deck.sample;
    let rw = deck.wall_radius();
    let shape = Shape::of(deck);
    let free_sides = shape.frees_sides(deck);
    let margin = if free_sides { deck.walls.unconfined_margin_over_width * s.box_width_m } else { 0.0 };
    let walls = WallLayout {
        width: s.box_width_m,
        height: s.box_height_m,
        radius: rw,
        spacing: deck.walls.spacing_over_diameter * 2.0 * rw,
        margin,
    };
    let wall_specs = walls.particles(s.density_kg_per_m3);

    let mut rng = sample_rng(s.seed);
    let radii = draw_radii(&mut rng, s.n_particles, s.r_min_m, s.r_max_m);
    let obstacles: Vec<Disc> =
        wall_specs.iter().filter(|w| w.group != Group::Top).map(|w| Disc { centre: w.pos, radius: w.radius }).collect();
    let bx = DepositionBox { x_min: 0.0, x_max: s.box_width_m, y_floor: -rw, y_ceiling: s.box_height_m };
    obs.phase_start("deposition", s.n_particles as u64);
    let centres = deposit(&radii, &obstacles, &bx, &mut rng)?;
    obs.phase_end("deposition", s.n_particles as u64);
    if obs.stop_requested() {
        return Err(RunError::Interrupted { phase: "deposition".into(), step: s.n_particles as u64 });
    }
    let origin = Vec2::new(bx.x_min, bx.y_floor);
    let (radii, centres) = order::reorder(deck.packing.particle_order, radii, centres, origin, s.r_max_m);

    let mut specs: Vec<ParticleSpec> =
        centres.iter().zip(&radii).map(|(&c, &r)| ParticleSpec::material(c, r, s.density_kg_per_m3)).collect();
    specs.extend(wall_specs);
    let mut sys = System::new(Particles::from_specs(&specs), params)?;
    sys.set_damping(&deck.damping());

    let rms = deck.packing.settle_rms_speed_m_per_s;
    let mut dog = deck.watchdog();
    dog.check(&sys).map_err(|what| RunError::Unstable { what, last_good: None })?;
    let settle = relax_watched(&mut sys, deck.packing.settle_max_steps, rms, "settle", obs, Some(&mut dog))?;
    let removed = shape.cut(&mut sys, deck.sample.r_max_m)?;
    let n_bonds = sys.form_bonds()?;
    if free_sides {
        let mut side = sys.particles.group_indices(Group::Left);
        side.extend(sys.particles.group_indices(Group::Right));
        sys.deactivate(&side)?;
    }
    let post_bond = relax_watched(&mut sys, deck.packing.post_bond_max_steps, rms, "relax", obs, Some(&mut dog))?;
    seat_on_bottom(&mut sys)?;
    Ok(Prepared {
        system: sys,
        walls,
        steps: PhaseSteps { settle, post_bond, compression: 0 },
        n_bonds,
        shape,
        removed,
    })
}

/// The shape cut out of the settled packing before bonding (so no bond is cut), by the
/// test that will load it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The whole packed rectangle (the uniaxial test): nothing is cut.
    Box,
    /// A disc (the diametral test): the material particles that lie wholly inside the
    /// circle of diameter `diameter` (m) about `centre` are kept, the others removed. The
    /// circle stands on the bottom row's surface (y = 0) in the middle of the box:
    /// centre (w/2, D/2).
    Disc {
        /// Centre of the circle (m).
        centre: Vec2,
        /// Diameter D (m; `loading.diameter_m`, default the box width).
        diameter: Real,
    },
}

impl Shape {
    /// The shape of `deck`'s test.
    pub fn of(deck: &Deck) -> Shape {
        match deck.loading.test {
            LoadingTest::Uniaxial => Shape::Box,
            LoadingTest::Diametral => {
                let d = deck.disc_diameter();
                Shape::Disc { centre: Vec2::new(0.5 * deck.sample.box_width_m, 0.5 * d), diameter: d }
            }
        }
    }

    /// Whether the side walls are removed after bonding: the unconfined uniaxial test's,
    /// and always the disc's (it stands free between its platens).
    pub fn frees_sides(&self, deck: &Deck) -> bool {
        match self {
            Shape::Box => deck.loading.confinement == Confinement::Unconfined,
            Shape::Disc { .. } => true,
        }
    }

    /// Removes the active material particles outside the shape (a particle is kept when
    /// |x - c| + R <= D/2); returns how many were removed. A disc that reaches above the
    /// settled packing (its top higher than the packing's top surface less R_max) is
    /// refused: it would be cut with a flat top, not a disc.
    pub fn cut(&self, sys: &mut System, r_max: Real) -> Result<usize, RunError> {
        let Shape::Disc { centre, diameter } = *self else {
            return Ok(0);
        };
        let p = &sys.particles;
        let material = |i: usize| p.group[i] == Group::Material && p.active[i];
        let top = (0..p.len()).filter(|&i| material(i)).map(|i| p.pos[i].y + p.radius[i]).fold(Real::MIN, Real::max);
        if centre.y + 0.5 * diameter > top - r_max {
            return Err(RunError::DiscAbovePacking { diameter_m: diameter, allowed_m: top - r_max });
        }
        let r = 0.5 * diameter;
        let out: Vec<usize> =
            (0..p.len()).filter(|&i| material(i) && (p.pos[i] - centre).norm() + p.radius[i] > r).collect();
        sys.deactivate(&out)?;
        Ok(out.len())
    }
}

/// Protocol step (3b): the bonded sample, which the bonds have contracted a little away
/// from the walls, is translated rigidly down until its lowest contact with the bottom row
/// closes (gap 0), then its velocities are zeroed and forces refreshed. Gravity would do
/// this given time, but through the viscous damping a fall of 0.1 um takes ~1e7 steps;
/// without it the top wall would first push the whole floating body through the damping,
/// which shows up as a spurious drag stress c_total v / (w t). Returns the distance moved
/// (m).
pub fn seat_on_bottom(sys: &mut System) -> Result<Real, EngineError> {
    let p = &sys.particles;
    let bottom = p.group_indices(Group::Bottom);
    let mut gap = Real::INFINITY;
    for i in 0..p.len() {
        if p.group[i] != Group::Material || !p.active[i] {
            continue;
        }
        for &j in &bottom {
            let dx = p.pos[i].x - p.pos[j].x;
            let rs = p.radius[i] + p.radius[j];
            if dx.abs() < rs && p.pos[i].y > p.pos[j].y {
                gap = gap.min(p.pos[i].y - p.pos[j].y - (rs * rs - dx * dx).sqrt());
            }
        }
    }
    if !(gap.is_finite() && gap > 0.0) {
        return Ok(0.0);
    }
    let p = &mut sys.particles;
    for i in 0..p.len() {
        if p.group[i] == Group::Material && p.active[i] {
            p.pos[i].y -= gap;
            p.vel[i] = Vec2::ZERO;
        }
    }
    sys.rebuild()?;
    sys.refresh_forces();
    Ok(gap)
}
