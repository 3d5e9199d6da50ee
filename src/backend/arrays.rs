//! A batch's arrays, written once over where they live: on a device ([`OnDevice`],
//! `CudaSlice`s on a stream) or in host memory ([`OnHost`], `Vec`s, for the host emulation
//! of `gpu_batch::run_on_host`), so that the arrays, their sizes and the kernels' pointer
//! block (`Batch` of kernels/batch.cuh) are the same in the device run and in the
//! emulation that tests it; and the `DeviceRepr` / `ValidAsZeroBits` promises of the
//! `#[repr(C)]` structs that cross to the device.

use super::batch::{self, BatchPointers, BreakEvent, DeviceRecord, HostBatch, PairGeom, SampleState, CONTRIB};
use super::error::CudaError;
use crate::physics::law::PairState;
use crate::physics::math::{Real, Vec2};
use cudarc::driver::{CudaSlice, CudaStream, DevicePtr, DeviceRepr, DriverError, ValidAsZeroBits};
use std::sync::Arc;

/// A failed driver call, named.
fn driver_err(call: &'static str) -> impl Fn(DriverError) -> CudaError {
    move |e| CudaError::driver(call, e)
}

// SAFETY: plain #[repr(C)] structs of f64/u64/u32 fields laid out as in kernels/batch.cuh
// (sizes checked by backend::batch tests); any bit pattern is valid.
unsafe impl DeviceRepr for batch::SampleParams {}
// SAFETY: as above.
unsafe impl DeviceRepr for SampleState {}
// SAFETY: as above.
unsafe impl DeviceRepr for DeviceRecord {}
// SAFETY: as above.
unsafe impl DeviceRepr for BreakEvent {}
// SAFETY: as above (device addresses as u64).
unsafe impl DeviceRepr for BatchPointers {}
// SAFETY: #[repr(C)] Vec2 and f64 (kernels/batch.cuh PairGeom, size checked).
unsafe impl DeviceRepr for PairGeom {}
// SAFETY: #[repr(C)] pair of f64 (kernels' vec2).
unsafe impl DeviceRepr for Vec2 {}
// SAFETY: all-zero bits are valid values of these structs.
unsafe impl ValidAsZeroBits for SampleState {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for DeviceRecord {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for BreakEvent {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for Vec2 {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for PairState {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for PairGeom {}

/// Where a batch's arrays live: on a device ([`OnDevice`], `CudaSlice`) or in host memory
/// ([`OnHost`], `Vec`, for the emulation of `run_on_host`). [`BatchArrays`] is written
/// once over either, so that the arrays, their sizes and the kernels' pointer block are
/// the same in the device run and in the emulation that tests it.
pub(crate) trait ArrayKind {
    /// An array of `T`.
    type Arr<T>;
    /// An array holding a copy of `v`.
    fn copy<T: DeviceRepr + Clone>(&self, v: &[T]) -> Result<Self::Arr<T>, CudaError>;
    /// An array of `n` zeros (`T::default()`, all zero bits for every type here).
    fn zeros<T: DeviceRepr + ValidAsZeroBits + Default + Clone>(&self, n: usize) -> Result<Self::Arr<T>, CudaError>;
    /// The address the kernels use.
    fn ptr<T>(&self, a: &mut Self::Arr<T>) -> u64;
    /// Size in bytes.
    fn bytes<T>(a: &Self::Arr<T>) -> usize;
}

/// Arrays on a device, allocated and filled through a stream.
pub(crate) struct OnDevice<'s>(pub(crate) &'s Arc<CudaStream>);

impl ArrayKind for OnDevice<'_> {
    type Arr<T> = CudaSlice<T>;
    fn copy<T: DeviceRepr + Clone>(&self, v: &[T]) -> Result<CudaSlice<T>, CudaError> {
        self.0.clone_htod(v).map_err(driver_err("uploading the batch"))
    }
    fn zeros<T: DeviceRepr + ValidAsZeroBits + Default + Clone>(&self, n: usize) -> Result<CudaSlice<T>, CudaError> {
        self.0.alloc_zeros(n).map_err(driver_err("allocating the batch"))
    }
    fn ptr<T>(&self, a: &mut CudaSlice<T>) -> u64 {
        let (ptr, _sync) = a.device_ptr(self.0);
        ptr
    }
    fn bytes<T>(a: &CudaSlice<T>) -> usize {
        a.num_bytes()
    }
}

/// Arrays in host memory (the emulation).
pub(crate) struct OnHost;

impl ArrayKind for OnHost {
    type Arr<T> = Vec<T>;
    fn copy<T: DeviceRepr + Clone>(&self, v: &[T]) -> Result<Vec<T>, CudaError> {
        Ok(v.to_vec())
    }
    fn zeros<T: DeviceRepr + ValidAsZeroBits + Default + Clone>(&self, n: usize) -> Result<Vec<T>, CudaError> {
        Ok(vec![T::default(); n])
    }
    fn ptr<T>(&self, a: &mut Vec<T>) -> u64 {
        a.as_mut_ptr() as u64
    }
    fn bytes<T>(a: &Vec<T>) -> usize {
        std::mem::size_of_val(a.as_slice())
    }
}

/// Every array of a batch, field for field the `Batch` of kernels/batch.cuh (kept alive
/// while the kernels run).
pub(crate) struct BatchArrays<K: ArrayKind> {
    pub(crate) sp: K::Arr<batch::SampleParams>,
    pub(crate) st: K::Arr<SampleState>,
    pub(crate) sample_of: K::Arr<u32>,
    pub(crate) flags: K::Arr<u32>,
    pub(crate) radius: K::Arr<Real>,
    pub(crate) mass: K::Arr<Real>,
    pub(crate) inv_mass: K::Arr<Real>,
    pub(crate) damping: K::Arr<Real>,
    pub(crate) pos: [K::Arr<Vec2>; 2],
    pub(crate) vel: [K::Arr<Vec2>; 2],
    pub(crate) ref_pos: K::Arr<Vec2>,
    pub(crate) nb_count: K::Arr<u32>,
    pub(crate) nb_split: K::Arr<u32>,
    pub(crate) nb_j: K::Arr<u32>,
    pub(crate) nb_twin: K::Arr<u32>,
    pub(crate) bond_id: K::Arr<u32>,
    pub(crate) state: [K::Arr<PairState>; 2],
    pub(crate) new_count: K::Arr<u32>,
    pub(crate) new_split: K::Arr<u32>,
    pub(crate) new_j: K::Arr<u32>,
    pub(crate) new_bond: K::Arr<u32>,
    pub(crate) new_state: K::Arr<PairState>,
    pub(crate) cell_count: K::Arr<u32>,
    pub(crate) cell_members: K::Arr<u32>,
    /// Positions, velocities, accelerations, contact forces at the last record or stop.
    pub(crate) snap: [K::Arr<Vec2>; 4],
    pub(crate) contrib: K::Arr<Real>,
    pub(crate) records: K::Arr<DeviceRecord>,
    pub(crate) events: K::Arr<BreakEvent>,
    /// The pair pass's per-slot forces and record geometry (one element each when fused).
    pub(crate) pair_force: K::Arr<Vec2>,
    pub(crate) pair_geom: K::Arr<PairGeom>,
}

impl<K: ArrayKind> BatchArrays<K> {
    /// The arrays of host batch `b`: its contents, both buffers of the double-buffered
    /// ones from the same values, the rebuild's scratch, the record and event reserves,
    /// and with `pair_pass` the per-slot forces and geometry of the pair pass.
    pub(crate) fn new(k: &K, b: &HostBatch, pair_pass: bool) -> Result<Self, CudaError> {
        let n = b.sample_of.len();
        let slots = b.nb_j.len();
        let one = |v: usize| v.max(1);
        Ok(BatchArrays {
            sp: k.copy(&b.params)?,
            st: k.copy(&b.state)?,
            sample_of: k.copy(&b.sample_of)?,
            flags: k.copy(&b.flags)?,
            radius: k.copy(&b.radius)?,
            mass: k.copy(&b.mass)?,
            inv_mass: k.copy(&b.inv_mass)?,
            damping: k.copy(&b.damping)?,
            pos: [k.copy(&b.pos)?, k.copy(&b.pos)?],
            vel: [k.copy(&b.vel)?, k.copy(&b.vel)?],
            ref_pos: k.copy(&b.ref_pos)?,
            nb_count: k.copy(&b.nb_count)?,
            nb_split: k.copy(&b.nb_split)?,
            nb_j: k.copy(&b.nb_j)?,
            nb_twin: k.copy(&b.nb_twin)?,
            bond_id: k.copy(&b.bond_id)?,
            state: [k.copy(&b.pair_state)?, k.copy(&b.pair_state)?],
            new_count: k.zeros(n)?,
            new_split: k.zeros(n)?,
            new_j: k.zeros(slots)?,
            new_bond: k.zeros(slots)?,
            new_state: k.zeros(slots)?,
            cell_count: k.zeros(one(2 * b.cells))?,
            cell_members: k.zeros(n)?,
            snap: [k.copy(&b.pos)?, k.copy(&b.vel)?, k.zeros(n)?, k.zeros(n)?],
            contrib: k.zeros(n * CONTRIB)?,
            records: k.zeros(one(b.records))?,
            events: k.zeros(one(b.events))?,
            pair_force: k.zeros(if pair_pass { slots } else { 1 })?,
            pair_geom: k.zeros(if pair_pass { slots } else { 1 })?,
        })
    }

    /// Bytes of all the arrays.
    pub(crate) fn bytes(&self) -> usize {
        let pairs = |a: &[K::Arr<Vec2>]| a.iter().map(K::bytes).sum::<usize>();
        K::bytes(&self.sp)
            + K::bytes(&self.st)
            + K::bytes(&self.sample_of)
            + K::bytes(&self.flags)
            + K::bytes(&self.radius)
            + K::bytes(&self.mass)
            + K::bytes(&self.inv_mass)
            + K::bytes(&self.damping)
            + pairs(&self.pos)
            + pairs(&self.vel)
            + K::bytes(&self.ref_pos)
            + K::bytes(&self.nb_count)
            + K::bytes(&self.nb_split)
            + K::bytes(&self.nb_j)
            + K::bytes(&self.nb_twin)
            + K::bytes(&self.bond_id)
            + self.state.iter().map(K::bytes).sum::<usize>()
            + K::bytes(&self.new_count)
            + K::bytes(&self.new_split)
            + K::bytes(&self.new_j)
            + K::bytes(&self.new_bond)
            + K::bytes(&self.new_state)
            + K::bytes(&self.cell_count)
            + K::bytes(&self.cell_members)
            + pairs(&self.snap)
            + K::bytes(&self.contrib)
            + K::bytes(&self.records)
            + K::bytes(&self.events)
            + K::bytes(&self.pair_force)
            + K::bytes(&self.pair_geom)
    }

    /// The kernels' pointer block (`Batch`).
    pub(crate) fn pointers(&mut self, k: &K, n: usize, m: u32) -> BatchPointers {
        let [snap_pos, snap_vel, snap_acc, snap_force] = &mut self.snap;
        BatchPointers {
            sp: k.ptr(&mut self.sp),
            st: k.ptr(&mut self.st),
            sample_of: k.ptr(&mut self.sample_of),
            flags: k.ptr(&mut self.flags),
            radius: k.ptr(&mut self.radius),
            mass: k.ptr(&mut self.mass),
            inv_mass: k.ptr(&mut self.inv_mass),
            damping: k.ptr(&mut self.damping),
            pos: {
                let [a, b] = &mut self.pos;
                [k.ptr(a), k.ptr(b)]
            },
            vel: {
                let [a, b] = &mut self.vel;
                [k.ptr(a), k.ptr(b)]
            },
            ref_pos: k.ptr(&mut self.ref_pos),
            nb_count: k.ptr(&mut self.nb_count),
            nb_split: k.ptr(&mut self.nb_split),
            nb_j: k.ptr(&mut self.nb_j),
            nb_twin: k.ptr(&mut self.nb_twin),
            bond_id: k.ptr(&mut self.bond_id),
            state: {
                let [a, b] = &mut self.state;
                [k.ptr(a), k.ptr(b)]
            },
            new_count: k.ptr(&mut self.new_count),
            new_split: k.ptr(&mut self.new_split),
            new_j: k.ptr(&mut self.new_j),
            new_bond: k.ptr(&mut self.new_bond),
            new_state: k.ptr(&mut self.new_state),
            cell_count: k.ptr(&mut self.cell_count),
            cell_members: k.ptr(&mut self.cell_members),
            snap_pos: k.ptr(snap_pos),
            snap_vel: k.ptr(snap_vel),
            snap_acc: k.ptr(snap_acc),
            snap_force: k.ptr(snap_force),
            contrib: k.ptr(&mut self.contrib),
            records: k.ptr(&mut self.records),
            events: k.ptr(&mut self.events),
            pair_force: k.ptr(&mut self.pair_force),
            pair_geom: k.ptr(&mut self.pair_geom),
            n_particles: n as u32,
            m,
        }
    }
}
