//! Checkpoints of the compression phase: the whole state in a versioned binary file.
//!
//! A checkpoint holds the resolved deck and everything the compression loop needs to go
//! on exactly as if it had never stopped: every particle array, the Verlet list with the
//! pair history (xi, bond state, bond ids) and its build positions, the bonds with their
//! states and break records, the dynamics parameters, the step, time and strain, and the
//! loop's bookkeeping (records so far, peak, early-stop state). There is no random state
//! to save: random numbers are drawn only for the radii and the deposition, before
//! compression. Reals are stored as their IEEE-754 bits, so a resumed run is
//! byte-identical to an uninterrupted one (`tests/checkpoint.rs`).
//!
//! Layout: `BDEMCKPT` (8 bytes), format version (u32 LE), payload length (u64 LE),
//! payload, sha256 of everything before it (32 bytes). A foreign file, another version, a
//! truncated or corrupted file is refused with a message that says which. Files are
//! written atomically (temporary name, fsync, rename), so a kill during the write leaves
//! the previous checkpoint intact.

use crate::deck::Deck;
use crate::physics::bond::{Bond, BondList, BondState, BreakRecord};
use crate::physics::boundary::WallLayout;
use crate::physics::law::{BreakMode, ContactParams, PairState};
use crate::physics::math::{Real, Vec2};
use crate::physics::neighbor::{NeighborList, Pair};
use crate::physics::particles::{Group, Motion, Particles};
use crate::physics::system::{PhaseTimes, SimParams, System};
use crate::protocol::{LoadingPhase, PhaseSteps, Record};
use sha2::{Digest, Sha256};
use std::path::Path;

/// File magic.
pub const MAGIC: &[u8; 8] = b"BDEMCKPT";
/// Format version written by this build. 2 keeps each record's bottom-wall stress
/// (`Record::sigma_yy_bottom_wall_pa`); this build also reads version 1, whose records
/// did not have it (read as NaN: the indicator is then undefined for those records).
pub const FORMAT_VERSION: u32 = 2;
/// The oldest format version this build reads.
pub const OLDEST_VERSION: u32 = 1;
/// File name of the checkpoint in a run folder.
pub const FILE_NAME: &str = "checkpoint.bin";

/// Why a checkpoint could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// File system error.
    #[error("cannot read checkpoint {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a bdem checkpoint.
    #[error("{0} is not a bdem checkpoint (no BDEMCKPT header)")]
    Foreign(String),
    /// Another format version.
    #[error("{path} is a checkpoint of format version {found}; this bdem reads versions {OLDEST_VERSION} to {FORMAT_VERSION}")]
    Version {
        /// The file.
        path: String,
        /// Its version.
        found: u32,
    },
    /// Shorter than its header says.
    #[error("{path} is truncated: {got} bytes, the header announces {expected}")]
    Truncated {
        /// The file.
        path: String,
        /// Bytes announced.
        expected: u64,
        /// Bytes found.
        got: u64,
    },
    /// The checksum does not match.
    #[error("{0} is corrupted: its sha256 does not match its contents")]
    Corrupt(String),
    /// The payload does not decode.
    #[error("{path} cannot be decoded: {message}")]
    Decode {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
}

struct Enc(Vec<u8>);

impl Enc {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: Real) {
        self.u64(v.to_bits());
    }
    fn vec2(&mut self, v: Vec2) {
        self.f64(v.x);
        self.f64(v.y);
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn bytes(&mut self, b: &[u8]) {
        self.len(b.len());
        self.0.extend_from_slice(b);
    }
    fn params(&mut self, p: &ContactParams) {
        for v in [p.k_r, p.k_a, p.k_t, p.d_crit, p.mu] {
            self.f64(v);
        }
        self.u32(p.rotation);
    }
}

struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

type DResult<T> = Result<T, String>;

impl Dec<'_> {
    fn take(&mut self, n: usize) -> DResult<&[u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len()).ok_or("unexpected end of payload")?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> DResult<u8> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> DResult<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> DResult<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn f64(&mut self) -> DResult<Real> {
        Ok(Real::from_bits(self.u64()?))
    }
    fn vec2(&mut self) -> DResult<Vec2> {
        Ok(Vec2::new(self.f64()?, self.f64()?))
    }
    fn len(&mut self) -> DResult<usize> {
        let n = self.u64()?;
        // No length can exceed the bytes left (every element takes at least one byte).
        if n > (self.b.len() - self.at) as u64 {
            return Err(format!("length {n} exceeds the payload"));
        }
        Ok(n as usize)
    }
    fn bytes(&mut self) -> DResult<Vec<u8>> {
        let n = self.len()?;
        Ok(self.take(n)?.to_vec())
    }
    fn params(&mut self) -> DResult<ContactParams> {
        Ok(ContactParams {
            k_r: self.f64()?,
            k_a: self.f64()?,
            k_t: self.f64()?,
            d_crit: self.f64()?,
            mu: self.f64()?,
            rotation: self.u32()?,
            _pad: 0,
        })
    }
    fn vec<T>(&mut self, mut f: impl FnMut(&mut Self) -> DResult<T>) -> DResult<Vec<T>> {
        let n = self.len()?;
        (0..n).map(|_| f(self)).collect()
    }
}

fn group_code(g: Group) -> u8 {
    g as u8
}

fn group_from(c: u8) -> DResult<Group> {
    Ok(match c {
        0 => Group::Material,
        1 => Group::Bottom,
        2 => Group::Top,
        3 => Group::Left,
        4 => Group::Right,
        _ => return Err(format!("bad group code {c}")),
    })
}

fn mode_code(m: BreakMode) -> u8 {
    match m {
        BreakMode::Tension => 1,
        BreakMode::Shear => 2,
    }
}

fn mode_from(c: u8) -> DResult<BreakMode> {
    match c {
        1 => Ok(BreakMode::Tension),
        2 => Ok(BreakMode::Shear),
        _ => Err(format!("bad break mode {c}")),
    }
}

fn encode(deck: &Deck, c: &LoadingPhase) -> Vec<u8> {
    let mut e = Enc(Vec::with_capacity(1 << 16));
    e.bytes(deck.to_toml().as_bytes());
    let s = &c.system;
    let p = &s.particles;
    e.len(p.len());
    for i in 0..p.len() {
        e.vec2(p.pos[i]);
        e.vec2(p.vel[i]);
        e.vec2(p.acc[i]);
        e.vec2(p.contact_force[i]);
        e.f64(p.radius[i]);
        e.f64(p.mass[i]);
        e.f64(p.inv_mass[i]);
        e.f64(p.damping[i]);
        e.u8(u8::from(p.motion[i] == Motion::Prescribed));
        e.u8(u8::from(p.bondable[i]));
        e.u8(group_code(p.group[i]));
        e.u8(u8::from(p.active[i]));
    }
    let nl = &s.neighbors;
    e.len(nl.pairs.len());
    for (k, pr) in nl.pairs.iter().enumerate() {
        e.u32(pr.i);
        e.u32(pr.j);
        e.u32(pr.bond);
        e.u32(pr.class);
        e.vec2(pr.state.xi);
        e.u32(pr.state.bonded);
        e.vec2(s.pair_force[k]);
    }
    for v in [&nl.i_start, &nl.j_start, &nl.j_pairs] {
        e.len(v.len());
        for &x in v.iter() {
            e.u32(x);
        }
    }
    e.len(nl.ref_pos.len());
    for &r in &nl.ref_pos {
        e.vec2(r);
    }
    e.f64(nl.skin);
    e.f64(nl.reach);
    e.u64(nl.builds);
    e.u64(nl.lost_bonds);
    let b = &s.bonds;
    e.len(b.bonds.len());
    for bd in &b.bonds {
        e.u32(bd.i);
        e.u32(bd.j);
        e.u8(match bd.state {
            BondState::Intact => 0,
            BondState::Tension => 1,
            BondState::Shear => 2,
        });
        e.u64(bd.broken_step);
    }
    e.len(b.breaks.len());
    for r in &b.breaks {
        e.u64(r.step);
        e.f64(r.time_s);
        e.u32(r.i);
        e.u32(r.j);
        e.u8(mode_code(r.mode));
        e.f64(r.x_m);
        e.f64(r.y_m);
        e.f64(r.eps_yy);
    }
    e.params(&s.params.material);
    e.params(&s.params.wall);
    e.vec2(s.params.gravity);
    e.f64(s.params.dt);
    e.f64(s.params.skin);
    e.u64(s.step);
    e.f64(s.time);
    e.f64(s.current_strain);
    // The loop's bookkeeping.
    let w = &c.walls;
    for v in [w.width, w.height, w.radius, w.spacing, w.margin] {
        e.f64(v);
    }
    e.u64(c.steps.settle);
    e.u64(c.steps.post_bond);
    e.u64(c.steps.compression);
    e.u64(c.n_bonds as u64);
    e.u64(c.broken_before.0 as u64);
    e.u64(c.broken_before.1 as u64);
    e.f64(c.area);
    e.f64(c.h0);
    e.u64(c.interval);
    e.u64(c.top as u64);
    e.u64(c.bottom as u64);
    e.len(c.records.len());
    for r in &c.records {
        for v in [r.eps_yy, r.sigma_yy_contacts_pa, r.sigma_yy_wall_pa, r.sigma_xx_contacts_pa, r.sigma_xy_contacts_pa]
        {
            e.f64(v);
        }
        e.u64(r.bonds_intact as u64);
        e.u64(r.broken_tension as u64);
        e.u64(r.broken_shear as u64);
        e.f64(r.kinetic_energy_j);
        e.u64(r.step);
        e.f64(r.time_s);
        e.f64(r.sigma_yy_bottom_wall_pa);
    }
    e.f64(c.peak);
    match c.below_since {
        Some(v) => {
            e.u8(1);
            e.f64(v);
        }
        None => e.u8(0),
    }
    e.u8(u8::from(c.done));
    e.0
}

fn decode(payload: &[u8], version: u32) -> DResult<(Deck, LoadingPhase)> {
    let mut d = Dec { b: payload, at: 0 };
    let text = String::from_utf8(d.bytes()?).map_err(|_| "deck is not UTF-8")?;
    let deck = Deck::from_toml(&text).map_err(|e| format!("stored deck: {e}"))?;
    let n = d.len()?;
    let mut p = Particles::default();
    for _ in 0..n {
        p.pos.push(d.vec2()?);
        p.vel.push(d.vec2()?);
        p.acc.push(d.vec2()?);
        p.contact_force.push(d.vec2()?);
        p.radius.push(d.f64()?);
        p.mass.push(d.f64()?);
        p.inv_mass.push(d.f64()?);
        p.damping.push(d.f64()?);
        p.motion.push(if d.u8()? == 1 { Motion::Prescribed } else { Motion::Dynamic });
        p.bondable.push(d.u8()? == 1);
        p.group.push(group_from(d.u8()?)?);
        p.active.push(d.u8()? == 1);
    }
    let np = d.len()?;
    let mut pairs = Vec::with_capacity(np);
    let mut pair_force = Vec::with_capacity(np);
    for _ in 0..np {
        let (i, j, bond, class) = (d.u32()?, d.u32()?, d.u32()?, d.u32()?);
        if i as usize >= n || j as usize >= n {
            return Err(format!("pair ({i}, {j}) out of range"));
        }
        let xi = d.vec2()?;
        let bonded = d.u32()?;
        pairs.push(Pair { i, j, bond, class, state: PairState { xi, bonded, _pad: 0 } });
        pair_force.push(d.vec2()?);
    }
    let mut idx = || d.vec(|d| d.u32());
    let (i_start, j_start, j_pairs) = (idx()?, idx()?, idx()?);
    if i_start.len() != n + 1 || j_start.len() != n + 1 || j_pairs.len() != np {
        return Err("neighbour index sizes do not match".into());
    }
    let ref_pos = d.vec(|d| d.vec2())?;
    let (skin, reach, builds, lost_bonds) = (d.f64()?, d.f64()?, d.u64()?, d.u64()?);
    let neighbors = NeighborList { pairs, i_start, j_start, j_pairs, ref_pos, skin, reach, builds, lost_bonds };
    let bonds = d.vec(|d| {
        let (i, j) = (d.u32()?, d.u32()?);
        let state = match d.u8()? {
            0 => BondState::Intact,
            1 => BondState::Tension,
            2 => BondState::Shear,
            c => return Err(format!("bad bond state {c}")),
        };
        Ok(Bond { i, j, state, broken_step: d.u64()? })
    })?;
    let breaks = d.vec(|d| {
        Ok(BreakRecord {
            step: d.u64()?,
            time_s: d.f64()?,
            i: d.u32()?,
            j: d.u32()?,
            mode: mode_from(d.u8()?)?,
            x_m: d.f64()?,
            y_m: d.f64()?,
            eps_yy: d.f64()?,
        })
    })?;
    let params =
        SimParams { material: d.params()?, wall: d.params()?, gravity: d.vec2()?, dt: d.f64()?, skin: d.f64()? };
    let events = vec![0u8; np];
    let system = System {
        particles: p,
        neighbors,
        bonds: BondList::restore(n, bonds, breaks),
        params,
        pair_force,
        events,
        step: d.u64()?,
        time: d.f64()?,
        current_strain: d.f64()?,
        times: PhaseTimes::default(),
        // not stored: the deck's (set below)
        local_damping: 0.0,
    };
    let walls = WallLayout { width: d.f64()?, height: d.f64()?, radius: d.f64()?, spacing: d.f64()?, margin: d.f64()? };
    let steps = PhaseSteps { settle: d.u64()?, post_bond: d.u64()?, compression: d.u64()? };
    let n_bonds = d.u64()? as usize;
    let broken_before = (d.u64()? as usize, d.u64()? as usize);
    let (area, h0, interval) = (d.f64()?, d.f64()?, d.u64()?);
    let (top, bottom) = (d.u64()? as usize, d.u64()? as usize);
    let records = d.vec(|d| {
        Ok(Record {
            eps_yy: d.f64()?,
            sigma_yy_contacts_pa: d.f64()?,
            sigma_yy_wall_pa: d.f64()?,
            sigma_xx_contacts_pa: d.f64()?,
            sigma_xy_contacts_pa: d.f64()?,
            bonds_intact: d.u64()? as usize,
            broken_tension: d.u64()? as usize,
            broken_shear: d.u64()? as usize,
            kinetic_energy_j: d.f64()?,
            step: d.u64()?,
            time_s: d.f64()?,
            sigma_yy_bottom_wall_pa: if version >= 2 { d.f64()? } else { Real::NAN },
        })
    })?;
    let peak = d.f64()?;
    let below_since = if d.u8()? == 1 { Some(d.f64()?) } else { None };
    let done = d.u8()? == 1;
    if d.at != payload.len() {
        return Err(format!("{} bytes left over after the payload", payload.len() - d.at));
    }
    if records.is_empty() || top >= n || bottom >= n {
        return Err("inconsistent loop state".into());
    }
    let plan = crate::protocol::LoadingPlan::of(&deck);
    let mut c = LoadingPhase {
        watchdog: plan.watchdog.clone(),
        plan,
        system,
        walls,
        steps,
        n_bonds,
        broken_before,
        area,
        h0,
        interval,
        top,
        bottom,
        records,
        peak,
        below_since,
        done,
    };
    c.system.local_damping = deck.damping().local_alpha();
    Ok((deck, c))
}

/// The bytes of a checkpoint of `c` (header, payload, checksum).
pub fn to_bytes(deck: &Deck, c: &LoadingPhase) -> Vec<u8> {
    let payload = encode(deck, c);
    let mut out = Vec::with_capacity(payload.len() + 52);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = Sha256::digest(&out);
    out.extend_from_slice(&sum);
    out
}

/// Reads a checkpoint from bytes (`name` is used in messages).
pub fn from_bytes(bytes: &[u8], name: &str) -> Result<(Deck, LoadingPhase), CheckpointError> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(CheckpointError::Foreign(name.to_string()));
    }
    if bytes.len() < 20 {
        return Err(CheckpointError::Truncated { path: name.to_string(), expected: 52, got: bytes.len() as u64 });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if !(OLDEST_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(CheckpointError::Version { path: name.to_string(), found: version });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let expected = 20u64.saturating_add(len).saturating_add(32);
    if (bytes.len() as u64) != expected {
        return Err(CheckpointError::Truncated { path: name.to_string(), expected, got: bytes.len() as u64 });
    }
    let body = 20 + len as usize;
    if Sha256::digest(&bytes[..body]).as_slice() != &bytes[body..] {
        return Err(CheckpointError::Corrupt(name.to_string()));
    }
    decode(&bytes[20..body], version).map_err(|message| CheckpointError::Decode { path: name.to_string(), message })
}

/// Writes a checkpoint atomically to `path`.
pub fn write(path: &Path, deck: &Deck, c: &LoadingPhase) -> std::io::Result<()> {
    crate::output::write_atomic(path, &to_bytes(deck, c))
}

/// Reads the checkpoint at `path`.
pub fn read(path: &Path) -> Result<(Deck, LoadingPhase), CheckpointError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io { path: name.clone(), source })?;
    from_bytes(&bytes, &name)
}
