//! The CPU-or-CUDA choice, in one place for every command: [`select`] turns what the
//! command line asked for (`--backend cpu|cuda|auto`, `bdem study run`'s `--gpus`,
//! `bdem bench`'s `--gpu-batch`) into the devices that will run, or the CPU, and
//! [`Selected::for_deck`] applies what the kernels can run ([`cuda_supports`]).
//!
//! The rules, the same for `bdem run`, `bdem study run` and `bdem bench`:
//!
//! * `cpu`: the CPU; with `--gpus` an error ([`BackendError::GpusWithCpu`]).
//! * `cuda`: device 0 must open and compile and load the step kernels
//!   ([`probe_device`]), else an error naming the option, the device and the cause
//!   ([`BackendError::Unusable`]); nothing has run then.
//! * `auto`: as `cuda` where device 0 is usable, else the CPU, with the reason
//!   ([`Fallback::NoDevice`], printed by the caller through [`Selected::fallback_note`]).
//! * `--gpus all|0,1,..` (with `cuda` or `auto`): those devices, each probed; no fallback
//!   (naming devices asks for them).
//! * `bdem bench --gpu-batch`: as `cuda` (the benchmark has no `--backend`).
//! * A deck the kernels cannot run: the CPU under `auto` without `--gpus`
//!   ([`Fallback::Deck`]), an error otherwise ([`BackendError::DeckUnsupported`]).

use super::cuda;
use super::error::CudaError;

/// Which engine runs the compression phase (`--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// The CPU engine (rayon), always available; the default.
    #[default]
    Cpu,
    /// The CUDA engine on device 0 (`backend::gpu_batch`); an error where no device is usable.
    Cuda,
    /// CUDA when a device is usable and its kernels compile, else the CPU (the choice and
    /// the reason are reported).
    Auto,
}

impl std::fmt::Display for BackendChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BackendChoice::Cpu => "cpu",
            BackendChoice::Cuda => "cuda",
            BackendChoice::Auto => "auto",
        })
    }
}

/// What the command line asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Requested {
    /// `--backend cpu|cuda|auto` (`bdem run`, `bdem study run`).
    Backend(BackendChoice),
    /// `bdem bench --gpu-batch B`: the CUDA rows of the benchmark (as `--backend cuda`).
    GpuBatch,
}

/// A CUDA device that opened and loaded the step kernels ([`probe_device`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Device {
    /// Its ordinal.
    pub ordinal: usize,
    /// Its name, e.g. "NVIDIA H100 80GB HBM3".
    pub name: String,
}

/// Why the CPU runs where `--backend auto` would have taken CUDA.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Fallback {
    /// Device 0 is not usable.
    NoDevice(CudaError),
    /// The kernels cannot run the deck ([`cuda_supports`]'s reason).
    Deck(CudaUnsupported),
}

/// The option that asked for CUDA, as the messages name it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AskedBy {
    /// `--backend cuda` (or `auto`, for a deck the kernels cannot run).
    Backend(BackendChoice),
    /// `--gpus VALUE`.
    Gpus(String),
    /// `bdem bench --gpu-batch`.
    GpuBatch,
}

impl std::fmt::Display for AskedBy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AskedBy::Backend(c) => write!(f, "--backend {c}"),
            AskedBy::Gpus(v) => write!(f, "--gpus {v}"),
            AskedBy::GpuBatch => f.write_str("--gpu-batch"),
        }
    }
}

impl AskedBy {
    /// What else the option allows, for a device that cannot be used.
    fn alternatives(&self) -> &'static str {
        match self {
            AskedBy::Backend(_) => "use --backend cpu, or auto to fall back to the CPU",
            AskedBy::Gpus(_) => "--gpus takes `all` or the ordinals of usable devices",
            AskedBy::GpuBatch => "leave --gpu-batch out to time the CPU only",
        }
    }
}

/// The backend [`select`] chose.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selected {
    /// The CUDA devices that run the compressions, in the order asked (empty: the CPU).
    pub devices: Vec<Device>,
    /// Why the CPU runs where `auto` would have taken CUDA (None otherwise).
    pub fallback: Option<Fallback>,
    /// What asked for CUDA (None: the CPU was asked for, or `auto` without `--gpus`,
    /// which may fall back to it).
    pub asked_by: Option<AskedBy>,
}

impl Selected {
    /// The CPU, asked for.
    pub fn cpu() -> Selected {
        Selected { devices: Vec::new(), fallback: None, asked_by: None }
    }

    /// Whether CUDA runs.
    pub fn is_cuda(&self) -> bool {
        !self.devices.is_empty()
    }

    /// The name a run records (`summary.backend`): its engine's ([`Selected::engine`]),
    /// `"cpu"` or `"cuda (<device 0's name>, device <ordinal>)"`.
    pub fn name(&self) -> String {
        self.engine().name()
    }

    /// The line to print when `auto` fell back to the CPU: the option, the value and why.
    pub fn fallback_note(&self) -> Option<String> {
        self.fallback.as_ref().map(|f| match f {
            Fallback::NoDevice(e) => format!("--backend auto: no usable CUDA device 0, using the CPU ({e})"),
            Fallback::Deck(why) => format!("--backend auto: using the CPU ({why})"),
        })
    }

    /// This choice for a deck: CUDA that cannot run it ([`cuda_supports`]) becomes the CPU,
    /// with the reason, under `auto` without `--gpus`, and an error naming the option
    /// otherwise ([`BackendError::DeckUnsupported`]).
    pub fn for_deck(self, deck: &crate::deck::Deck) -> Result<Selected, BackendError> {
        if !self.is_cuda() {
            return Ok(self);
        }
        match (cuda_supports(deck), self.asked_by) {
            (Ok(()), asked_by) => Ok(Selected { asked_by, ..self }),
            (Err(why), None) => {
                Ok(Selected { devices: Vec::new(), fallback: Some(Fallback::Deck(why)), asked_by: None })
            }
            (Err(why), Some(option)) => Err(BackendError::DeckUnsupported { option, why }),
        }
    }
}

/// Why the backend asked for cannot run; every message names the option.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BackendError {
    /// `--gpus` with `--backend cpu`.
    #[error("--gpus {gpus} needs the CUDA backend: give --backend cuda (or auto), or leave --gpus out")]
    GpusWithCpu {
        /// The `--gpus` value.
        gpus: String,
    },
    /// `--gpus` where there is no CUDA driver to count the devices.
    #[error("--gpus {gpus}: no usable CUDA driver: {error}")]
    NoDriver {
        /// The `--gpus` value.
        gpus: String,
        /// Why the driver did not open.
        error: CudaError,
    },
    /// `--gpus all` where the driver sees no device.
    #[error("--gpus all: the CUDA driver sees no device")]
    NoDevices,
    /// A `--gpus` entry that is not an ordinal.
    #[error(
        "--gpus {value}: `{part}` is not a device ordinal (allowed: `all` or ordinals 0..{count} separated by commas)"
    )]
    NotAnOrdinal {
        /// The `--gpus` value.
        value: String,
        /// The entry.
        part: String,
        /// The devices of the host.
        count: usize,
    },
    /// A `--gpus` ordinal the host lacks.
    #[error(
        "--gpus {value}: device {device} does not exist (this host has {count} CUDA device{}: 0..{})",
        if *.count == 1 { "" } else { "s" },
        .count.saturating_sub(1)
    )]
    NoSuchDevice {
        /// The `--gpus` value.
        value: String,
        /// The ordinal.
        device: usize,
        /// The devices of the host.
        count: usize,
    },
    /// A `--gpus` ordinal given twice.
    #[error("--gpus {value}: device {device} is named twice")]
    NamedTwice {
        /// The `--gpus` value.
        value: String,
        /// The ordinal.
        device: usize,
    },
    /// A device asked for does not open or cannot load the kernels.
    #[error("{option}: no usable CUDA device {ordinal} ({}): {}", .option.alternatives(), unusable_cause(*.ordinal, .error))]
    Unusable {
        /// The option that asked for it.
        option: AskedBy,
        /// The device.
        ordinal: usize,
        /// Why it cannot be used.
        error: CudaError,
    },
    /// CUDA was asked for a deck the kernels cannot run.
    #[error("{option}: {why}")]
    DeckUnsupported {
        /// The option that asked for CUDA.
        option: AskedBy,
        /// What the kernels lack.
        why: CudaUnsupported,
    },
    /// A CUDA runner was handed no device.
    #[error("no CUDA device given")]
    NoDeviceGiven,
}

/// The cause of [`BackendError::Unusable`] without saying "no usable CUDA device N" twice.
fn unusable_cause(ordinal: usize, e: &CudaError) -> String {
    match e {
        CudaError::NoDevice { ordinal: o, error } if *o == ordinal => error.to_string(),
        e => e.to_string(),
    }
}

/// The backend for `requested`, with `gpus` the value of `--gpus` where given (see the
/// module docs for the rules). Every device that will run is opened and has compiled and
/// loaded the step kernels; `Err` (never a panic) names the option, the value and the
/// cause.
pub fn select(requested: Requested, gpus: Option<&str>) -> Result<Selected, BackendError> {
    let asked_by = match (requested, gpus) {
        (Requested::Backend(BackendChoice::Cpu), None) => return Ok(Selected::cpu()),
        (Requested::Backend(BackendChoice::Cpu), Some(g)) => {
            return Err(BackendError::GpusWithCpu { gpus: g.to_string() })
        }
        (_, Some(g)) => AskedBy::Gpus(g.to_string()),
        (Requested::Backend(BackendChoice::Auto), None) => {
            return Ok(match probe_device(0) {
                Ok(name) => Selected { devices: vec![Device { ordinal: 0, name }], fallback: None, asked_by: None },
                Err(e) => Selected { devices: Vec::new(), fallback: Some(Fallback::NoDevice(e)), asked_by: None },
            });
        }
        (Requested::Backend(c), None) => AskedBy::Backend(c),
        (Requested::GpuBatch, None) => AskedBy::GpuBatch,
    };
    let ordinals = match gpus {
        Some(g) => {
            let count = cuda::device_count().map_err(|error| BackendError::NoDriver { gpus: g.to_string(), error })?;
            parse_gpus(g, count)?
        }
        None => vec![0],
    };
    let devices = ordinals
        .into_iter()
        .map(|ordinal| {
            probe_device(ordinal).map(|name| Device { ordinal, name }).map_err(|error| BackendError::Unusable {
                option: asked_by.clone(),
                ordinal,
                error,
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(Selected { devices, fallback: None, asked_by: Some(asked_by) })
}

/// A form of the model the CUDA kernels do not have, which a deck selects
/// ([`cuda_supports`]). No deck selects one today; the variant is the shape of the
/// refusal the kernels last needed (`damping.model = "local"`, before 2026-12-21).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CudaUnsupported {
    /// A deck key whose value selects a form only the CPU engine has.
    #[error("{key} = {value} runs on the CPU backend only for now (the CUDA kernels have {kernels_have}): use --backend cpu")]
    Form {
        /// The deck key, e.g. `damping.model`.
        key: &'static str,
        /// Its value as the deck writes it, e.g. `"local"`.
        value: String,
        /// What the kernels have instead, e.g. "the viscous forms".
        kernels_have: &'static str,
    },
}

/// Whether the CUDA kernels can run this deck. Today every deck the CPU engine runs:
/// the last form they lacked, Cundall's local damping (`damping.model = "local"`), joined
/// them on 2026-12-21 (kernels/integrate.cuh `bdem_acceleration_local`). The one place a
/// form the kernels do not have must be refused: `Err` says why, in words for the user, and
/// [`Selected::for_deck`] then falls back to the CPU under `--backend auto`.
pub fn cuda_supports(_deck: &crate::deck::Deck) -> Result<(), CudaUnsupported> {
    Ok(())
}

/// Opens CUDA device `ordinal` and compiles and loads the step kernels there; the
/// device's name, or why it cannot be used.
pub fn probe_device(ordinal: usize) -> Result<String, CudaError> {
    let (_, info) = cuda::context_on(ordinal)?;
    cuda::load_function_on(ordinal, cuda::STEP_SOURCE, "bdem_step")?;
    cuda::load_function_on(ordinal, cuda::MAINTAIN_SOURCE, "bdem_maintain")?;
    Ok(info.name)
}

/// The devices a `--gpus` value names, given the number of devices the host has:
/// `all` (every one, at least one needed) or a comma-separated list of distinct ordinals
/// below `count` ("0,1,3"). `Err` names the value and what is allowed.
pub fn parse_gpus(value: &str, count: usize) -> Result<Vec<usize>, BackendError> {
    let v = value.trim();
    if v.eq_ignore_ascii_case("all") {
        if count == 0 {
            return Err(BackendError::NoDevices);
        }
        return Ok((0..count).collect());
    }
    let mut out = Vec::new();
    for part in v.split(',') {
        let p = part.trim();
        let k: usize = p.parse().map_err(|_| BackendError::NotAnOrdinal {
            value: value.to_string(),
            part: p.to_string(),
            count,
        })?;
        if k >= count {
            return Err(BackendError::NoSuchDevice { value: value.to_string(), device: k, count });
        }
        if out.contains(&k) {
            return Err(BackendError::NamedTwice { value: value.to_string(), device: k });
        }
        out.push(k);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpus_all_and_lists() {
        assert_eq!(parse_gpus("all", 4).unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(parse_gpus("ALL", 1).unwrap(), vec![0]);
        assert_eq!(parse_gpus("2,0", 4).unwrap(), vec![2, 0]);
        assert_eq!(parse_gpus(" 1 ", 2).unwrap(), vec![1]);
    }

    #[test]
    fn gpus_refuses_what_the_host_lacks_with_the_value_and_the_range() {
        let e = parse_gpus("0,4", 4).unwrap_err().to_string();
        assert_eq!(e, "--gpus 0,4: device 4 does not exist (this host has 4 CUDA devices: 0..3)");
        let e = parse_gpus("0,x", 4).unwrap_err().to_string();
        assert!(e.contains("`x`") && e.contains("all"), "{e}");
        assert!(parse_gpus("1,1", 4).unwrap_err().to_string().contains("twice"));
        assert_eq!(parse_gpus("all", 0).unwrap_err(), BackendError::NoDevices);
        assert_eq!(
            parse_gpus("1", 1).unwrap_err().to_string(),
            "--gpus 1: device 1 does not exist (this host has 1 CUDA device: 0..0)"
        );
        assert!(parse_gpus("", 2).is_err());
    }

    /// `cpu` opens nothing; `--gpus` with it is refused naming both options.
    #[test]
    fn cpu_is_chosen_without_a_device_and_refuses_gpus() {
        let s = select(Requested::Backend(BackendChoice::Cpu), None).unwrap();
        assert_eq!(s, Selected::cpu());
        assert!(!s.is_cuda() && s.name() == "cpu" && s.fallback_note().is_none());
        let e = select(Requested::Backend(BackendChoice::Cpu), Some("all")).unwrap_err().to_string();
        assert_eq!(e, "--gpus all needs the CUDA backend: give --backend cuda (or auto), or leave --gpus out");
    }

    /// `cuda` and `auto` agree on whether device 0 is usable: `cuda` is an error naming the
    /// option and the alternatives exactly where `auto` falls back, with the same cause.
    #[test]
    fn cuda_errs_where_auto_falls_back() {
        let auto = select(Requested::Backend(BackendChoice::Auto), None).unwrap();
        let cuda = select(Requested::Backend(BackendChoice::Cuda), None);
        let bench = select(Requested::GpuBatch, None);
        match (&auto.fallback, cuda, bench) {
            (None, Ok(c), Ok(b)) => {
                assert!(auto.is_cuda() && auto.name().starts_with("cuda ("));
                assert_eq!((c.devices.clone(), b.devices), (auto.devices.clone(), auto.devices.clone()));
                assert_eq!(c.asked_by, Some(AskedBy::Backend(BackendChoice::Cuda)));
            }
            (Some(Fallback::NoDevice(why)), Err(c), Err(b)) => {
                assert!(!auto.is_cuda() && auto.name() == "cpu");
                let note = auto.fallback_note().unwrap();
                assert!(note.starts_with("--backend auto: no usable CUDA device 0, using the CPU ("), "{note}");
                assert!(matches!(&c, BackendError::Unusable { ordinal: 0, error, .. } if error == why), "{c}");
                let c = c.to_string();
                assert!(
                    c.starts_with("--backend cuda: no usable CUDA device 0 (use --backend cpu, or auto to fall back"),
                    "{c}"
                );
                assert!(
                    b.to_string().starts_with("--gpu-batch: no usable CUDA device 0 (leave --gpu-batch out"),
                    "{b}"
                );
            }
            (f, c, b) => panic!("auto {f:?}, cuda {c:?}, bench {b:?} disagree"),
        }
    }

    /// The cause of an unusable device does not repeat "no usable CUDA device N".
    #[test]
    fn unusable_device_names_option_device_and_cause() {
        let e = BackendError::Unusable {
            option: AskedBy::Gpus("0,1".into()),
            ordinal: 1,
            error: CudaError::OrdinalTooLarge { ordinal: 1, max: 16 },
        };
        assert_eq!(
            e.to_string(),
            "--gpus 0,1: no usable CUDA device 1 (--gpus takes `all` or the ordinals of usable devices): CUDA device \
             1: bdem addresses at most 16 devices"
        );
    }

    /// A deck the kernels cannot run: the CPU under `auto`, an error naming the option
    /// otherwise; the CPU is left as it is.
    #[test]
    fn for_deck_falls_back_only_under_auto() {
        let deck = crate::deck::Deck::default();
        let dev = vec![Device { ordinal: 0, name: "test".into() }];
        let auto = Selected { devices: dev.clone(), fallback: None, asked_by: None };
        assert_eq!(auto.clone().for_deck(&deck).unwrap(), auto, "every deck runs on the kernels today");
        assert_eq!(Selected::cpu().for_deck(&deck).unwrap(), Selected::cpu());
        let why = CudaUnsupported::Form { key: "damping.model", value: "\"x\"".into(), kernels_have: "y" };
        let text =
            "damping.model = \"x\" runs on the CPU backend only for now (the CUDA kernels have y): use --backend cpu";
        let e = BackendError::DeckUnsupported { option: AskedBy::Backend(BackendChoice::Cuda), why: why.clone() };
        assert_eq!(e.to_string(), format!("--backend cuda: {text}"));
        let s = Selected { devices: Vec::new(), fallback: Some(Fallback::Deck(why)), asked_by: None };
        assert_eq!(s.fallback_note().unwrap(), format!("--backend auto: using the CPU ({text})"));
    }
}
