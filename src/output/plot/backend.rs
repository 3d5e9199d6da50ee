//! Rendering to a file: the output formats (PNG, SVG), the [`Painter`] that
//! draws a figure on any plotters backend, supersampling of PNG output, and the
//! atomic write through the crate's one atomic commit.

use std::fs;
use std::io::Write;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::error::{backend_err, guard, PlotError, MAX_PIXELS};

/// Supersampling factor for PNG output: the image is drawn this many times
/// larger in each direction and averaged down, which anti-aliases lines,
/// circles and text (plotters' bitmap backend draws them aliased).
const SUPERSAMPLE: u32 = 2;

/// Output file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Format {
    /// Portable Network Graphics, drawn with the embedded font.
    Png,
    /// Scalable Vector Graphics, text left to the viewer's fonts.
    Svg,
}

impl Format {
    /// The format named by the extension of `path` (case-insensitive).
    pub(super) fn from_path(path: &Path) -> Result<Self, PlotError> {
        let ext = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
        match ext.to_ascii_lowercase().as_str() {
            "png" => Ok(Format::Png),
            "svg" => Ok(Format::Svg),
            _ => Err(PlotError::UnsupportedFormat(ext)),
        }
    }

    /// The file extension of the format.
    fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// Something that can draw itself on any plotters backend.
pub(super) trait Painter {
    /// Draws on `root`, whose size is the output size times `ss`.
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, ss: u32) -> Result<(), PlotError>;
}

/// Supersampling factor to use for an output image of `size` pixels.
pub(super) fn supersample_for(format: Format, size: (u32, u32)) -> u32 {
    let pixels = u64::from(size.0) * u64::from(size.1);
    let ss = u64::from(SUPERSAMPLE);
    if format == Format::Png && pixels * ss * ss <= MAX_PIXELS {
        SUPERSAMPLE
    } else {
        1
    }
}

/// Averages `ss` x `ss` blocks of an RGB image of `w` x `h` pixels.
fn downsample(src: &[u8], w: u32, h: u32, ss: u32) -> Vec<u8> {
    let (ow, oh) = ((w / ss) as usize, (h / ss) as usize);
    let (w, ss) = (w as usize, ss as usize);
    let n = (ss * ss) as u32;
    let mut out = vec![0u8; ow * oh * 3];
    for oy in 0..oh {
        for ox in 0..ow {
            let mut acc = [0u32; 3];
            for dy in 0..ss {
                let row = (oy * ss + dy) * w;
                for dx in 0..ss {
                    let i = (row + ox * ss + dx) * 3;
                    for (a, &v) in acc.iter_mut().zip(&src[i..i + 3]) {
                        *a += u32::from(v);
                    }
                }
            }
            let o = (oy * ow + ox) * 3;
            for (c, a) in out[o..o + 3].iter_mut().zip(acc) {
                *c = ((a + n / 2) / n) as u8;
            }
        }
    }
    out
}

/// Draws with `painter` into a temporary file and renames it onto `path`.
/// `size` is the output size in pixels and `ss` the supersampling factor
/// (PNG only; SVG is always drawn at `ss` = 1).
pub(super) fn write_atomically<P: Painter>(
    path: &Path,
    format: Format,
    size: (u32, u32),
    ss: u32,
    painter: &P,
) -> Result<(), PlotError> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(PlotError::Io(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("output folder {} does not exist", parent.display()),
        )));
    }
    if path.file_stem().is_none() || path.file_name().is_none() {
        return Err(PlotError::InvalidPath(path.to_path_buf()));
    }
    let tmp = crate::output::temp_path_with_extension(path, format.extension());
    let result = guard(|| {
        match format {
            Format::Png if ss > 1 => {
                let big = (size.0 * ss, size.1 * ss);
                let mut buf = vec![255u8; big.0 as usize * big.1 as usize * 3];
                {
                    let root = BitMapBackend::with_buffer(&mut buf, big).into_drawing_area();
                    painter.paint(&root, ss)?;
                    root.present().map_err(backend_err)?;
                }
                let small = downsample(&buf, big.0, big.1, ss);
                drop(buf);
                let image = BitMapElement::with_owned_buffer((0, 0), size, small)
                    .ok_or_else(|| PlotError::Backend("bitmap size mismatch".to_string()))?;
                let root = BitMapBackend::new(&tmp, size).into_drawing_area();
                root.draw(&image).map_err(backend_err)?;
                root.present().map_err(backend_err)?;
            }
            Format::Png => {
                let root = BitMapBackend::new(&tmp, size).into_drawing_area();
                painter.paint(&root, 1)?;
                root.present().map_err(backend_err)?;
            }
            Format::Svg => {
                let mut svg = String::new();
                {
                    let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                    painter.paint(&root, 1)?;
                    root.present().map_err(backend_err)?;
                }
                let mut file = fs::File::create(&tmp)?;
                file.write_all(svg.as_bytes())?;
            }
        }
        // Durable, then visible under `path` (the crate's one atomic commit).
        crate::output::commit_temp(&tmp, path)?;
        Ok(())
    });
    if result.is_err() {
        // The bitmap backend may still have written the file when dropped.
        let _ = fs::remove_file(&tmp);
    }
    result
}
