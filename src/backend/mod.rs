//! Compute backends of the pair law.
//!
//! The CPU backend is [`crate::law::evaluate_pair`] itself. [`cuda`] is its CUDA twin:
//! `kernels/law.cuh` transcribes the same law operation by operation, `kernels/*.cu` are
//! the kernels, compiled at run time by NVRTC and launched through the CUDA driver API,
//! both loaded with `dlopen`, so bdem builds and runs where CUDA is absent (every CUDA
//! entry point then returns an `Err`).
//!
//! This module holds the plain `#[repr(C)]` structs that cross the host/device boundary
//! besides [`ContactParams`] and [`PairState`] (declared in [`crate::law`]), and the layout
//! contract both sides check: [`layout`] lists sizes and field offsets in bytes, and
//! `kernels/law.cuh` states the same numbers as `static_assert`s (compared line by line by
//! `tests/kernel_layout.rs`).

pub mod batch;
pub mod cuda;
pub mod gpu_batch;
pub mod gpu_bench;

use crate::law::{BreakMode, ContactParams, PairOutcome, PairState};
use crate::math::{Real, Vec2};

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

/// Sizes and field offsets (bytes) of the structs shared with `kernels/law.cuh`.
///
/// `kernels/law.cuh` asserts the same numbers with `static_assert`, so NVRTC checks the
/// device side; `tests/kernel_layout.rs` checks the Rust side against this table and
/// this table against the header's lines.
pub mod layout {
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

    /// `vec2` / [`crate::math::Vec2`].
    pub const VEC2: StructLayout = StructLayout { name: "vec2", size: 16, align: 8, fields: &[("x", 0), ("y", 8)] };

    /// `ContactParams` / [`crate::law::ContactParams`].
    pub const CONTACT_PARAMS: StructLayout = StructLayout {
        name: "ContactParams",
        size: 48,
        align: 8,
        fields: &[("k_r", 0), ("k_a", 8), ("k_t", 16), ("d_crit", 24), ("mu", 32), ("rotation", 40), ("_pad", 44)],
    };

    /// `PairState` / [`crate::law::PairState`].
    pub const PAIR_STATE: StructLayout =
        StructLayout { name: "PairState", size: 24, align: 8, fields: &[("xi", 0), ("bonded", 16), ("_pad", 20)] };

    /// `PairInput` / [`super::PairInput`].
    pub const PAIR_INPUT: StructLayout = StructLayout {
        name: "PairInput",
        size: 56,
        align: 8,
        fields: &[("d", 0), ("v_rel", 16), ("radius_sum", 32), ("tau", 40), ("param", 48), ("_pad", 52)],
    };

    /// `PairOutcome` (device) / [`super::KernelPairOutcome`].
    pub const PAIR_OUTCOME: StructLayout = StructLayout {
        name: "PairOutcome",
        size: 56,
        align: 8,
        fields: &[("force", 0), ("f_n", 16), ("delta", 24), ("normal", 32), ("broke", 48), ("_pad", 52)],
    };

    /// Every struct of the contract.
    pub const ALL: [StructLayout; 5] = [VEC2, CONTACT_PARAMS, PAIR_STATE, PAIR_INPUT, PAIR_OUTCOME];
}

// The Rust side of the contract, checked at compile time as well.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<Vec2>() == layout::VEC2.size);
    assert!(size_of::<ContactParams>() == layout::CONTACT_PARAMS.size);
    assert!(size_of::<PairState>() == layout::PAIR_STATE.size);
    assert!(size_of::<PairInput>() == layout::PAIR_INPUT.size);
    assert!(size_of::<KernelPairOutcome>() == layout::PAIR_OUTCOME.size);
    assert!(offset_of!(PairState, bonded) == 16);
    assert!(offset_of!(ContactParams, rotation) == 40);
    assert!(offset_of!(PairInput, param) == 48);
    assert!(offset_of!(KernelPairOutcome, broke) == 48);
};

/// Which engine runs the compression phase (`--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// The CPU engine (rayon), always available; the default.
    #[default]
    Cpu,
    /// The CUDA engine on device 0 ([`gpu_batch`]); an error where no device is usable.
    Cuda,
    /// CUDA when a device is usable and its kernels compile, else the CPU (the choice and
    /// the reason are reported).
    Auto,
}

/// The backend that will run, and why (for `auto`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResolvedBackend {
    /// True for CUDA.
    pub cuda: bool,
    /// `"cpu"`, or `"cuda (<device name>)"`.
    pub name: String,
    /// Why `auto` chose the CPU (None otherwise).
    pub fallback_reason: Option<String>,
}

/// Resolves a backend choice: `cuda` checks that device 0 opens and the step kernels
/// compile and load (an `Err` with the reason otherwise, never a panic); `auto` falls back
/// to the CPU with the reason.
pub fn resolve(choice: BackendChoice) -> Result<ResolvedBackend, String> {
    let probe = || probe_device(0).map(|name| format!("cuda ({name})"));
    match choice {
        BackendChoice::Cpu => Ok(ResolvedBackend { cuda: false, name: "cpu".into(), fallback_reason: None }),
        BackendChoice::Cuda => {
            let name = probe().map_err(|e| format!("--backend cuda: no usable CUDA device: {e}"))?;
            Ok(ResolvedBackend { cuda: true, name, fallback_reason: None })
        }
        BackendChoice::Auto => match probe() {
            Ok(name) => Ok(ResolvedBackend { cuda: true, name, fallback_reason: None }),
            Err(e) => Ok(ResolvedBackend { cuda: false, name: "cpu".into(), fallback_reason: Some(e) }),
        },
    }
}

/// Whether the CUDA kernels can run this deck. Today every deck the CPU engine runs:
/// the last form they lacked, Cundall's local damping (`damping.model = "local"`), joined
/// them on 2026-12-21 (kernels/integrate.cuh `bdem_acceleration_local`). The one place a
/// form the kernels do not have must be refused: `Err` says why, in words for the user, and
/// [`for_deck`] then falls back to the CPU under `--backend auto`.
pub fn cuda_supports(_deck: &crate::deck::Deck) -> Result<(), String> {
    Ok(())
}

/// The backend for one deck: a CUDA backend that cannot run it ([`cuda_supports`]) falls
/// back to the CPU, with the reason, when the choice was `auto`, and is an `Err` when it
/// was `cuda`.
pub fn for_deck(
    resolved: ResolvedBackend,
    choice: BackendChoice,
    deck: &crate::deck::Deck,
) -> Result<ResolvedBackend, String> {
    match (resolved.cuda, cuda_supports(deck)) {
        (true, Err(why)) if choice == BackendChoice::Auto => {
            Ok(ResolvedBackend { cuda: false, name: "cpu".into(), fallback_reason: Some(why) })
        }
        (true, Err(why)) => Err(format!("--backend cuda: {why}")),
        _ => Ok(resolved),
    }
}

/// Opens CUDA device `ordinal` and compiles and loads the step kernels there; the
/// device's name, or why it cannot be used.
pub fn probe_device(ordinal: usize) -> Result<String, String> {
    let (_, info) = cuda::context_on(ordinal)?;
    cuda::load_function_on(ordinal, cuda::STEP_SOURCE, "bdem_step")?;
    cuda::load_function_on(ordinal, cuda::MAINTAIN_SOURCE, "bdem_maintain")?;
    Ok(info.name)
}

/// The devices a `--gpus` value names, given the number of devices the host has:
/// `all` (every one, at least one needed) or a comma-separated list of distinct ordinals
/// below `count` ("0,1,3"). `Err` names the value and what is allowed.
pub fn parse_gpus(value: &str, count: usize) -> Result<Vec<usize>, String> {
    let v = value.trim();
    if v.eq_ignore_ascii_case("all") {
        if count == 0 {
            return Err("--gpus all: the CUDA driver sees no device".to_string());
        }
        return Ok((0..count).collect());
    }
    let mut out = Vec::new();
    for part in v.split(',') {
        let p = part.trim();
        let k: usize = p.parse().map_err(|_| {
            format!("--gpus {value}: `{p}` is not a device ordinal (allowed: `all` or ordinals 0..{count} separated by commas)")
        })?;
        if k >= count {
            return Err(format!(
                "--gpus {value}: device {k} does not exist (this host has {count} CUDA device{}: 0..{})",
                if count == 1 { "" } else { "s" },
                count.saturating_sub(1)
            ));
        }
        if out.contains(&k) {
            return Err(format!("--gpus {value}: device {k} is named twice"));
        }
        out.push(k);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::parse_gpus;

    #[test]
    fn gpus_all_and_lists() {
        assert_eq!(parse_gpus("all", 4).unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(parse_gpus("ALL", 1).unwrap(), vec![0]);
        assert_eq!(parse_gpus("2,0", 4).unwrap(), vec![2, 0]);
        assert_eq!(parse_gpus(" 1 ", 2).unwrap(), vec![1]);
    }

    #[test]
    fn gpus_refuses_what_the_host_lacks_with_the_value_and_the_range() {
        let e = parse_gpus("0,4", 4).unwrap_err();
        assert!(e.contains("--gpus 0,4") && e.contains("device 4") && e.contains("0..3"), "{e}");
        let e = parse_gpus("0,x", 4).unwrap_err();
        assert!(e.contains("`x`") && e.contains("all"), "{e}");
        assert!(parse_gpus("1,1", 4).unwrap_err().contains("twice"));
        assert!(parse_gpus("all", 0).unwrap_err().contains("no device"));
        assert!(parse_gpus("", 2).is_err());
    }
}
