//! Figure output: line plots (stress–strain curves and the like) and disc
//! plots of particle packings, written as PNG or SVG files.
//!
//! The module depends only on `std` and `plotters`. Text is drawn with the
//! DejaVu Sans font embedded in the binary (`assets/fonts/DejaVuSans.ttf`),
//! registered with plotters' `ab_glyph` font support under the family name
//! `"sans-serif"`, so no system fonts or fontconfig are needed.
//!
//! Files are written atomically: the image goes to a hidden temporary file in
//! the destination folder (same extension), which is then renamed into place.
//!
//! Every function here is meant to be total: bad data (NaN, infinities,
//! mismatched lengths, empty inputs, degenerate ranges) is skipped or
//! repaired instead of causing a panic, and anything unexpected inside
//! plotters is reported as a [`PlotError`].
//!
//! The module tree, each child depending only on those listed before it:
//!
//! * `model`: the public data ([`Figure`], [`Series`], [`Marker`], [`Line`],
//!   [`Disc`], [`Segment`]);
//! * `error`: [`PlotError`], the accepted image sizes, the panic guard;
//! * `font`: the embedded font, text styles and measurement;
//! * `geometry`: usable values, clipping, bounds in data coordinates;
//! * `axes`: axis ranges, ticks and their labels, the mesh style;
//! * `layout`: font sizes, margins and label areas scaled to the image;
//! * `backend`: PNG/SVG output, supersampling, the atomic write;
//! * `figure`: [`render`], line figures;
//! * `discs`: [`render_discs`], disc figures of particle samples.

mod axes;
mod backend;
mod discs;
mod error;
mod figure;
mod font;
mod geometry;
mod layout;
mod model;

pub use discs::render_discs;
pub use error::PlotError;
pub use figure::render;
pub use model::{Disc, Figure, Line, Marker, Segment, Series};

#[cfg(test)]
mod tests;
