//! Compute backends of the pair law.
//!
//! The CPU backend is [`crate::law::evaluate_pair`] itself. [`cuda`] is its CUDA twin:
//! `kernels/law.cuh` transcribes the same law operation by operation, `kernels/*.cu` are
//! the kernels, compiled at run time by NVRTC and launched through the CUDA driver API,
//! both loaded with `dlopen`, so bdem builds and runs where CUDA is absent (every CUDA
//! entry point then returns an `Err`).
//!
//! [`layout`] holds the plain `#[repr(C)]` structs that cross the host/device boundary
//! besides [`crate::law::ContactParams`] and [`crate::law::PairState`], and the layout
//! contract both sides check (re-exported here: [`PairInput`], [`KernelPairOutcome`]).

pub mod batch;
pub mod cuda;
pub mod error;
pub mod gpu_batch;
pub mod gpu_bench;
pub mod layout;

pub use layout::{KernelPairOutcome, PairInput, BROKE_NONE, BROKE_SHEAR, BROKE_TENSION};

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
            Err(e) => Ok(ResolvedBackend { cuda: false, name: "cpu".into(), fallback_reason: Some(e.to_string()) }),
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
pub fn probe_device(ordinal: usize) -> Result<String, error::CudaError> {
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
