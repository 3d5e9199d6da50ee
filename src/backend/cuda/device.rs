//! The devices: the driver, one retained context and stream per device, module loading,
//! and the law kernel's launcher (the parity check of [`super::eval_pairs_gpu`]).

use super::*;

/// What [`device`] (or [`device_on`]) found.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    /// Device ordinal (0 for [`device`]).
    pub ordinal: usize,
    /// The device's name, e.g. "NVIDIA H100 80GB HBM3".
    pub name: String,
    /// Compute capability (major, minor), e.g. (9, 0).
    pub compute_capability: (i32, i32),
    /// The driver's CUDA version as the driver reports it, e.g. 13000 for 13.0.
    pub driver_version: i32,
    /// The driver library file (or bare soname) that was opened.
    pub driver_library: PathBuf,
}

impl DeviceInfo {
    /// The NVRTC architecture of the device, `compute_XY`.
    pub fn arch(&self) -> String {
        format!("compute_{}{}", self.compute_capability.0, self.compute_capability.1)
    }
}

pub(super) struct Gpu {
    info: DeviceInfo,
    stream: Arc<CudaStream>,
    // The primary context, retained for the whole process; loads the kernel modules.
    ctx: Arc<CudaContext>,
}

/// The most CUDA devices of one host that bdem addresses (ordinals 0 .. MAX_DEVICES - 1).
pub const MAX_DEVICES: usize = 16;

static DRIVER: OnceLock<Result<(libloading::Library, PathBuf), CudaError>> = OnceLock::new();
static GPUS: [OnceLock<Result<Gpu, CudaError>>; MAX_DEVICES] = [const { OnceLock::new() }; MAX_DEVICES];
static LAW_EVAL: OnceLock<Result<CudaFunction, CudaError>> = OnceLock::new();
static LAUNCH: Mutex<()> = Mutex::new(());

/// The CUDA driver, opened once per process (and checked to be the one cudarc finds).
pub(super) fn driver() -> Result<&'static PathBuf, CudaError> {
    DRIVER
        .get_or_init(|| {
            let (lib, path) = open_first(Library::Driver, &driver_search_paths())?;
            // SAFETY: only dlopen()s cudarc's candidate names.
            let present =
                guarded("looking for the CUDA driver", || Ok(unsafe { cudarc::driver::sys::is_culib_present() }))?;
            if !present {
                return Err(CudaError::UnexpectedSoname { library: Library::Driver, path });
            }
            Ok((lib, path))
        })
        .as_ref()
        .map(|(_, p)| p)
        .map_err(Clone::clone)
}

pub(super) fn gpu(ordinal: usize) -> Result<&'static Gpu, CudaError> {
    let slot = GPUS.get(ordinal).ok_or(CudaError::OrdinalTooLarge { ordinal, max: MAX_DEVICES })?;
    slot.get_or_init(|| open_gpu(ordinal)).as_ref().map_err(Clone::clone)
}

pub(super) fn open_gpu(ordinal: usize) -> Result<Gpu, CudaError> {
    let driver_library = driver()?.clone();
    guarded(&format!("opening CUDA device {ordinal}"), || {
        let ctx = CudaContext::new(ordinal).map_err(|error| CudaError::NoDevice { ordinal, error })?;
        let name = ctx.name().map_err(|e| CudaError::driver("cuDeviceGetName", e))?;
        let compute_capability = ctx.compute_capability().map_err(|e| CudaError::driver("compute capability", e))?;
        let mut driver_version: c_int = 0;
        // SAFETY: a valid out-pointer; the driver is initialised by CudaContext::new.
        let _ = unsafe { cudarc::driver::sys::cuDriverGetVersion(&mut driver_version) };
        let stream = ctx.default_stream();
        let info = DeviceInfo { ordinal, name, compute_capability, driver_version, driver_library };
        Ok(Gpu { info, stream, ctx })
    })
}

/// The number of CUDA devices the driver sees (`cuDeviceGetCount`; `CUDA_VISIBLE_DEVICES`
/// applies); `Err` when there is no CUDA driver.
pub fn device_count() -> Result<usize, CudaError> {
    driver()?;
    guarded("counting CUDA devices", || {
        CudaContext::device_count().map(|n| n.max(0) as usize).map_err(|e| CudaError::driver("cuDeviceGetCount", e))
    })
}

/// Opens CUDA device 0 once per process and describes it; `Err` when there is no CUDA
/// driver or no usable device (the message says which). Compiles nothing.
pub fn device() -> Result<DeviceInfo, CudaError> {
    device_on(0)
}

/// [`device`] for device `ordinal`.
pub fn device_on(ordinal: usize) -> Result<DeviceInfo, CudaError> {
    gpu(ordinal).map(|g| g.info.clone())
}

/// The architectures to try for a device: its own, then compute_90 and compute_80 (an
/// NVRTC older than the device may not know the newest one; the PTX JIT runs older PTX).
pub(super) fn arch_fallbacks(info: &DeviceInfo) -> Vec<String> {
    let mut v = vec![info.arch()];
    for a in ["compute_90", "compute_80"] {
        let cc: i32 = a["compute_".len()..].parse().unwrap_or(0);
        if info.compute_capability.0 * 10 + info.compute_capability.1 > cc && !v.iter().any(|x| x == a) {
            v.push(a.to_string());
        }
    }
    v
}

pub(super) fn law_eval_function() -> Result<&'static CudaFunction, CudaError> {
    LAW_EVAL.get_or_init(|| load_function(LAW_EVAL_SOURCE, LAW_EVAL_KERNEL)).as_ref().map_err(Clone::clone)
}

/// The primary context of device `ordinal` and its description (opened once per process).
pub(crate) fn context_on(ordinal: usize) -> Result<(Arc<CudaContext>, DeviceInfo), CudaError> {
    gpu(ordinal).map(|g| (g.ctx.clone(), g.info.clone()))
}

/// Compiles `src` (PTX cache on disk) for device 0's architecture, or an older one its
/// NVRTC knows, loads it and returns the kernel `name`.
pub(crate) fn load_function(src: &str, name: &str) -> Result<CudaFunction, CudaError> {
    load_function_on(0, src, name)
}

/// [`load_function`] on device `ordinal` (a module is loaded per device).
pub(crate) fn load_function_on(ordinal: usize, src: &str, name: &str) -> Result<CudaFunction, CudaError> {
    load_functions_on(ordinal, src, &[name]).map(|mut f| f.remove(0))
}

/// The kernels `names` of one module compiled from `src` (PTX cache on disk) and loaded
/// once on device `ordinal`, in the order of `names`.
pub(crate) fn load_functions_on(ordinal: usize, src: &str, names: &[&str]) -> Result<Vec<CudaFunction>, CudaError> {
    let g = gpu(ordinal)?;
    let mut errors = Vec::new();
    let mut ptx = None;
    for arch in arch_fallbacks(&g.info) {
        match compile_ptx_cached(src, &arch) {
            Ok(p) => {
                ptx = Some(p);
                break;
            }
            Err(e) => errors.push((arch, e)),
        }
    }
    let ptx = ptx.ok_or_else(|| CudaError::NoArchitecture { kernels: names.join(", "), attempts: errors })?;
    guarded("loading a kernel", || {
        let module = g.ctx.load_module(cudarc::nvrtc::Ptx::from_src(ptx)).map_err(|error| CudaError::ModuleLoad {
            error,
            nvrtc: nvrtc().map(|n| n.library.display().to_string()).unwrap_or_default(),
            driver_version: g.info.driver_version,
        })?;
        names
            .iter()
            .map(|name| {
                module.load_function(name).map_err(|error| CudaError::MissingKernel { name: name.to_string(), error })
            })
            .collect()
    })
}

/// Evaluates the law for every pair on CUDA device 0 with the kernel `law_eval_f64`:
/// the GPU twin of calling [`crate::physics::law::evaluate_pair`] on each pair.
///
/// `inputs[k].param` indexes `params`; `states[k]` is the history of pair k, updated in
/// place (same length as `inputs`). Returns one [`KernelPairOutcome`] per pair. The first
/// call opens the device and compiles the kernel for its architecture (PTX cached on
/// disk, see [`compile_ptx_cached`]). `Err` (never a panic) when there is no CUDA device,
/// NVRTC is missing, the kernel does not compile or load, a launch fails, the lengths
/// differ ([`CudaError::LengthMismatch`]) or a `param` is out of range
/// ([`CudaError::ParamOutOfRange`]).
pub fn eval_pairs_gpu(
    params: &[ContactParams],
    inputs: &[PairInput],
    states: &mut [PairState],
) -> Result<Vec<KernelPairOutcome>, CudaError> {
    if inputs.len() != states.len() {
        return Err(CudaError::LengthMismatch { inputs: inputs.len(), states: states.len() });
    }
    if inputs.is_empty() {
        return Ok(Vec::new());
    }
    if params.is_empty() {
        return Err(CudaError::NoContactParams);
    }
    if let Some((k, i)) = inputs.iter().enumerate().find(|(_, i)| i.param as usize >= params.len()) {
        return Err(CudaError::ParamOutOfRange { pair: k, index: i.param, sets: params.len() });
    }
    let n = u32::try_from(inputs.len()).ok().filter(|&n| n <= i32::MAX as u32).ok_or(CudaError::TooManyPairs)?;
    let n_params = u32::try_from(params.len()).map_err(|_| CudaError::TooManyParamSets)?;
    let g = gpu(0)?;
    let func = law_eval_function()?;
    let _lock = LAUNCH.lock().unwrap_or_else(|e| e.into_inner());
    guarded("running the law kernel", || {
        let s = &g.stream;
        let err = |call: &'static str| move |e: cudarc::driver::DriverError| CudaError::driver(call, e);
        let params_d = s.clone_htod(params).map_err(err("copying params"))?;
        let inputs_d = s.clone_htod(inputs).map_err(err("copying inputs"))?;
        let mut states_d = s.clone_htod(&*states).map_err(err("copying states"))?;
        let mut out_d = s.alloc_zeros::<KernelPairOutcome>(inputs.len()).map_err(err("allocating outcomes"))?;
        let cfg = LaunchConfig {
            grid_dim: (n.div_ceil(BLOCK_SIZE), 1, 1),
            block_dim: (BLOCK_SIZE, 1, 1),
            shared_mem_bytes: 0,
        };
        let mut launch = s.launch_builder(func);
        launch.arg(&params_d).arg(&n_params).arg(&inputs_d).arg(&mut states_d).arg(&mut out_d).arg(&n);
        // SAFETY: the arguments match `law_eval_f64(const ContactParams*, unsigned, const
        // PairInput*, PairState*, PairOutcome*, unsigned)` in kernels/law_eval.cu, in order
        // and type (the structs are layout-checked); `params_d` has `n_params` elements,
        // the three other buffers `n`, and every `param` was checked < n_params above; the
        // kernel touches element i < n only; the buffers outlive the launch (cudarc's
        // stream events order the frees after the kernel).
        unsafe { launch.launch(cfg) }.map_err(err("launching law_eval_f64"))?;
        s.memcpy_dtoh(&states_d, &mut *states).map_err(err("copying states back"))?;
        let out = s.clone_dtoh(&out_d).map_err(err("copying outcomes back"))?;
        s.synchronize().map_err(err("law_eval_f64 failed"))?;
        Ok(out)
    })
}
