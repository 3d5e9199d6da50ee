//! The plain `#[repr(C)]` structs that cross the host/device boundary besides
//! [`ContactParams`] and [`PairState`] (declared in [`crate::physics::law`]), and the layout
//! contract both sides check: [`ALL`] lists sizes and field offsets in bytes, and `kernels/law.cuh` states the same numbers as `static_assert`s (compared
//! line by line by `tests/kernel_layout.rs`).
//!
//! A module of its own, below both [`super`] and [`super::cuda`], so that the CUDA code
//! names these structs without depending on the module that chooses the backend.

use crate::physics::law::{BreakMode, ContactParams, PairOutcome, PairState};
use crate::physics::math::{Real, Vec2};

/// The inputs of one pair evaluation, as the kernel reads them (`PairInput` in
/// `kernels/law.cuh`; 56 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairInput {
    /// Centre offset d = r_i - r_j (m).
    pub d: Vec2,
    /// Relative velocity v_i - v_j (m/s), the half-step velocities.
    pub v_rel: Vec2,
    /// Sum of the radii R_i + R_j (m).
    pub radius_sum: Real,
    /// Time step tau (s); 0 evaluates the force without advancing the spring.
    pub tau: Real,
    /// Index of the pair's parameter set in the [`ContactParams`] table passed alongside.
    pub param: u32,
    /// Padding to a multiple of 8 bytes (always 0).
    pub _pad: u32,
}

/// [`KernelPairOutcome::broke`]: no bond broke.
pub const BROKE_NONE: i32 = 0;
/// [`KernelPairOutcome::broke`]: the bond broke in tension ([`BreakMode::Tension`]).
pub const BROKE_TENSION: i32 = 1;
/// [`KernelPairOutcome::broke`]: the bond broke in shear ([`BreakMode::Shear`]).
pub const BROKE_SHEAR: i32 = 2;

/// [`PairOutcome`] in the `#[repr(C)]` form the kernel writes (`PairOutcome` in
/// `kernels/law.cuh`; 56 bytes): the break mode is an integer code instead of an
/// `Option<BreakMode>`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KernelPairOutcome {
    /// Force on i from j (N).
    pub force: Vec2,
    /// Normal force f_n (N), > 0 repulsive.
    pub f_n: Real,
    /// Overlap delta = R_i + R_j - |r_i - r_j| (m).
    pub delta: Real,
    /// Unit normal from j to i (zero for coincident centres).
    pub normal: Vec2,
    /// [`BROKE_NONE`], [`BROKE_TENSION`] or [`BROKE_SHEAR`].
    pub broke: i32,
    /// Padding (always 0).
    pub _pad: i32,
}

impl KernelPairOutcome {
    /// The break mode as the Rust law reports it (`None` for an unknown code as well).
    pub fn break_mode(&self) -> Option<BreakMode> {
        match self.broke {
            BROKE_TENSION => Some(BreakMode::Tension),
            BROKE_SHEAR => Some(BreakMode::Shear),
            _ => None,
        }
    }

    /// Converts to the Rust law's [`PairOutcome`].
    pub fn to_outcome(&self) -> PairOutcome {
        PairOutcome {
            force: self.force,
            f_n: self.f_n,
            delta: self.delta,
            normal: self.normal,
            broke: self.break_mode(),
        }
    }
}

impl From<PairOutcome> for KernelPairOutcome {
    fn from(o: PairOutcome) -> Self {
        KernelPairOutcome {
            force: o.force,
            f_n: o.f_n,
            delta: o.delta,
            normal: o.normal,
            broke: match o.broke {
                None => BROKE_NONE,
                Some(BreakMode::Tension) => BROKE_TENSION,
                Some(BreakMode::Shear) => BROKE_SHEAR,
            },
            _pad: 0,
        }
    }
}

// ---------------------------------------------------------------------------------------
// The layout table: sizes and field offsets (bytes) of the structs shared with
// `kernels/law.cuh`. The header asserts the same numbers with `static_assert`, so NVRTC
// checks the device side; `tests/kernel_layout.rs` checks the Rust side against this
// table and this table against the header's lines.
// ---------------------------------------------------------------------------------------

/// One struct of the contract: its name in `law.cuh`, its size and its fields.
#[derive(Clone, Copy, Debug)]
pub struct StructLayout {
    /// Name of the struct in `kernels/law.cuh`.
    pub name: &'static str,
    /// `sizeof` (bytes).
    pub size: usize,
    /// `alignof` (bytes).
    pub align: usize,
    /// Every field as (name, offset in bytes), in declaration order.
    pub fields: &'static [(&'static str, usize)],
}

/// `vec2` / [`crate::physics::math::Vec2`].
pub const VEC2: StructLayout = StructLayout { name: "vec2", size: 16, align: 8, fields: &[("x", 0), ("y", 8)] };

/// `ContactParams` / [`crate::physics::law::ContactParams`].
pub const CONTACT_PARAMS: StructLayout = StructLayout {
    name: "ContactParams",
    size: 48,
    align: 8,
    fields: &[("k_r", 0), ("k_a", 8), ("k_t", 16), ("d_crit", 24), ("mu", 32), ("rotation", 40), ("_pad", 44)],
};

/// `PairState` / [`crate::physics::law::PairState`].
pub const PAIR_STATE: StructLayout =
    StructLayout { name: "PairState", size: 24, align: 8, fields: &[("xi", 0), ("bonded", 16), ("_pad", 20)] };

/// `PairInput` / [`PairInput`].
pub const PAIR_INPUT: StructLayout = StructLayout {
    name: "PairInput",
    size: 56,
    align: 8,
    fields: &[("d", 0), ("v_rel", 16), ("radius_sum", 32), ("tau", 40), ("param", 48), ("_pad", 52)],
};

/// `PairOutcome` (device) / [`KernelPairOutcome`].
pub const PAIR_OUTCOME: StructLayout = StructLayout {
    name: "PairOutcome",
    size: 56,
    align: 8,
    fields: &[("force", 0), ("f_n", 16), ("delta", 24), ("normal", 32), ("broke", 48), ("_pad", 52)],
};

/// Every struct of the contract.
pub const ALL: [StructLayout; 5] = [VEC2, CONTACT_PARAMS, PAIR_STATE, PAIR_INPUT, PAIR_OUTCOME];

// The Rust side of the contract, checked at compile time as well.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<Vec2>() == VEC2.size);
    assert!(size_of::<ContactParams>() == CONTACT_PARAMS.size);
    assert!(size_of::<PairState>() == PAIR_STATE.size);
    assert!(size_of::<PairInput>() == PAIR_INPUT.size);
    assert!(size_of::<KernelPairOutcome>() == PAIR_OUTCOME.size);
    assert!(offset_of!(PairState, bonded) == 16);
    assert!(offset_of!(ContactParams, rotation) == 40);
    assert!(offset_of!(PairInput, param) == 48);
    assert!(offset_of!(KernelPairOutcome, broke) == 48);
};
