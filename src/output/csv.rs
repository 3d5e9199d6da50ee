//! CSV tables, written and read through the `csv` crate with one serde record type per
//! file kind: here the tables of a run, `stress_strain.csv` ([`StressStrainRow`]) and
//! `breaks.csv` ([`BreakRow`]), and the helpers every CSV file of bdem goes through
//! ([`write_table`], [`read_table`], [`columns`], the number forms [`sci`], [`sci_opt`],
//! [`sci_seq`], [`fixed3`]); `results.csv` of a study has its record in
//! [`crate::study::results`], the validation tables theirs in [`crate::validate::report`]
//! and [`crate::validate::yade_sample`].
//!
//! A record's field names are its file's column names (units in the names), in column
//! order; the header is taken from them ([`columns`]), so it is written even above no row.
//! Reals are written with Rust's shortest round-trip `{:e}` ([`sci`]: `1e-3`, `2.5e9`,
//! `0e0`, `NaN`), integers plainly, so the text is a pure function of the values: the same
//! run gives the same bytes. A reader takes the columns by header name (unknown columns
//! are ignored; a column added later is an `Option`, None in older files).

use crate::physics::bond::BreakRecord;
use crate::physics::law::BreakMode;
use crate::protocol::Record;
use serde::de::{DeserializeOwned, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use std::path::Path;

/// One row of `stress_strain.csv`: a record of the compression (SI units, compression
/// positive), written every `loading.record_every_strain`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StressStrainRow {
    /// `eps_yy`: strain (h0 - h)/h0 (-).
    #[serde(serialize_with = "sci")]
    pub eps_yy: f64,
    /// `sigma_yy_contacts_pa`: sigma_yy from the contacts, P&C average (Pa).
    #[serde(serialize_with = "sci")]
    pub sigma_yy_contacts_pa: f64,
    /// `sigma_yy_wall_pa`: sigma_yy from the top wall's reaction (Pa).
    #[serde(serialize_with = "sci")]
    pub sigma_yy_wall_pa: f64,
    /// `sigma_xx_contacts_pa`: sigma_xx from the contacts (Pa).
    #[serde(serialize_with = "sci")]
    pub sigma_xx_contacts_pa: f64,
    /// `sigma_xy_contacts_pa`: sigma_xy from the contacts, symmetrised (Pa).
    #[serde(serialize_with = "sci")]
    pub sigma_xy_contacts_pa: f64,
    /// `bonds_intact`: bonds intact (count).
    pub bonds_intact: usize,
    /// `broken_tension`: bonds broken in tension since bonding (count).
    pub broken_tension: usize,
    /// `broken_shear`: bonds broken in shear since bonding (count).
    pub broken_shear: usize,
    /// `kinetic_energy_j`: kinetic energy of the material particles (J).
    #[serde(serialize_with = "sci")]
    pub kinetic_energy_j: f64,
    /// `step`: step number.
    pub step: u64,
    /// `time_s`: simulated time (s).
    #[serde(serialize_with = "sci")]
    pub time_s: f64,
    /// `sigma_yy_bottom_wall_pa`: sigma_yy from the bottom wall's reaction (Pa); None in
    /// files of runs recorded before bdem kept it (they have no such column).
    #[serde(serialize_with = "sci_opt")]
    pub sigma_yy_bottom_wall_pa: Option<f64>,
}

impl From<&Record> for StressStrainRow {
    fn from(r: &Record) -> StressStrainRow {
        StressStrainRow {
            eps_yy: r.eps_yy,
            sigma_yy_contacts_pa: r.sigma_yy_contacts_pa,
            sigma_yy_wall_pa: r.sigma_yy_wall_pa,
            sigma_xx_contacts_pa: r.sigma_xx_contacts_pa,
            sigma_xy_contacts_pa: r.sigma_xy_contacts_pa,
            bonds_intact: r.bonds_intact,
            broken_tension: r.broken_tension,
            broken_shear: r.broken_shear,
            kinetic_energy_j: r.kinetic_energy_j,
            step: r.step,
            time_s: r.time_s,
            sigma_yy_bottom_wall_pa: Some(r.sigma_yy_bottom_wall_pa),
        }
    }
}

/// One row of `breaks.csv`: a broken bond.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BreakRow {
    /// `step`: step at which the bond broke.
    pub step: u64,
    /// `time_s`: simulated time (s).
    #[serde(serialize_with = "sci")]
    pub time_s: f64,
    /// `eps_yy`: strain at the break (-, 0 before compression starts).
    #[serde(serialize_with = "sci")]
    pub eps_yy: f64,
    /// `i`: first particle (index).
    pub i: u32,
    /// `j`: second particle (index).
    pub j: u32,
    /// `mode`: `tension` or `shear`.
    pub mode: BreakMode,
    /// `x_m`: x of the midpoint of the two centres (m).
    #[serde(serialize_with = "sci")]
    pub x_m: f64,
    /// `y_m`: y of the midpoint of the two centres (m).
    #[serde(serialize_with = "sci")]
    pub y_m: f64,
}

impl From<&BreakRecord> for BreakRow {
    fn from(b: &BreakRecord) -> BreakRow {
        BreakRow {
            step: b.step,
            time_s: b.time_s,
            eps_yy: b.eps_yy,
            i: b.i,
            j: b.j,
            mode: b.mode,
            x_m: b.x_m,
            y_m: b.y_m,
        }
    }
}

/// The text of `stress_strain.csv`.
pub fn stress_strain_csv(records: &[Record]) -> String {
    write_table(columns::<StressStrainRow>(), records.iter().map(StressStrainRow::from))
}

/// The text of `breaks.csv`.
pub fn breaks_csv(breaks: &[BreakRecord]) -> String {
    write_table(columns::<BreakRow>(), breaks.iter().map(BreakRow::from))
}

/// Why a CSV table could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The text is no table of the expected rows (the csv reader's message: the line, the
    /// field, what was expected).
    #[error("{0}")]
    Table(#[from] ::csv::Error),
    /// The same, in a file.
    #[error("{path}: {source}")]
    TableIn {
        /// The file.
        path: String,
        /// The csv reader's error.
        source: ::csv::Error,
    },
    /// A column that must hold numbers holds something else.
    #[error("{path}: line {line}: {column} = `{value}` is no number")]
    NotANumber {
        /// The file.
        path: String,
        /// Its line (1-based).
        line: u64,
        /// What the column is ("axis mu").
        column: String,
        /// The field as written.
        value: String,
    },
}

/// The rows of `run_dir/stress_strain.csv`; the error names the file.
pub fn read_stress_strain(run_dir: &Path) -> Result<Vec<StressStrainRow>, CsvError> {
    let p = run_dir.join("stress_strain.csv");
    let path = || p.display().to_string();
    let text = std::fs::read_to_string(&p).map_err(|source| CsvError::Read { path: path(), source })?;
    read_table(&text).map_err(|e| match e {
        CsvError::Table(source) => CsvError::TableIn { path: path(), source },
        other => other,
    })
}

/// The column names of the record type `R`, in order: its serde field names (renames
/// applied, fields skipped in deserialisation left out), as read from its derived
/// `Deserialize` (which hands them to the deserializer). Empty for a type that is no struct.
pub fn columns<R: DeserializeOwned>() -> &'static [&'static str] {
    /// A deserializer that only keeps the field names it is given.
    struct Names<'a>(&'a mut &'static [&'static str]);
    impl<'de> serde::Deserializer<'de> for Names<'_> {
        type Error = serde::de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(serde::de::Error::custom("not a struct"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = fields;
            Err(serde::de::Error::custom("field names only"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
        }
    }
    let mut names: &'static [&'static str] = &[];
    let _ = R::deserialize(Names(&mut names));
    names
}

/// CSV text: the `header` line, then one line per row (csv's serde serializer: fields in
/// order, a nested sequence as consecutive fields; quotes only around a field holding a
/// comma, a quote or a line break; `\n` after every line).
pub fn write_table<R: Serialize, H: AsRef<[u8]>>(
    header: impl IntoIterator<Item = H>,
    rows: impl IntoIterator<Item = R>,
) -> String {
    let mut w = ::csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.write_record(header).expect("a header writes into memory");
    for r in rows {
        w.serialize(r).expect("a record of scalars serialises");
    }
    String::from_utf8(w.into_inner().expect("memory flushes")).expect("CSV of UTF-8 fields")
}

/// The rows of CSV `text`, each deserialised by header name into `R` (columns not in `R`
/// ignored); the error says the line and the column.
pub fn read_table<R: DeserializeOwned>(text: &str) -> Result<Vec<R>, CsvError> {
    Ok(::csv::Reader::from_reader(text.as_bytes()).deserialize().collect::<Result<_, _>>()?)
}

/// Serialises a real as Rust's shortest round-trip `{:e}` (`1e-3`, `-2.5e9`, `0e0`,
/// `NaN`, `inf`); read back by the plain f64 parser.
pub fn sci<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&format_args!("{x:e}"))
}

/// [`sci`] of an optional real; an empty field for None (read back as None).
pub fn sci_opt<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match x {
        Some(v) => sci(v, s),
        None => s.serialize_str(""),
    }
}

/// Serialises a real with 3 decimals, `{:.3}` (wall times in s: `1.235`).
pub fn fixed3<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&format_args!("{x:.3}"))
}

/// Serialises reals as consecutive [`sci`] fields.
pub fn sci_seq<S: Serializer>(xs: &[f64], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(xs.iter().map(|x| format!("{x:e}")))
}

#[cfg(test)]
mod tests;
