//! Deck validation: every refusal names the key, the value and the allowed range.

use super::error::{integer_allowed, DeckError, MAX_PARTICLES};
use super::Deck;
use crate::physics::math::Real;
use std::f64::consts::PI;

/// Densest packing fraction assumed when checking that N particles fit in the box
/// (hexagonal packing of equal discs is 0.907; a random polydisperse packing is lower).
pub const MAX_PACKING_FRACTION: Real = 0.9;

struct Checker {
    errors: Vec<DeckError>,
}

impl Checker {
    fn range(&mut self, key: &str, value: Real, ok: bool, allowed: &str) {
        if !value.is_finite() || !ok {
            self.errors.push(DeckError::Range { key: key.into(), value: format!("{value}"), allowed: allowed.into() });
        }
    }
    fn positive(&mut self, key: &str, v: Real) {
        self.range(key, v, v > 0.0, "a finite number > 0");
    }
    fn non_negative(&mut self, key: &str, v: Real) {
        self.range(key, v, v >= 0.0, "a finite number >= 0");
    }
}

impl Deck {
    /// Checks every value; returns all problems found, each naming its key.
    pub fn validate(&self) -> Result<(), DeckError> {
        let mut c = Checker { errors: Vec::new() };
        if self.version != super::DECK_VERSION {
            c.errors.push(DeckError::Range {
                key: "version".into(),
                value: self.version.to_string(),
                allowed: format!("{} (the deck format this bdem reads)", super::DECK_VERSION),
            });
        }
        let s = &self.sample;
        if s.n_particles == 0 || s.n_particles > MAX_PARTICLES {
            let key = "sample.n_particles";
            c.errors.push(DeckError::Range {
                key: key.into(),
                value: s.n_particles.to_string(),
                allowed: integer_allowed(key).expect("n_particles has its range"),
            });
        }
        c.positive("sample.r_min_m", s.r_min_m);
        c.range(
            "sample.r_max_m",
            s.r_max_m,
            s.r_max_m >= s.r_min_m && s.r_max_m > 0.0,
            &format!(">= sample.r_min_m ({})", s.r_min_m),
        );
        c.positive("sample.density_kg_per_m3", s.density_kg_per_m3);
        c.positive("sample.box_width_m", s.box_width_m);
        c.positive("sample.box_height_m", s.box_height_m);
        if let Some(t) = s.thickness_m {
            c.positive("sample.thickness_m", t);
        }
        let k = &self.contact;
        c.positive("contact.k_r_n_per_m", k.k_r_n_per_m);
        c.non_negative("contact.k_a_n_per_m", k.k_a_n_per_m);
        c.non_negative("contact.k_t_over_k_r", k.k_t_over_k_r);
        c.non_negative("contact.d_crit_over_r_max", k.d_crit_over_r_max);
        c.non_negative("contact.mu", k.mu);
        if let Some(m) = k.mu_wall {
            c.non_negative("contact.mu_wall", m);
        }
        let d = &self.damping;
        c.non_negative("damping.gamma", d.gamma);
        if d.model == crate::physics::damping::DampingModel::Local {
            c.range(
                "damping.gamma",
                d.gamma,
                (0.0..1.0).contains(&d.gamma),
                "a number from 0 up to (not including) 1 with damping.model = \"local\" (the fraction of the force taken off)",
            );
        }
        c.non_negative("damping.c_kg_per_s", d.c_kg_per_s);
        c.non_negative("damping.c_per_radius_kg_per_s_m", d.c_per_radius_kg_per_s_m);
        c.range("gravity.g_m_per_s2", self.gravity.g_m_per_s2, true, "a finite number");
        if let Some(dt) = self.time.dt_s {
            c.positive("time.dt_s", dt);
        }
        c.positive("time.fraction_of_bound", self.time.fraction_of_bound);
        let sk = self.neighbor.skin_over_r_min;
        c.range("neighbor.skin_over_r_min", sk, sk > 0.0 && sk <= 2.0, "0 < skin_over_r_min <= 2");
        if let Some(r) = self.walls.radius_m {
            c.positive("walls.radius_m", r);
        }
        let sp = self.walls.spacing_over_diameter;
        c.range(
            "walls.spacing_over_diameter",
            sp,
            sp > 0.0 && sp <= 1.0,
            "0 < spacing_over_diameter <= 1 (wider spacing lets particles through)",
        );
        let mg = self.walls.unconfined_margin_over_width;
        c.range("walls.unconfined_margin_over_width", mg, (0.0..=2.0).contains(&mg), "0 ..= 2");
        let p = &self.packing;
        c.non_negative("packing.settle_rms_speed_m_per_s", p.settle_rms_speed_m_per_s);
        let l = &self.loading;
        c.positive("loading.wall_speed_m_per_s", l.wall_speed_m_per_s);
        if let Some(d) = l.diameter_m {
            c.positive("loading.diameter_m", d);
        }
        c.range("loading.eps_max", l.eps_max, l.eps_max > 0.0 && l.eps_max <= 0.5, "0 < eps_max <= 0.5");
        c.range(
            "loading.stop_below_peak_fraction",
            l.stop_below_peak_fraction,
            (0.0..1.0).contains(&l.stop_below_peak_fraction),
            "0 <= fraction < 1 (0 disables the early stop)",
        );
        c.non_negative("loading.stop_window_strain", l.stop_window_strain);
        c.range(
            "loading.record_every_strain",
            l.record_every_strain,
            l.record_every_strain > 0.0 && l.record_every_strain < l.eps_max,
            &format!("0 < record_every_strain < loading.eps_max ({})", l.eps_max),
        );

        let w = &self.watchdog;
        c.positive("watchdog.max_overlap_over_r_min", w.max_overlap_over_r_min);
        c.positive("watchdog.max_rms_speed_over_p_wave", w.max_rms_speed_over_p_wave);

        // Geometry: only once the numbers themselves are sane.
        if c.errors.is_empty() {
            if s.box_width_m < 4.0 * s.r_max_m {
                c.errors.push(DeckError::Range {
                    key: "sample.box_width_m".into(),
                    value: format!("{}", s.box_width_m),
                    allowed: format!(">= 4 R_max = {:e} m", 4.0 * s.r_max_m),
                });
            }
            // Mean disc area pi E[R^2] for R uniform in [a, b]: pi (a^2 + ab + b^2)/3.
            let (a, b) = (s.r_min_m, s.r_max_m);
            let area = s.n_particles as Real * PI * (a * a + a * b + b * b) / 3.0;
            let need_h = area / (MAX_PACKING_FRACTION * s.box_width_m);
            if need_h > s.box_height_m {
                c.errors.push(DeckError::Range {
                    key: "sample.box_height_m".into(),
                    value: format!("{}", s.box_height_m),
                    allowed: format!(
                        ">= {need_h:.4e} m: the box is too small for {} particles (their area {area:.4e} m^2 needs that height \
                         at packing fraction {MAX_PACKING_FRACTION} in a box {} m wide)",
                        s.n_particles, s.box_width_m
                    ),
                });
            }
        }
        if c.errors.is_empty() {
            self.check_loading(&mut c.errors);
        }
        match c.errors.len() {
            0 => Ok(()),
            1 => Err(c.errors.pop().unwrap()),
            _ => Err(DeckError::Many(c.errors)),
        }
    }
}

/// Smallest disc diameter of the diametral test, in R_max: a disc fewer than about five
/// particles across has no interior whose stress the test could mean.
pub const MIN_DISC_DIAMETER_OVER_R_MAX: Real = 10.0;

impl Deck {
    /// The loading phase's checks that need sane numbers first: the platen speed against the
    /// watchdog's speed limit (a platen faster than `watchdog.max_rms_speed_over_p_wave` x
    /// V_p drives the material faster than the watchdog lets it move: the run would stop as
    /// unstable), and the diametral disc against the packed assembly it is cut from.
    fn check_loading(&self, errors: &mut Vec<DeckError>) {
        let l = &self.loading;
        let v_max = self.watchdog.max_rms_speed_over_p_wave * self.time_step_bound().p_wave_speed_m_per_s;
        if l.wall_speed_m_per_s > v_max {
            errors.push(DeckError::Range {
                key: "loading.wall_speed_m_per_s".into(),
                value: format!("{}", l.wall_speed_m_per_s),
                allowed: format!(
                    "at most {v_max:.4e} m/s: watchdog.max_rms_speed_over_p_wave ({}) times the P-wave speed \
                     {:.4e} m/s, the fastest the watchdog lets the material move",
                    self.watchdog.max_rms_speed_over_p_wave,
                    self.time_step_bound().p_wave_speed_m_per_s
                ),
            });
        }
        match l.test {
            super::LoadingTest::Uniaxial => {
                if let Some(d) = l.diameter_m {
                    errors.push(DeckError::Range {
                        key: "loading.diameter_m".into(),
                        value: format!("{d}"),
                        allowed: "no value with loading.test = \"uniaxial\" (the disc diameter is the diametral \
                                  test's; leave the key out)"
                            .into(),
                    });
                }
            }
            super::LoadingTest::Diametral => {
                let s = &self.sample;
                let d = self.disc_diameter();
                // The thinnest the packing can be: its particles' area at the densest fraction.
                let (a, b) = (s.r_min_m, s.r_max_m);
                let area = s.n_particles as Real * PI * (a * a + a * b + b * b) / 3.0;
                let packed_h = area / (MAX_PACKING_FRACTION * s.box_width_m);
                let d_max = s.box_width_m.min(packed_h);
                let d_min = MIN_DISC_DIAMETER_OVER_R_MAX * s.r_max_m;
                if d > d_max || d < d_min {
                    errors.push(DeckError::Range {
                        key: if l.diameter_m.is_some() { "loading.diameter_m" } else { "sample.box_width_m" }.into(),
                        value: format!("{d}"),
                        allowed: format!(
                            "a disc diameter from {d_min:.4e} m ({MIN_DISC_DIAMETER_OVER_R_MAX} R_max) to {d_max:.4e} m: \
                             the disc is cut from the packed assembly, {:.4e} m wide and at most {packed_h:.4e} m high \
                             ({} particles at packing fraction {MAX_PACKING_FRACTION})",
                            s.box_width_m, s.n_particles
                        ),
                    });
                }
            }
        }
    }
}
