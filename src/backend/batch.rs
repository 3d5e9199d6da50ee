//! The host side of the GPU step pipeline: the `#[repr(C)]` twins of the structs of
//! `kernels/batch.cuh`, and the conversion of compressions in progress
//! ([`LoadingPhase`]) into one batch of flat arrays and back.
//!
//! Nothing here calls CUDA, so the conversions are tested on any machine: a batch built
//! from a system and read back without stepping gives the system again
//! (`round_trip_keeps_the_system` below).
//!
//! # Layout of a batch
//!
//! Sample s owns the particles `[p0, p1)` (global indices; the system's particle k is
//! `p0 + k`), the neighbour slots `[p0 M, p1 M)`, `2 (cell_capacity + 1)` cell counters
//! from `2 cell_offset`, `rec_capacity` records from `rec_offset` and `ev_capacity` break
//! events from `ev_offset`. The k-th neighbour of particle i is in slot
//! [`slot_index`]`(p0, p1, M, i, k) = p0 M + k (p1 - p0) + (i - p0)`: within a sample the
//! slots are slot-major, so the threads of a warp (consecutive particles) read one row k
//! of consecutive slots together (coalesced loads of lists and histories). Particle i's
//! `nb_count[i]` neighbours are ascending, the first `nb_split[i]` of them below i. The
//! history of the pair (i, j), i < j, lives in i's slot of j (its *canonical* slot). Each
//! slot's `nb_twin` is the slot of the same pair in the other end's list: j's slot of i
//! holds the canonical slot, and the canonical slot holds j's slot of i (where the pair
//! pass's `bdem_pairs` stores the pair's force a second time, so that `bdem_gather` reads
//! only i's own slots).

use crate::physics::law::{ContactParams, PairState};
use crate::physics::math::{Real, Vec2};
use crate::physics::neighbor::{Pair, PairClass, NO_BOND};
use crate::physics::particles::{Group, Motion};
use crate::protocol::LoadingPhase;

/// Particle flag: integrated with eq. (2) (else prescribed: a wall).
pub const FLAG_DYNAMIC: u32 = 1;
/// Particle flag: a material particle (can hold bonds).
pub const FLAG_BONDABLE: u32 = 2;
/// Particle flag: takes part in the simulation.
pub const FLAG_ACTIVE: u32 = 4;
/// Particle flag: group Material (enters the stress and the kinetic energy).
pub const FLAG_MATERIAL: u32 = 8;
/// Particle flag: group Top (enters the wall force).
pub const FLAG_TOP: u32 = 16;
/// Particle flag: group Bottom (enters the bottom wall's force, the quasi-static indicator).
pub const FLAG_BOTTOM: u32 = 32;

/// `SampleState::stop`: still running.
pub const STOP_RUNNING: u32 = 0;
/// `SampleState::stop`: eps_yy reached eps_max.
pub const STOP_EPS_MAX: u32 = 1;
/// `SampleState::stop`: the early stop after the peak.
pub const STOP_SOFTENED: u32 = 2;
/// `SampleState::stop`: the step budget `max_steps` is spent.
pub const STOP_MAX_STEPS: u32 = 3;
/// `SampleState::stop`: an error (see `SampleState::error`).
pub const STOP_ERROR: u32 = 4;

/// `SampleState::error`: none.
pub const ERR_NONE: u32 = 0;
/// `SampleState::error`: a particle has more neighbours than the M slots.
pub const ERR_NEIGHBOR_CAPACITY: u32 = 1;
/// `SampleState::error`: a particle's position is not finite (found by the grid's
/// bounding box, kernels/grid_sort.cuh; a box too large for the cells reserved is binned
/// into a window instead).
pub const ERR_NONFINITE: u32 = 2;
/// `SampleState::error`: more records than reserved.
pub const ERR_RECORD_CAPACITY: u32 = 3;
/// `SampleState::error`: a record failed the watchdog thresholds.
pub const ERR_UNSTABLE: u32 = 4;
/// `SampleState::error`: more break events than bonds (cannot happen).
pub const ERR_EVENT_CAPACITY: u32 = 5;

/// Largest number of neighbour slots per particle the rebuild kernel can hold
/// (`BDEM_MAX_SLOTS` in `kernels/neighbor_list.cuh`).
pub const MAX_SLOTS: usize = 64;

/// Doubles of record terms per particle (`BDEM_CONTRIB`).
pub const CONTRIB: usize = 8;

/// Parameters of one sample (`SampleParams` of `kernels/batch.cuh`, 288 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleParams {
    /// Laws: `[0]` material-material, `[1]` material-wall.
    pub law: [ContactParams; 2],
    /// Gravity g (m/s^2).
    pub gravity: Vec2,
    /// Time step tau (s).
    pub dt: Real,
    /// (skin/2)^2 (m^2): the rebuild criterion.
    pub half_skin2: Real,
    /// d_crit + skin (m).
    pub reach_skin: Real,
    /// Cell side 2 R_max + d_crit + skin (m).
    pub cell_side: Real,
    /// h0 (m).
    pub h0: Real,
    /// Wall-particle radius r_w (m).
    pub wall_radius: Real,
    /// y of the bottom row (m).
    pub y_bottom: Real,
    /// Inner width w (m): centres the cell grid's window.
    pub width: Real,
    /// The length the platen forces are spread over in the records' stresses, F / (L t)
    /// (m): the loading plan's span ([`crate::protocol::LoadingPlan::span_m`], w for the
    /// uniaxial test, D for the diametral test).
    pub span: Real,
    /// Thickness t (m).
    pub thickness: Real,
    /// eps_max (-).
    pub eps_max: Real,
    /// Early-stop fraction of the peak (-).
    pub stop_fraction: Real,
    /// Early-stop strain window (-).
    pub stop_window: Real,
    /// Largest overlap allowed at a record (m).
    pub max_overlap: Real,
    /// Largest rms speed allowed at a record (m/s).
    pub max_rms: Real,
    /// alpha of Cundall's local damping (-; `damping.model = "local"`, else 0 and the
    /// viscous coefficients of `Batch::damping` apply).
    pub local_alpha: Real,
    /// Steps between records.
    pub interval: u64,
    /// Steps at most in this run.
    pub max_steps: u64,
    /// First particle.
    pub p0: u32,
    /// One past the last particle.
    pub p1: u32,
    /// A top-row particle (global index).
    pub top: u32,
    /// First record slot.
    pub rec_offset: u32,
    /// Record slots.
    pub rec_capacity: u32,
    /// First break-event slot.
    pub ev_offset: u32,
    /// Break-event slots.
    pub ev_capacity: u32,
    /// First cell (the counters start at 2 x this).
    pub cell_offset: u32,
    /// Cells at most.
    pub cell_capacity: u32,
    /// 1: the early stop uses the wall stress.
    pub stress_wall: u32,
    /// Bonds formed.
    pub n_bonds: u32,
    /// Active dynamic particles.
    pub n_dynamic: u32,
}

/// Bookkeeping of one sample (`SampleState`, 96 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampleState {
    /// LoadingPhase steps done on the device.
    pub step: u64,
    /// Largest squared displacement since the build after the last drift, as f64 bits.
    pub disp2_bits: u64,
    /// Highest stress of the records (Pa).
    pub peak: Real,
    /// Strain since which the stress is below the stop level.
    pub below_since: Real,
    /// y of the top row before the next drift, by buffer parity (m).
    pub y_top_pre: [Real; 2],
    /// 1 when `below_since` is set.
    pub has_below: u32,
    /// `STOP_*`.
    pub stop: u32,
    /// `ERR_*`.
    pub error: u32,
    /// The state buffer with the pair history at the stop.
    pub final_par: u32,
    /// Records written.
    pub n_records: u32,
    /// Break events written.
    pub n_events: u32,
    /// Bonds broken in tension, in total.
    pub broken_tension: u32,
    /// Bonds broken in shear, in total.
    pub broken_shear: u32,
    /// Neighbour builds on the device.
    pub builds: u32,
    /// Intact bonds dropped by a rebuild (must stay 0).
    pub lost_bonds: u32,
    /// The count behind `error` (e.g. the neighbours wanted).
    pub error_detail: u32,
    /// Padding.
    pub _pad: u32,
}

/// One record as the device writes it (`DeviceRecord`, 88 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeviceRecord {
    /// eps_yy (-).
    pub eps_yy: Real,
    /// P&C sigma_yy (Pa).
    pub sigma_yy: Real,
    /// Top-row stress (Pa).
    pub sigma_wall: Real,
    /// P&C sigma_xx (Pa).
    pub sigma_xx: Real,
    /// P&C sigma_xy (Pa).
    pub sigma_xy: Real,
    /// Kinetic energy of the material (J).
    pub kinetic_energy: Real,
    /// rms speed of the dynamic particles (m/s).
    pub rms_speed: Real,
    /// Largest overlap (m).
    pub max_overlap: Real,
    /// Bottom-row stress -F_y / (w t) (Pa).
    pub sigma_bottom: Real,
    /// Device steps done.
    pub step: u64,
    /// Bonds broken in tension, in total.
    pub broken_tension: u32,
    /// Bonds broken in shear, in total.
    pub broken_shear: u32,
}

/// A bond break as the device records it (`BreakEvent`, 48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BreakEvent {
    /// Device step (1-based).
    pub step: u64,
    /// Lower particle (global).
    pub i: u32,
    /// Upper particle (global).
    pub j: u32,
    /// Bond id in the sample's bond list.
    pub bond: u32,
    /// 1 tension, 2 shear.
    pub mode: u32,
    /// Midpoint of the centres (m).
    pub mid: Vec2,
    /// eps_yy before the step's drift.
    pub strain: Real,
}

/// Device addresses of every array of a batch (`Batch`, 296 bytes), passed by value to
/// each kernel. The field order is the CUDA struct's.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatchPointers {
    /// `SampleParams[B]`.
    pub sp: u64,
    /// `SampleState[B]`.
    pub st: u64,
    /// u32 sample of each particle.
    pub sample_of: u64,
    /// u32 flags.
    pub flags: u64,
    /// f64 radius.
    pub radius: u64,
    /// f64 mass.
    pub mass: u64,
    /// f64 1/mass.
    pub inv_mass: u64,
    /// f64 damping coefficient.
    pub damping: u64,
    /// Vec2 positions, two buffers.
    pub pos: [u64; 2],
    /// Vec2 velocities, two buffers.
    pub vel: [u64; 2],
    /// Vec2 positions at the last build.
    pub ref_pos: u64,
    /// u32 neighbour counts.
    pub nb_count: u64,
    /// u32 neighbours below.
    pub nb_split: u64,
    /// u32 neighbours, M per particle.
    pub nb_j: u64,
    /// u32 slot of the same pair in the other end's list.
    pub nb_twin: u64,
    /// u32 bond ids.
    pub bond_id: u64,
    /// PairState, two buffers.
    pub state: [u64; 2],
    /// Rebuild scratch.
    pub new_count: u64,
    /// Rebuild scratch.
    pub new_split: u64,
    /// Rebuild scratch.
    pub new_j: u64,
    /// Rebuild scratch.
    pub new_bond: u64,
    /// Rebuild scratch.
    pub new_state: u64,
    /// Cell counters.
    pub cell_count: u64,
    /// Particles by cell.
    pub cell_members: u64,
    /// Snapshot positions.
    pub snap_pos: u64,
    /// Snapshot velocities.
    pub snap_vel: u64,
    /// Snapshot accelerations.
    pub snap_acc: u64,
    /// Snapshot contact forces.
    pub snap_force: u64,
    /// Record terms.
    pub contrib: u64,
    /// Records.
    pub records: u64,
    /// Break events.
    pub events: u64,
    /// Vec2 force of the pair of each canonical slot, and with twin stores
    /// (`BDEM_PAIRS_TWIN=1`; the default is 0) also of its twin slot (the pair pass only).
    pub pair_force: u64,
    /// [`PairGeom`] of the pair of each canonical slot (and its twin, as `pair_force`) at a
    /// record step (the pair pass only).
    pub pair_geom: u64,
    /// Particles in the batch.
    pub n_particles: u32,
    /// Neighbour slots per particle M.
    pub m: u32,
}

/// The normal and overlap of a pair at a record step, as `bdem_pairs` stores them in the
/// pair's canonical slot (and, with twin stores, its twin) for `bdem_gather` (the pair pass
/// of kernels/step.cu).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairGeom {
    /// Unit normal from the upper to the lower end of the pair.
    pub normal: Vec2,
    /// Overlap R_i + R_j - |d| (m).
    pub delta: Real,
}

/// Sizes in bytes of the structs shared with `kernels/batch.cuh`, as (name, size); the
/// header's static_asserts state the same numbers (tests/kernel_layout.rs).
pub fn batch_layout() -> Vec<(&'static str, usize)> {
    use std::mem::size_of;
    vec![
        ("SampleParams", size_of::<SampleParams>()),
        ("SampleState", size_of::<SampleState>()),
        ("DeviceRecord", size_of::<DeviceRecord>()),
        ("BreakEvent", size_of::<BreakEvent>()),
        ("PairGeom", size_of::<PairGeom>()),
        ("Batch", size_of::<BatchPointers>()),
    ]
}

/// One batch on the host: every per-particle and per-slot array of every sample.
#[derive(Clone, Debug, Default)]
pub struct HostBatch {
    /// Parameters per sample.
    pub params: Vec<SampleParams>,
    /// Bookkeeping per sample.
    pub state: Vec<SampleState>,
    /// Sample of each particle.
    pub sample_of: Vec<u32>,
    /// Flags of each particle.
    pub flags: Vec<u32>,
    /// Radii (m).
    pub radius: Vec<Real>,
    /// Masses (kg).
    pub mass: Vec<Real>,
    /// Inverse masses (1/kg).
    pub inv_mass: Vec<Real>,
    /// Damping coefficients (kg/s).
    pub damping: Vec<Real>,
    /// Positions (m).
    pub pos: Vec<Vec2>,
    /// Velocities (m/s).
    pub vel: Vec<Vec2>,
    /// Positions at the last build (m).
    pub ref_pos: Vec<Vec2>,
    /// Neighbour counts.
    pub nb_count: Vec<u32>,
    /// Neighbours below.
    pub nb_split: Vec<u32>,
    /// Neighbours (M per particle).
    pub nb_j: Vec<u32>,
    /// The slot of the same pair in the other end's list (for j < i the canonical slot,
    /// for j > i the slot of i in j's list).
    pub nb_twin: Vec<u32>,
    /// Bond ids of canonical slots.
    pub bond_id: Vec<u32>,
    /// Pair history of canonical slots.
    pub pair_state: Vec<PairState>,
    /// Neighbour slots per particle.
    pub m: u32,
    /// Cells of all samples.
    pub cells: usize,
    /// Records of all samples.
    pub records: usize,
    /// Break events of all samples.
    pub events: usize,
}

// Declared with the backend's other errors (a leaf module that RunError can name).
pub use super::error::BatchError;

/// Neighbour slots per particle for lists with at most `max_count` entries: room for the
/// list to grow by 8 (and at least 24), a multiple of 8.
pub fn slots_for(max_count: usize) -> usize {
    (max_count + 8).max(24).div_ceil(8) * 8
}

/// Particle flags of particle k of a system.
fn flags_of(c: &LoadingPhase, k: usize) -> u32 {
    let p = &c.system.particles;
    let mut f = 0;
    if p.motion[k] == Motion::Dynamic {
        f |= FLAG_DYNAMIC;
    }
    if p.bondable[k] {
        f |= FLAG_BONDABLE;
    }
    if p.active[k] {
        f |= FLAG_ACTIVE;
    }
    if p.group[k] == Group::Material {
        f |= FLAG_MATERIAL;
    }
    if p.group[k] == Group::Top {
        f |= FLAG_TOP;
    }
    if p.group[k] == Group::Bottom {
        f |= FLAG_BOTTOM;
    }
    f
}

/// Cells reserved for a sample: its box of active particles, four times as wide and twice
/// as high plus a margin (an unconfined sample spreads sideways after failure). Particles
/// thrown farther (free flight under local damping) do not stop the run: the grid then
/// covers a window of this size over the sample's box and bins them into its border
/// cells (kernels/grid_sort.cuh `bdem_grid_window`), which finds the same pairs.
fn cell_capacity(c: &LoadingPhase, side: Real) -> usize {
    let p = &c.system.particles;
    let (mut x0, mut y0, mut x1, mut y1) = (Real::INFINITY, Real::INFINITY, Real::NEG_INFINITY, Real::NEG_INFINITY);
    for k in 0..p.len() {
        if p.active[k] {
            x0 = x0.min(p.pos[k].x);
            y0 = y0.min(p.pos[k].y);
            x1 = x1.max(p.pos[k].x);
            y1 = y1.max(p.pos[k].y);
        }
    }
    let nx = ((x1 - x0) / side).floor().max(0.0) as usize + 1;
    let ny = ((y1 - y0) / side).floor().max(0.0) as usize + 1;
    (4 * nx + 8) * (2 * ny + 8)
}

/// What the device run of one sample needs from the host besides its arrays.
#[derive(Clone, Copy, Debug)]
pub struct SampleSetup {
    /// Early-stop fraction, window and eps_max of the deck.
    pub eps_max: Real,
    /// See `eps_max`.
    pub stop_fraction: Real,
    /// See `eps_max`.
    pub stop_window: Real,
    /// 1 when the deck's stress source is the wall.
    pub stress_wall: bool,
    /// Thickness t (m).
    pub thickness: Real,
    /// Watchdog limits: overlap (m) and rms speed (m/s).
    pub limits: (Real, Real),
    /// Steps at most (u64::MAX: until the stop).
    pub max_steps: u64,
    /// Records reserved.
    pub rec_capacity: usize,
    /// y of the top row before the first step's drift (m).
    pub y_top_pre: Real,
}

/// Slot of the k-th neighbour of particle `i` (global index) of the sample that owns the
/// particles `[p0, p1)`, with `m` slots per particle: `p0 m + k (p1 - p0) + (i - p0)`
/// (kernels/batch.cuh `bdem_slot_first`, `bdem_slot_stride`). The sample's slots are `[p0 m, p1 m)`, row k of them
/// (the k-th neighbours of all its particles) contiguous.
pub fn slot_index(p0: usize, p1: usize, m: usize, i: usize, k: usize) -> usize {
    debug_assert!(p0 <= i && i < p1 && k < m);
    p0 * m + k * (p1 - p0) + (i - p0)
}

/// Builds one batch from compressions whose first step has begun on the host
/// ([`crate::physics::system::System::begin_step`]: drifted, list rebuilt if due, force evaluation
/// pending).
pub fn build(comps: &[&LoadingPhase], setups: &[SampleSetup]) -> Result<HostBatch, BatchError> {
    assert_eq!(comps.len(), setups.len());
    let lists: Vec<Vec<Vec<(u32, usize)>>> = comps.iter().map(|c| c.system.neighbors.full_lists()).collect();
    let max_count = lists.iter().flat_map(|l| l.iter().map(Vec::len)).max().unwrap_or(0);
    let m = slots_for(max_count);
    if m > MAX_SLOTS {
        return Err(BatchError::TooManyNeighbours(max_count));
    }
    let total: usize = comps.iter().map(|c| c.system.particles.len()).sum();
    if total.checked_mul(m).is_none_or(|s| s >= u32::MAX as usize) {
        return Err(BatchError::TooLarge(total * m));
    }
    let mut b = HostBatch { m: m as u32, ..Default::default() };
    b.nb_j = vec![0; total * m];
    b.nb_twin = vec![0; total * m];
    b.bond_id = vec![NO_BOND; total * m];
    b.pair_state = vec![PairState::default(); total * m];
    let mut p0 = 0usize;
    for (s, (c, setup)) in comps.iter().zip(setups).enumerate() {
        let sys = &c.system;
        let p = &sys.particles;
        let n = p.len();
        let list = &lists[s];
        for k in 0..n {
            b.sample_of.push(s as u32);
            b.flags.push(flags_of(c, k));
            b.radius.push(p.radius[k]);
            b.mass.push(p.mass[k]);
            b.inv_mass.push(p.inv_mass[k]);
            b.damping.push(p.damping[k]);
            b.pos.push(p.pos[k]);
            b.vel.push(p.vel[k]);
            b.ref_pos.push(sys.neighbors.ref_pos[k]);
            let l = &list[k];
            let split = l.iter().take_while(|e| (e.0 as usize) < k).count();
            b.nb_count.push(l.len() as u32);
            b.nb_split.push(split as u32);
            let p1 = p0 + n;
            for (slot, &(j, q)) in l.iter().enumerate() {
                let at_slot = slot_index(p0, p1, m, p0 + k, slot);
                b.nb_j[at_slot] = p0 as u32 + j;
                if slot >= split {
                    let pr = &sys.neighbors.pairs[q];
                    b.pair_state[at_slot] = pr.state;
                    b.bond_id[at_slot] = pr.bond;
                } else {
                    let lj = &list[j as usize];
                    let at = lj.binary_search_by_key(&(k as u32), |e| e.0).expect("the full list is symmetric");
                    let canon = slot_index(p0, p1, m, p0 + j as usize, at);
                    b.nb_twin[at_slot] = canon as u32;
                    b.nb_twin[canon] = at_slot as u32;
                }
            }
        }
        let skin = sys.neighbors.skin;
        let half_skin = 0.5 * skin;
        let side = sys.neighbors.cell_side(p);
        let cells = cell_capacity(c, side);
        let n_dynamic = (0..n).filter(|&k| p.active[k] && p.motion[k] == Motion::Dynamic).count();
        let ev = sys.bonds.intact();
        b.params.push(SampleParams {
            law: [sys.params.material, sys.params.wall],
            gravity: sys.params.gravity,
            dt: sys.params.dt,
            half_skin2: half_skin * half_skin,
            reach_skin: sys.neighbors.reach + skin,
            cell_side: side,
            h0: c.h0,
            wall_radius: c.walls.radius,
            y_bottom: p.pos[c.bottom].y,
            width: c.walls.width,
            span: c.plan.span_m,
            thickness: setup.thickness,
            eps_max: setup.eps_max,
            stop_fraction: setup.stop_fraction,
            stop_window: setup.stop_window,
            max_overlap: setup.limits.0,
            max_rms: setup.limits.1,
            local_alpha: sys.local_damping,
            interval: c.interval,
            max_steps: setup.max_steps,
            p0: p0 as u32,
            p1: (p0 + n) as u32,
            top: (p0 + c.top) as u32,
            rec_offset: b.records as u32,
            rec_capacity: setup.rec_capacity as u32,
            ev_offset: b.events as u32,
            ev_capacity: ev as u32,
            cell_offset: b.cells as u32,
            cell_capacity: cells as u32,
            stress_wall: u32::from(setup.stress_wall),
            n_bonds: sys.bonds.bonds.len() as u32,
            n_dynamic: n_dynamic as u32,
        });
        b.state.push(SampleState {
            peak: c.peak,
            below_since: c.below_since.unwrap_or(0.0),
            has_below: u32::from(c.below_since.is_some()),
            y_top_pre: [setup.y_top_pre, 0.0],
            broken_tension: sys.bonds.broken_tension as u32,
            broken_shear: sys.bonds.broken_shear as u32,
            ..Default::default()
        });
        b.records += setup.rec_capacity;
        b.events += ev;
        b.cells += cells + 1;
        p0 += n;
    }
    Ok(b)
}

/// The pair list of sample `s` read back from a batch's arrays: the pairs (i, j), i < j,
/// ordered by (i, j), with history `hist` (the state buffer of the sample's stop) and bond
/// ids, in the sample's own particle numbering.
pub fn pairs_of(b: &HostBatch, s: usize, hist: &[PairState]) -> Vec<Pair> {
    let sp = &b.params[s];
    let m = b.m as usize;
    let (p0, p1) = (sp.p0 as usize, sp.p1 as usize);
    let mut pairs = Vec::new();
    for i in p0..p1 {
        for slot in b.nb_split[i] as usize..b.nb_count[i] as usize {
            let at = slot_index(p0, p1, m, i, slot);
            let j = b.nb_j[at] as usize;
            let class = if b.flags[i] & FLAG_BONDABLE != 0 && b.flags[j] & FLAG_BONDABLE != 0 {
                PairClass::Material
            } else {
                PairClass::Wall
            };
            pairs.push(Pair {
                i: (i - sp.p0 as usize) as u32,
                j: (j - sp.p0 as usize) as u32,
                bond: b.bond_id[at],
                class: class as u32,
                state: hist[at],
            });
        }
    }
    pairs
}

#[cfg(test)]
mod tests;
