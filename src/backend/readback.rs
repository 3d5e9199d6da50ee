//! The host's side of a device run around the device's part: the batch as planned on the
//! host ([`BatchPlan`], made by `gpu_batch::plan`), what comes back from the device or its
//! host emulation ([`Readback`]), and each sample written back into its compression as
//! `LoadingPhase::run` would have left it ([`finish`]: the particles, the pair histories,
//! the records, the breaks in the CPU's order, the clock re-accumulated as the CPU does,
//! the stop and, for a sample the watchdog stopped, its last good curve).

use super::batch::{
    self, BreakEvent, DeviceRecord, HostBatch, SampleState, ERR_EVENT_CAPACITY, ERR_NEIGHBOR_CAPACITY, ERR_NONFINITE,
    ERR_RECORD_CAPACITY, ERR_UNSTABLE, STOP_EPS_MAX, STOP_ERROR, STOP_MAX_STEPS, STOP_SOFTENED,
};
use super::error::CudaError;
use crate::physics::law::{BreakMode, PairState};
use crate::physics::math::{Real, Vec2};
use crate::protocol::EngineFailure;
use crate::protocol::{LoadingPhase, Record, RunError};

/// The host side of a batch run before the device takes over: every compression's
/// loop-top test and first half step done (the CPU's own code), the batch built.
pub struct BatchPlan {
    /// Per compression handed to `plan`: its result when it did not go to the device.
    pub(crate) results: Vec<Option<Result<LoadingPhase, RunError>>>,
    /// Those that went: index, compression, and its step and time at the start.
    pub(crate) running: Vec<(usize, LoadingPhase, u64, Real)>,
    /// The batch's arrays (None when no compression is left to run).
    pub batch: Option<HostBatch>,
    /// Each step runs as the pair pass ([`super::gpu_batch::GpuOptions::pair_pass`], resolved).
    pub pair_pass: bool,
}

/// What a run reads back from the device (or the host emulation) at its end.
pub struct Readback {
    /// Sample bookkeeping.
    pub state: Vec<SampleState>,
    /// Snapshot positions, velocities, accelerations, contact forces.
    pub snap: [Vec<Vec2>; 4],
    /// Positions at the last build.
    pub ref_pos: Vec<Vec2>,
    /// Neighbour counts, splits, lists, bond ids.
    pub lists: [Vec<u32>; 4],
    /// Both pair-history buffers.
    pub hist: [Vec<PairState>; 2],
    /// Records.
    pub records: Vec<DeviceRecord>,
    /// Break events.
    pub events: Vec<BreakEvent>,
}

impl Readback {
    /// Nothing read back (no compression went to the device).
    pub fn empty() -> Readback {
        Readback {
            state: Vec::new(),
            snap: Default::default(),
            ref_pos: Vec::new(),
            lists: Default::default(),
            hist: Default::default(),
            records: Vec::new(),
            events: Vec::new(),
        }
    }
}

/// The last part of a run on the host: each sample's readback written into its
/// compression ([`LoadingPhase`] as `LoadingPhase::run` leaves it), one result per
/// compression handed to [`super::gpu_batch::plan`], in order.
pub fn finish(plan: BatchPlan, rb: Readback) -> Vec<Result<LoadingPhase, RunError>> {
    let BatchPlan { mut results, running, batch, .. } = plan;
    if let Some(mut hb) = batch {
        hb.state = rb.state;
        let [pos, vel, acc, force] = rb.snap;
        hb.pos = pos;
        hb.vel = vel;
        hb.ref_pos = rb.ref_pos;
        let [count, split, nb_j, bond_id] = rb.lists;
        hb.nb_count = count;
        hb.nb_split = split;
        hb.nb_j = nb_j;
        hb.bond_id = bond_id;
        for (s, (k, c, step0, time0)) in running.into_iter().enumerate() {
            let r = assemble(&hb, s, c, step0, time0, &rb.hist, &acc, &force, &rb.records, &rb.events);
            results[k] = Some(r);
        }
    }
    results.into_iter().map(|r| r.expect("every sample has a result")).collect()
}

/// Writes sample `s` of a finished device run back into its compression.
#[allow(clippy::too_many_arguments)]
fn assemble(
    hb: &HostBatch,
    s: usize,
    mut c: LoadingPhase,
    step0: u64,
    time0: Real,
    hist: &[Vec<PairState>; 2],
    acc: &[Vec2],
    force: &[Vec2],
    records: &[DeviceRecord],
    events: &[BreakEvent],
) -> Result<LoadingPhase, RunError> {
    let sp = &hb.params[s];
    let st = &hb.state[s];
    let (p0, p1) = (sp.p0 as usize, sp.p1 as usize);
    let tau = c.system.params.dt;
    // Times of steps by the CPU's own accumulation (time += tau each step), so that the
    // times of the records and breaks are the CPU's bit for bit.
    let time_at = {
        let mut marks: Vec<u64> =
            records[sp.rec_offset as usize..][..st.n_records as usize].iter().map(|r| r.step).collect();
        let evs = &events[sp.ev_offset as usize..][..(st.n_events.min(sp.ev_capacity)) as usize];
        marks.extend(evs.iter().map(|e| e.step));
        marks.push(st.step);
        marks.sort_unstable();
        marks.dedup();
        let mut out = std::collections::HashMap::with_capacity(marks.len());
        // begin_step already advanced the host's clock by the first step.
        let mut t = time0;
        let mut k = 0u64;
        for &m in &marks {
            while k < m {
                t += tau;
                k += 1;
            }
            out.insert(m, t);
        }
        out
    };
    // The device step (relative) of the last good record of a sample the watchdog
    // stopped: the record before the failing one (0: the start).
    let unstable_cut = (st.stop == STOP_ERROR && st.error == ERR_UNSTABLE).then(|| {
        let recs = &records[sp.rec_offset as usize..][..st.n_records as usize];
        recs.len().checked_sub(2).map_or(0, |k| recs[k].step)
    });
    // The system at the stop.
    {
        let sys = &mut c.system;
        let p = &mut sys.particles;
        p.pos.copy_from_slice(&hb.pos[p0..p1]);
        p.vel.copy_from_slice(&hb.vel[p0..p1]);
        p.acc.copy_from_slice(&acc[p0..p1]);
        p.contact_force.copy_from_slice(&force[p0..p1]);
        let pairs = batch::pairs_of(hb, s, &hist[st.final_par as usize & 1]);
        let n = p.len();
        sys.neighbors.set_pairs(pairs, n);
        sys.neighbors.ref_pos.copy_from_slice(&hb.ref_pos[p0..p1]);
        sys.neighbors.builds += st.builds as u64;
        sys.neighbors.lost_bonds += st.lost_bonds as u64;
        sys.step = step0 + st.step;
        sys.time = time_at[&st.step];
        sys.recompute_pair_forces();
        // Breaks in the CPU's order: by step, then by pair. A sample stopped by the
        // watchdog keeps the curve up to the record before the failing one (below), and
        // so the breaks up to that record: the CPU's last good state has those.
        let mut evs: Vec<BreakEvent> =
            events[sp.ev_offset as usize..][..(st.n_events.min(sp.ev_capacity)) as usize].to_vec();
        if let Some(cut) = unstable_cut {
            evs.retain(|e| e.step <= cut);
        }
        evs.sort_by_key(|e| (e.step, e.i, e.j));
        for e in &evs {
            let mode = if e.mode == 1 { BreakMode::Tension } else { BreakMode::Shear };
            sys.bonds.record_break(e.bond, mode, step0 + e.step, time_at[&e.step], e.mid, e.strain);
        }
        sys.current_strain = evs.last().map(|e| e.strain).unwrap_or(sys.current_strain);
    }
    let n_bonds = c.system.bonds.bonds.len();
    for r in &records[sp.rec_offset as usize..][..st.n_records as usize] {
        let broken = (r.broken_tension + r.broken_shear) as usize;
        c.records.push(Record {
            eps_yy: r.eps_yy,
            sigma_yy_contacts_pa: r.sigma_yy,
            sigma_yy_wall_pa: r.sigma_wall,
            sigma_yy_bottom_wall_pa: r.sigma_bottom,
            sigma_xx_contacts_pa: r.sigma_xx,
            sigma_xy_contacts_pa: r.sigma_xy,
            bonds_intact: n_bonds - broken,
            broken_tension: r.broken_tension as usize,
            broken_shear: r.broken_shear as usize,
            kinetic_energy_j: r.kinetic_energy,
            step: step0 + r.step,
            time_s: time_at[&r.step],
        });
    }
    c.steps.compression += st.step;
    c.peak = st.peak;
    c.below_since = if st.has_below != 0 { Some(st.below_since) } else { None };
    c.done = st.stop == STOP_EPS_MAX || st.stop == STOP_SOFTENED;
    match st.stop {
        STOP_EPS_MAX | STOP_SOFTENED | STOP_MAX_STEPS => Ok(c),
        STOP_ERROR if st.error == ERR_UNSTABLE => {
            // The device checks at every record (the CPU every `watchdog.check_every`
            // steps): the failing record is the last one stored. The symptom is named by
            // the CPU's watchdog on the state at that record.
            let mut dog = c.plan.watchdog.clone();
            dog.mark_checked();
            let what = match dog.check(&c.system) {
                Err(what) => what,
                Ok(()) => crate::physics::watchdog::Instability {
                    symptom: crate::physics::watchdog::Symptom::Runaway {
                        rms_speed: records[sp.rec_offset as usize..][..st.n_records as usize]
                            .last()
                            .map_or(0.0, |r| r.rms_speed),
                        growth: 1.0,
                    },
                    step: c.system.step,
                    cause: "a record exceeded the watchdog's overlap or rms-speed threshold on the GPU".to_string(),
                    validity_limit: false,
                },
            };
            // The last good state: the curve, the breaks and the step count up to the
            // record before the failing one, as the CPU's last good state has them (the
            // particles, pairs, system.step and system.time stay those of the failing
            // record: the device keeps no earlier snapshot; so it is never checkpointed,
            // RunError::Unstable).
            c.records.pop();
            let cut = unstable_cut.unwrap_or(0);
            c.steps.compression -= st.step - cut;
            c.done = false;
            Err(RunError::Unstable { what, last_good: Some(Box::new(c)) })
        }
        STOP_ERROR => Err(RunError::Gpu(EngineFailure::new(match st.error {
            ERR_NEIGHBOR_CAPACITY => CudaError::NeighbourCapacity { neighbours: st.error_detail, slots: hb.m },
            ERR_NONFINITE => CudaError::NonFinitePosition,
            ERR_RECORD_CAPACITY => CudaError::RecordCapacity { records: sp.rec_capacity },
            ERR_EVENT_CAPACITY => CudaError::EventCapacity,
            e => CudaError::DeviceCode(e),
        }))),
        _ => Err(RunError::Gpu(EngineFailure::new(CudaError::LaunchBudget { steps: st.step }))),
    }
}
