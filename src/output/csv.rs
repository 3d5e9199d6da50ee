//! CSV tables of a run: `stress_strain.csv` and `breaks.csv`.
//!
//! Numbers are written with Rust's shortest round-trip formatting (`{:e}` for reals), so
//! the text is a pure function of the values: the same run gives the same bytes.

use crate::bond::BreakRecord;
use crate::law::BreakMode;
use crate::protocol::uniaxial::Record;
use std::fmt::Write;

/// Header of `stress_strain.csv` (units in the names).
pub const STRESS_STRAIN_HEADER: &str =
    "eps_yy,sigma_yy_contacts_pa,sigma_yy_wall_pa,sigma_xx_contacts_pa,sigma_xy_contacts_pa,\
bonds_intact,broken_tension,broken_shear,kinetic_energy_j,step,time_s,sigma_yy_bottom_wall_pa";

/// Header of `breaks.csv`.
pub const BREAKS_HEADER: &str = "step,time_s,eps_yy,i,j,mode,x_m,y_m";

/// The text of `stress_strain.csv`.
pub fn stress_strain_csv(records: &[Record]) -> String {
    let mut s = String::with_capacity(160 * (records.len() + 1));
    s.push_str(STRESS_STRAIN_HEADER);
    s.push('\n');
    for r in records {
        let _ = writeln!(
            s,
            "{:e},{:e},{:e},{:e},{:e},{},{},{},{:e},{},{:e},{:e}",
            r.eps_yy,
            r.sigma_yy_contacts_pa,
            r.sigma_yy_wall_pa,
            r.sigma_xx_contacts_pa,
            r.sigma_xy_contacts_pa,
            r.bonds_intact,
            r.broken_tension,
            r.broken_shear,
            r.kinetic_energy_j,
            r.step,
            r.time_s,
            r.sigma_yy_bottom_wall_pa
        );
    }
    s
}

/// The text of `breaks.csv`.
pub fn breaks_csv(breaks: &[BreakRecord]) -> String {
    let mut s = String::with_capacity(80 * (breaks.len() + 1));
    s.push_str(BREAKS_HEADER);
    s.push('\n');
    for b in breaks {
        let mode = match b.mode {
            BreakMode::Tension => "tension",
            BreakMode::Shear => "shear",
        };
        let _ =
            writeln!(s, "{},{:e},{:e},{},{},{},{:e},{:e}", b.step, b.time_s, b.eps_yy, b.i, b.j, mode, b.x_m, b.y_m);
    }
    s
}
