//! VTK XML output for ParaView: one `.vtu` (UnstructuredGrid, ASCII) per frame and a
//! `.pvd` collection that lists the frames with their simulated time.
//!
//! Each frame holds the active particles as points (z = 0) and two kinds of cells:
//! one vertex cell per particle, and one line cell per bond (intact or broken, drawn
//! between the two centres). Point data: `radius` (m), `velocity` (m/s), `force` (N,
//! contacts and bonds), `intact_bonds` (count), `wall` (1 for wall particles). Cell data:
//! `kind` (0 particle, 1 intact bond, 2 bond broken in tension, 3 broken in shear) and
//! `break_step` (the step a bond broke, -1 otherwise). In ParaView, threshold on `kind`
//! to show particles (with a Glyph of scale `radius`) or bonds.

use super::write_atomic;
use crate::physics::bond::BondState;
use crate::physics::particles::Group;
use crate::physics::system::System;
use std::fmt::Write;
use std::path::Path;

/// Cell kind of a particle in `kind`.
pub const KIND_PARTICLE: u8 = 0;
/// Cell kind of an intact bond.
pub const KIND_BOND_INTACT: u8 = 1;
/// Cell kind of a bond broken in tension.
pub const KIND_BOND_TENSION: u8 = 2;
/// Cell kind of a bond broken in shear.
pub const KIND_BOND_SHEAR: u8 = 3;

/// The text of one `.vtu` frame of the system.
pub fn frame_vtu(s: &System) -> String {
    let p = &s.particles;
    let ids: Vec<usize> = (0..p.len()).filter(|&i| p.active[i]).collect();
    let mut point_of = vec![u32::MAX; p.len()];
    for (k, &i) in ids.iter().enumerate() {
        point_of[i] = k as u32;
    }
    let mut intact = vec![0u32; p.len()];
    let bonds: Vec<_> = s
        .bonds
        .bonds
        .iter()
        .filter(|b| point_of[b.i as usize] != u32::MAX && point_of[b.j as usize] != u32::MAX)
        .collect();
    for b in &bonds {
        if b.state == BondState::Intact {
            intact[b.i as usize] += 1;
            intact[b.j as usize] += 1;
        }
    }
    let (np, nb) = (ids.len(), bonds.len());
    let mut o = String::with_capacity(200 * (np + nb) + 2000);
    let _ = writeln!(o, "<?xml version=\"1.0\"?>");
    let _ = writeln!(o, "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">");
    let _ = writeln!(o, "<UnstructuredGrid>");
    let _ = writeln!(o, "<Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{}\">", np + nb);
    let _ = writeln!(o, "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">");
    for &i in &ids {
        let _ = writeln!(o, "{:e} {:e} 0", p.pos[i].x, p.pos[i].y);
    }
    let _ = writeln!(o, "</DataArray>\n</Points>");
    let _ = writeln!(o, "<PointData Scalars=\"radius\" Vectors=\"velocity\">");
    let _ = writeln!(o, "<DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">");
    for &i in &ids {
        let _ = writeln!(o, "{:e}", p.radius[i]);
    }
    let _ = writeln!(o, "</DataArray>");
    for (name, v) in [("velocity", &p.vel), ("force", &p.contact_force)] {
        let _ = writeln!(o, "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">");
        for &i in &ids {
            let _ = writeln!(o, "{:e} {:e} 0", v[i].x, v[i].y);
        }
        let _ = writeln!(o, "</DataArray>");
    }
    let _ = writeln!(o, "<DataArray type=\"UInt32\" Name=\"intact_bonds\" format=\"ascii\">");
    for &i in &ids {
        let _ = writeln!(o, "{}", intact[i]);
    }
    let _ = writeln!(o, "</DataArray>\n<DataArray type=\"UInt8\" Name=\"wall\" format=\"ascii\">");
    for &i in &ids {
        let _ = writeln!(o, "{}", u8::from(p.group[i] != Group::Material));
    }
    let _ = writeln!(o, "</DataArray>\n</PointData>");
    let _ = writeln!(o, "<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for k in 0..np {
        let _ = writeln!(o, "{k}");
    }
    for b in &bonds {
        let _ = writeln!(o, "{} {}", point_of[b.i as usize], point_of[b.j as usize]);
    }
    let _ = writeln!(o, "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    for k in 1..=np {
        let _ = writeln!(o, "{k}");
    }
    for k in 1..=nb {
        let _ = writeln!(o, "{}", np + 2 * k);
    }
    let _ = writeln!(o, "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">");
    for _ in 0..np {
        let _ = writeln!(o, "1");
    }
    for _ in 0..nb {
        let _ = writeln!(o, "3");
    }
    let _ = writeln!(o, "</DataArray>\n</Cells>");
    let _ = writeln!(o, "<CellData Scalars=\"kind\">\n<DataArray type=\"UInt8\" Name=\"kind\" format=\"ascii\">");
    for _ in 0..np {
        let _ = writeln!(o, "{KIND_PARTICLE}");
    }
    for b in &bonds {
        let k = match b.state {
            BondState::Intact => KIND_BOND_INTACT,
            BondState::Tension => KIND_BOND_TENSION,
            BondState::Shear => KIND_BOND_SHEAR,
        };
        let _ = writeln!(o, "{k}");
    }
    let _ = writeln!(o, "</DataArray>\n<DataArray type=\"Int64\" Name=\"break_step\" format=\"ascii\">");
    for _ in 0..np {
        let _ = writeln!(o, "-1");
    }
    for b in &bonds {
        let v = if b.state == BondState::Intact { -1 } else { b.broken_step as i64 };
        let _ = writeln!(o, "{v}");
    }
    let _ = writeln!(o, "</DataArray>\n</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>");
    o
}

/// A time series of frames in one folder: `frame_NNNNNNNNNN.vtu` (by step) and
/// `series.pvd`, both written atomically (the collection is rewritten after each frame).
#[derive(Clone, Debug, Default)]
pub struct VtkSeries {
    frames: Vec<(f64, String)>,
}

impl VtkSeries {
    /// An empty series.
    pub fn new() -> Self {
        VtkSeries::default()
    }

    /// The series already in `dir` (read from its `series.pvd`, if any), so that a resumed
    /// run appends to it.
    pub fn existing(dir: &Path) -> Self {
        let mut frames = Vec::new();
        if let Ok(text) = std::fs::read_to_string(dir.join("series.pvd")) {
            for line in text.lines() {
                let attr = |key: &str| {
                    let start = line.find(&format!("{key}=\""))? + key.len() + 2;
                    let end = line[start..].find('"')? + start;
                    Some(line[start..end].to_string())
                };
                if let (Some(t), Some(f)) = (attr("timestep"), attr("file")) {
                    if let Ok(t) = t.parse::<f64>() {
                        frames.push((t, f));
                    }
                }
            }
        }
        VtkSeries { frames }
    }

    /// The frames: (simulated time in s, file name in the series folder).
    pub fn frames(&self) -> &[(f64, String)] {
        &self.frames
    }

    /// Number of frames written.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when no frame was written.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Writes the frame of the current state into `dir` (created) and updates the `.pvd`.
    pub fn write_frame(&mut self, dir: &Path, s: &System) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let name = format!("frame_{:010}.vtu", s.step);
        write_atomic(&dir.join(&name), frame_vtu(s).as_bytes())?;
        self.frames.retain(|f| f.1 != name);
        self.frames.push((s.time, name));
        let mut pvd = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n<Collection>\n",
        );
        for (t, f) in &self.frames {
            let _ = writeln!(pvd, "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>");
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&dir.join("series.pvd"), pvd.as_bytes())
    }
}

/// A frame read back from a `.vtu` written by [`frame_vtu`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Particle centres (m).
    pub points: Vec<(f64, f64)>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// 1 for wall particles.
    pub wall: Vec<u8>,
    /// Bonds: point indices and kind ([`KIND_BOND_INTACT`], [`KIND_BOND_TENSION`], [`KIND_BOND_SHEAR`]).
    pub bonds: Vec<(usize, usize, u8)>,
}

/// Why a `.vtu` frame could not be read back ([`Frame::parse`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum VtkParseError {
    /// A section or array the frame must have is absent.
    #[error("no {0}")]
    Missing(&'static str),
    /// An array's opening tag has no `>`.
    #[error("unterminated tag")]
    UnterminatedTag,
    /// An array without its `</DataArray>`.
    #[error("unterminated DataArray")]
    UnterminatedDataArray,
    /// A value of an array that is no number of its type.
    #[error("bad number `{text}` in {array}")]
    BadNumber {
        /// The value as written.
        text: String,
        /// The array (`Points`, `radius`, ...).
        array: &'static str,
    },
    /// The arrays' lengths do not fit one set of points and bonds.
    #[error("array sizes do not agree")]
    SizeMismatch,
}

fn data_array<'a>(text: &'a str, open: &'static str) -> Result<&'a str, VtkParseError> {
    let start = text.find(open).ok_or(VtkParseError::Missing(open))?;
    let body = start + text[start..].find('>').ok_or(VtkParseError::UnterminatedTag)? + 1;
    let end = body + text[body..].find("</DataArray>").ok_or(VtkParseError::UnterminatedDataArray)?;
    Ok(&text[body..end])
}

fn numbers<T: std::str::FromStr>(s: &str, array: &'static str) -> Result<Vec<T>, VtkParseError> {
    s.split_whitespace()
        .map(|t| t.parse::<T>().map_err(|_| VtkParseError::BadNumber { text: t.to_string(), array }))
        .collect()
}

impl Frame {
    /// Parses a frame written by [`frame_vtu`].
    pub fn parse(text: &str) -> Result<Frame, VtkParseError> {
        let pts_at = text.find("<Points>").ok_or(VtkParseError::Missing("<Points>"))?;
        let coords: Vec<f64> = numbers(data_array(&text[pts_at..], "<DataArray")?, "Points")?;
        let points: Vec<(f64, f64)> = coords.chunks_exact(3).map(|c| (c[0], c[1])).collect();
        let radius: Vec<f64> = numbers(data_array(text, "Name=\"radius\"")?, "radius")?;
        let wall: Vec<u8> = numbers(data_array(text, "Name=\"wall\"")?, "wall")?;
        let conn: Vec<usize> = numbers(data_array(text, "Name=\"connectivity\"")?, "connectivity")?;
        let kind: Vec<u8> = numbers(data_array(text, "Name=\"kind\"")?, "kind")?;
        let np = points.len();
        if radius.len() != np || wall.len() != np || kind.len() < np || conn.len() != np + 2 * (kind.len() - np) {
            return Err(VtkParseError::SizeMismatch);
        }
        let bonds = (0..kind.len() - np)
            .map(|k| (conn[np + 2 * k], conn[np + 2 * k + 1], kind[np + k]))
            .filter(|b| b.0 < np && b.1 < np)
            .collect();
        Ok(Frame { points, radius, wall, bonds })
    }
}
