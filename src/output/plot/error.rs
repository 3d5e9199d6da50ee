//! Errors of the plotting functions, the accepted image sizes, and the guard that
//! turns a panic inside plotters into an error.

use std::fmt;
use std::panic::{self, AssertUnwindSafe};
use std::path::PathBuf;

/// Smallest accepted image side in pixels.
pub(super) const MIN_SIDE: u32 = 64;
/// Largest accepted image side in pixels.
pub(super) const MAX_SIDE: u32 = 16_384;
/// Largest accepted image area in pixels (64 Mpx, about 192 MB of RGB).
pub(super) const MAX_PIXELS: u64 = 64 * 1024 * 1024;

/// Errors of the plotting functions (plotters' errors are wrapped as strings).
#[derive(Debug)]
#[non_exhaustive]
pub enum PlotError {
    /// A file system error while writing, syncing or renaming the output.
    Io(std::io::Error),
    /// An error (or an unexpected panic) inside plotters while drawing or
    /// encoding the image.
    Backend(String),
    /// The embedded font could not be registered with plotters.
    Font(String),
    /// The output path has no extension or one other than `png` / `svg`.
    UnsupportedFormat(String),
    /// The requested image size is outside the accepted limits (each side
    /// 64..=16384 px, at most 64 Mpx in all).
    InvalidSize {
        /// Requested or derived width in pixels.
        width: u32,
        /// Requested or derived height in pixels.
        height: u32,
    },
    /// The output path has no file name.
    InvalidPath(PathBuf),
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::Io(e) => write!(f, "plot output i/o error: {e}"),
            PlotError::Backend(msg) => write!(f, "plotting failed: {msg}"),
            PlotError::Font(msg) => write!(f, "font registration failed: {msg}"),
            PlotError::UnsupportedFormat(ext) => {
                write!(f, "unsupported plot file format {ext:?} (use a .png or .svg extension)")
            }
            PlotError::InvalidSize { width, height } => write!(
                f,
                "invalid plot size {width}x{height} px (each side must be {MIN_SIDE}..={MAX_SIDE} px, \
                 at most {MAX_PIXELS} px in all)"
            ),
            PlotError::InvalidPath(p) => write!(f, "invalid plot path {}", p.display()),
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlotError::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl From<std::io::Error> for PlotError {
    fn from(e: std::io::Error) -> Self {
        PlotError::Io(e)
    }
}

/// Converts any displayable plotters error into [`PlotError::Backend`].
pub(super) fn backend_err<E: fmt::Display>(e: E) -> PlotError {
    PlotError::Backend(e.to_string())
}

/// [`PlotError::InvalidSize`] unless `width` x `height` is within the limits above.
pub(super) fn check_size(width: u32, height: u32) -> Result<(), PlotError> {
    let ok = (MIN_SIDE..=MAX_SIDE).contains(&width)
        && (MIN_SIDE..=MAX_SIDE).contains(&height)
        && u64::from(width) * u64::from(height) <= MAX_PIXELS;
    if ok {
        Ok(())
    } else {
        Err(PlotError::InvalidSize { width, height })
    }
}

/// Runs `f`, turning a panic into [`PlotError::Backend`].
pub(super) fn guard<T>(f: impl FnOnce() -> Result<T, PlotError>) -> Result<T, PlotError> {
    match panic::catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = if let Some(s) = payload.downcast_ref::<&str>() {
                (*s).to_string()
            } else if let Some(s) = payload.downcast_ref::<String>() {
                s.clone()
            } else {
                "unknown panic".to_string()
            };
            Err(PlotError::Backend(format!("panic while drawing: {msg}")))
        }
    }
}
