//! Particle storage: structure-of-arrays, material particles first, then wall particles.
//!
//! A particle is a disc-centred sphere (docs/model.md §2): it moves in the x-y plane, does not
//! rotate, and has the 3D mass m = 4/3 pi R^3 rho. Wall particles (docs/model.md §5) are not
//! integrated: their velocity is prescribed (zero for fixed walls, (0, -v_top) for the
//! top wall) and they are never bonded.

use crate::physics::math::{Real, Vec2};
use std::f64::consts::PI;

/// Which group a particle belongs to. Material particles are [`Group::Material`]; the
/// others are the four walls of the box (docs/model.md §5).
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Group {
    /// A sample particle, integrated with eq. (2).
    Material = 0,
    /// Bottom wall row (y = const, fixed).
    Bottom = 1,
    /// Top wall row (moves at constant speed during compression).
    Top = 2,
    /// Left wall column.
    Left = 3,
    /// Right wall column.
    Right = 4,
}

/// How a particle moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Integrated by velocity Verlet under contact, bond, gravity and damping forces.
    Dynamic,
    /// Moves with its prescribed velocity, r += tau v, whatever the forces (infinite
    /// mass). Wall particles and the kinematic particles of the analytic tests.
    Prescribed,
}

/// One particle's description, used to build [`Particles`].
#[derive(Clone, Copy, Debug)]
pub struct ParticleSpec {
    /// Centre (m).
    pub pos: Vec2,
    /// Initial (or prescribed) velocity (m/s).
    pub vel: Vec2,
    /// Radius (m).
    pub radius: Real,
    /// Mass (kg); for a prescribed particle it is informative only.
    pub mass: Real,
    /// How it moves.
    pub motion: Motion,
    /// Whether it can hold bonds (material particles: yes; walls: never, docs/model.md §3).
    pub bondable: bool,
    /// Its group.
    pub group: Group,
}

impl ParticleSpec {
    /// A material particle at rest: mass 4/3 pi R^3 rho, dynamic, bondable.
    pub fn material(pos: Vec2, radius: Real, density: Real) -> Self {
        ParticleSpec {
            pos,
            vel: Vec2::ZERO,
            radius,
            mass: sphere_mass(radius, density),
            motion: Motion::Dynamic,
            bondable: true,
            group: Group::Material,
        }
    }
    /// A wall particle: prescribed (initially at rest), never bonded.
    pub fn wall(pos: Vec2, radius: Real, density: Real, group: Group) -> Self {
        ParticleSpec {
            pos,
            vel: Vec2::ZERO,
            radius,
            mass: sphere_mass(radius, density),
            motion: Motion::Prescribed,
            bondable: false,
            group,
        }
    }
}

/// Mass of a sphere, 4/3 pi R^3 rho (kg), docs/model.md §2.
pub fn sphere_mass(radius: Real, density: Real) -> Real {
    4.0 / 3.0 * PI * radius * radius * radius * density
}

/// The particle arrays (structure of arrays, index = particle id).
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Centres r (m).
    pub pos: Vec<Vec2>,
    /// Velocities v (m/s): v^n between steps, v^{n+1/2} during the force evaluation.
    pub vel: Vec<Vec2>,
    /// Accelerations a = f/m (m/s^2) of the last force evaluation (zero for prescribed).
    pub acc: Vec<Vec2>,
    /// Net force on the particle from contacts and bonds only (N), for wall reactions.
    pub contact_force: Vec<Vec2>,
    /// Radii R (m).
    pub radius: Vec<Real>,
    /// Masses m (kg).
    pub mass: Vec<Real>,
    /// 1/m for dynamic particles, 0 for prescribed ones (1/kg).
    pub inv_mass: Vec<Real>,
    /// Viscous damping coefficient c_i (kg/s) of eq. (1); 0 for prescribed particles.
    pub damping: Vec<Real>,
    /// Motion of each particle.
    pub motion: Vec<Motion>,
    /// Whether each particle may hold bonds.
    pub bondable: Vec<bool>,
    /// Group of each particle.
    pub group: Vec<Group>,
    /// False once a particle is removed (the side walls of the unconfined test): it then
    /// takes part in nothing.
    pub active: Vec<bool>,
}

impl Particles {
    /// Builds the arrays from specs, in the order given.
    pub fn from_specs(specs: &[ParticleSpec]) -> Self {
        let mut p = Particles::default();
        for s in specs {
            p.pos.push(s.pos);
            p.vel.push(s.vel);
            p.acc.push(Vec2::ZERO);
            p.contact_force.push(Vec2::ZERO);
            p.radius.push(s.radius);
            p.mass.push(s.mass);
            p.inv_mass.push(if s.motion == Motion::Dynamic { 1.0 / s.mass } else { 0.0 });
            p.damping.push(0.0);
            p.motion.push(s.motion);
            p.bondable.push(s.bondable);
            p.group.push(s.group);
            p.active.push(true);
        }
        p
    }

    /// Number of particles (active or not).
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Indices of the active particles of a group, in index order.
    pub fn group_indices(&self, g: Group) -> Vec<usize> {
        (0..self.len()).filter(|&i| self.group[i] == g && self.active[i]).collect()
    }

    /// Kinetic energy sum 1/2 m |v|^2 over active dynamic particles (J).
    pub fn kinetic_energy(&self) -> Real {
        (0..self.len())
            .filter(|&i| self.active[i] && self.motion[i] == Motion::Dynamic)
            .map(|i| 0.5 * self.mass[i] * self.vel[i].norm2())
            .sum()
    }

    /// Total momentum sum m v over active dynamic particles (kg m/s).
    pub fn momentum(&self) -> Vec2 {
        let mut s = Vec2::ZERO;
        for i in 0..self.len() {
            if self.active[i] && self.motion[i] == Motion::Dynamic {
                s += self.vel[i] * self.mass[i];
            }
        }
        s
    }

    /// Bytes held by the particle arrays (lengths, not capacities).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let n = self.len();
        n * (4 * size_of::<Vec2>()
            + 4 * size_of::<Real>()
            + size_of::<Motion>()
            + 2 * size_of::<bool>()
            + size_of::<Group>())
    }

    /// Largest radius over active particles (m), 0 when none.
    pub fn max_radius(&self) -> Real {
        (0..self.len()).filter(|&i| self.active[i]).map(|i| self.radius[i]).fold(0.0, Real::max)
    }
}
