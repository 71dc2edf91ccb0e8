//! The filter's settings (`filter.*`), validated in one place.

use super::earth_spin::EarthSpin;
use super::{config_error, FilterError};

/// How the state moves between measurements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProcessModel {
    /// Constant velocity driven by white-noise acceleration.
    Kinematic,
    /// Two-body + J2 about a central body of the ephemeris, Sun and Moon
    /// (or Earth) as third bodies, white-noise acceleration for the rest.
    Orbit,
    /// A receiver fixed on the rotating Earth (the paper's observatory
    /// case): the site (Earth-fixed) and the geocentre's orbit about the
    /// Sun are estimated (two-body; with an ephemeris, also the Moon and
    /// the planets and the Sun's Schwarzschild term), the rotation
    /// (`filter.earth.*`) is known.
    EarthSite,
}
crate::named_enum!(ProcessModel, "filter process model", [
    ProcessModel::Kinematic => "kinematic",
    ProcessModel::Orbit => "orbit",
    ProcessModel::EarthSite => "earth-site",
]);

impl ProcessModel {
    /// Whether the state is carried by RK4 steps of `filter.step_s`
    /// (else one exact step).
    pub fn integrated(self) -> bool {
        self != ProcessModel::Kinematic
    }
}

/// The body an `orbit` receiver goes round.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CentralBody {
    /// The Earth (GM, J2 and radius of EGM2008 / WGS84).
    Earth,
    /// The Moon.
    Moon,
}
crate::named_enum!(CentralBody, "filter central body", [
    CentralBody::Earth => "earth",
    CentralBody::Moon => "moon",
]);

/// Where the filter's initial state comes from (`filter.initial.from`):
/// never guessed, and said in the diagnostics either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitialFrom {
    /// `filter.initial.*` (all required).
    Parameters,
    /// The first OK fix of a window solver run on the same arrivals (the
    /// `solver.window_s` and `solver.degree` settings, trailing alignment so
    /// that no arrival is used twice); the filter waits for it.
    WindowFix,
}
crate::named_enum!(InitialFrom, "filter initial state source", [
    InitialFrom::Parameters => "parameters",
    InitialFrom::WindowFix => "window_fix",
]);

/// The window solver that gives the initial state with
/// [`InitialFrom::WindowFix`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowStart {
    /// Full window width, s (`solver.window_s`).
    pub width_s: f64,
    /// Polynomial degree (`solver.degree`); with degree 0 the window gives
    /// no velocity and `filter.initial.velocity_mps` ±
    /// `filter.initial.sigma_velocity_mps` is used.
    pub degree: usize,
}

/// The explicit initial state and its one-sigma values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialState {
    /// Receiver clock reading of the initial epoch, s.
    pub clock_s: f64,
    /// Coordinate time t at that reading, s (as `NavFix.t`).
    pub time_s: f64,
    /// Position, m, ICRS axes, the fixes' own frame (SSB origin).
    pub position_m: [f64; 3],
    /// Coordinate velocity dx/dt, m/s, same frame.
    pub velocity_mps: [f64; 3],
    /// Fractional clock-rate error dt/dτ − 1 beyond the modelled part.
    pub clock_rate: f64,
    /// One sigma of `time_s`, s.
    pub sigma_time_s: f64,
    /// One sigma of each position component, m.
    pub sigma_position_m: f64,
    /// One sigma of each velocity component, m/s.
    pub sigma_velocity_mps: f64,
    /// One sigma of `clock_rate`.
    pub sigma_clock_rate: f64,
    /// `earth-site`: the site's Earth-fixed position, m.
    pub site_m: [f64; 3],
    /// `earth-site`: one sigma of each component of `site_m`, m.
    pub sigma_site_m: f64,
}

/// Spectral densities of the process noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProcessNoise {
    /// White-noise acceleration per axis, m²/s³.
    pub acceleration_psd: f64,
    /// White frequency noise of the clock (phase random walk), s²/s.
    pub clock_phase_psd: f64,
    /// Random walk of the fractional rate, 1/s.
    pub clock_rate_psd: f64,
    /// Random walk of the drift, 1/s³.
    pub clock_drift_psd: f64,
}

impl ProcessNoise {
    /// White-noise acceleration of `acceleration_psd` (m²/s³) and a perfect
    /// clock: the simulator's, or a UTC-steered observatory's over days.
    pub fn perfect_clock(acceleration_psd: f64) -> ProcessNoise {
        ProcessNoise {
            acceleration_psd,
            clock_phase_psd: 0.0,
            clock_rate_psd: 0.0,
            clock_drift_psd: 0.0,
        }
    }
}

/// Fault detection on the normalised innovation squared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NisConfig {
    /// False-alarm probability of the one-measurement NIS gate.
    pub alpha: f64,
    /// A source failing the gate this many times in a row (its own
    /// measurements) is kept out until it passes `readmit_after` in a row.
    pub exclude_after: u32,
    /// Consecutive passes that readmit a source kept out.
    pub readmit_after: u32,
    /// This many consecutive failures (of two sources or more, or twice as
    /// many of one) mean the state, not the data, is wrong: divergence.
    pub divergence_after: u32,
    /// On divergence the state goes back to the first failed measurement;
    /// unless moving the clock offset by the first failure's miss explains
    /// the failures (a receiver clock step), its position and velocity
    /// covariance is scaled by the failed arrivals' largest NIS and
    /// widened by this, m (per axis); then the failed measurements are
    /// re-applied.
    pub reset_sigma_position_m: f64,
    /// The same for the velocity, m/s.
    pub reset_sigma_velocity_mps: f64,
}

/// Everything the filter needs to know.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterConfig {
    /// Process model.
    pub process_model: ProcessModel,
    /// Central body of `orbit`.
    pub central_body: CentralBody,
    /// Whether `orbit` includes the central body's J2.
    pub j2: bool,
    /// Whether J2's axis is the Earth's pole of date (precessed; else the
    /// ICRS z axis, 0.36° off it in 2026).
    pub pole_of_date: bool,
    /// Largest integration step of `orbit` and `earth-site`, s
    /// (fixed-step RK4).
    pub step_s: f64,
    /// The Earth's rotation (`earth-site`).
    pub earth: EarthSpin,
    /// `earth-site`: `Some(UT1 − UTC, s)` to take `earth` of date instead
    /// (IAU 2006/2000A pole and Earth rotation angle at the initial epoch,
    /// [`EarthSpin::of_date`]; `filter.earth.of_date`).
    pub earth_of_date: Option<f64>,
    /// The initial state.
    pub initial: InitialState,
    /// Process noise.
    pub noise: ProcessNoise,
    /// Fault detection.
    pub nis: NisConfig,
    /// Underweighting β: the update uses R + β H P Hᵀ (0: a plain update).
    pub underweighting: f64,
    /// `orbit`: while the 3-D position sigma exceeds this, m, each applied
    /// arrival re-solves the arc from the initial epoch by batch
    /// Gauss-Newton ([`super::batch`]); below it, the sequential update.
    /// 0 (or a value above the initial sigma): the sequential update
    /// throughout.
    pub batch_until_sigma_m: f64,
    /// Where the initial state comes from.
    pub initial_from: InitialFrom,
    /// The window solver of [`InitialFrom::WindowFix`].
    pub window_start: WindowStart,
    /// The diagnostics warn while the 3-D position sigma exceeds this, m.
    pub sigma_warn_m: f64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            process_model: ProcessModel::Kinematic,
            central_body: CentralBody::Earth,
            j2: true,
            pole_of_date: true,
            step_s: 10.0,
            earth: EarthSpin::default(),
            earth_of_date: None,
            initial: InitialState {
                clock_s: 0.0,
                time_s: 0.0,
                position_m: [0.0; 3],
                velocity_mps: [0.0; 3],
                clock_rate: 0.0,
                sigma_time_s: 1e-3,
                sigma_position_m: 1e5,
                sigma_velocity_mps: 10.0,
                sigma_clock_rate: 1e-8,
                site_m: [0.0; 3],
                sigma_site_m: 1e3,
            },
            noise: ProcessNoise {
                acceleration_psd: 1e-8,
                clock_phase_psd: 1e-20,
                clock_rate_psd: 1e-26,
                clock_drift_psd: 0.0,
            },
            nis: NisConfig {
                alpha: 1e-3,
                exclude_after: 3,
                readmit_after: 3,
                divergence_after: 2,
                reset_sigma_position_m: 1e3,
                reset_sigma_velocity_mps: 0.5,
            },
            underweighting: 0.1,
            // Below ~2 km (3-D) the prior, carried over a 40-min dwell of
            // the SEXTANT schedule, stays within a few km along the track,
            // whose curvature over ±3 sigma, (9 km)² / (2 × 6.8e6 m) ≈ 6 m,
            // is far below one arrival's sigma (300 m at 1 µs): the linear
            // update is then as good as the batch. From 50 km the
            // along-track spread after a dwell is ~100 km and more, and the
            // curvature (~1 km) is not.
            batch_until_sigma_m: 2e3,
            initial_from: InitialFrom::Parameters,
            window_start: WindowStart {
                width_s: 10.0,
                degree: 2,
            },
            sigma_warn_m: 1e4,
        }
    }
}

impl FilterConfig {
    /// Checks every setting; the message names the parameter.
    pub fn validate(&self) -> Result<(), FilterError> {
        let fin = |x: f64| x.is_finite();
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        let i = &self.initial;
        if !fin(i.clock_s) {
            return Err(config_error(
                "filter.initial.clock_s",
                i.clock_s,
                "must be finite",
            ));
        }
        if !fin(i.time_s) {
            return Err(config_error(
                "filter.initial.time_s",
                i.time_s,
                "must be finite",
            ));
        }
        if !i.position_m.iter().all(|x| fin(*x)) {
            return Err(config_error(
                "filter.initial.position_m",
                format!("{:?}", i.position_m),
                "must be three finite numbers [x, y, z], m",
            ));
        }
        if !i.velocity_mps.iter().all(|x| fin(*x) && x.abs() < 1e7) {
            return Err(config_error(
                "filter.initial.velocity_mps",
                format!("{:?}", i.velocity_mps),
                "must be three finite numbers [vx, vy, vz], m/s, each below 1e7",
            ));
        }
        if !(fin(i.clock_rate) && i.clock_rate.abs() < 1e-3) {
            return Err(config_error(
                "filter.initial.clock_rate",
                i.clock_rate,
                "must be finite and below 1e-3",
            ));
        }
        for (name, v) in [
            ("filter.initial.sigma_time_s", i.sigma_time_s),
            ("filter.initial.sigma_position_m", i.sigma_position_m),
            ("filter.initial.sigma_velocity_mps", i.sigma_velocity_mps),
            ("filter.initial.sigma_clock_rate", i.sigma_clock_rate),
            ("filter.initial.sigma_site_m", i.sigma_site_m),
        ] {
            if !pos(v) {
                return Err(config_error(
                    name,
                    v,
                    "must be positive and finite (the filter needs an honest initial uncertainty)",
                ));
            }
        }
        if !i.site_m.iter().all(|x| fin(*x) && x.abs() < 1e7) {
            return Err(config_error(
                "filter.initial.site_m",
                format!("{:?}", i.site_m),
                "must be three finite Earth-fixed coordinates [x, y, z], m, each below 1e7 (a site on or near the Earth)",
            ));
        }
        self.earth.validate()?;
        let n = &self.noise;
        for (name, v) in [
            ("filter.noise.acceleration_psd", n.acceleration_psd),
            ("filter.noise.clock_phase_psd", n.clock_phase_psd),
            ("filter.noise.clock_rate_psd", n.clock_rate_psd),
            ("filter.noise.clock_drift_psd", n.clock_drift_psd),
        ] {
            if !nonneg(v) {
                return Err(config_error(name, v, "must be finite and >= 0"));
            }
        }
        if !(pos(self.step_s) && self.step_s <= 600.0) {
            return Err(config_error(
                "filter.step_s",
                self.step_s,
                "must lie in (0, 600] s",
            ));
        }
        if !(self.underweighting.is_finite() && (0.0..=10.0).contains(&self.underweighting)) {
            return Err(config_error(
                "filter.underweighting",
                self.underweighting,
                "must lie in [0, 10]",
            ));
        }
        if !(self.batch_until_sigma_m.is_finite() && self.batch_until_sigma_m >= 0.0) {
            return Err(config_error(
                "filter.batch_until_sigma_m",
                self.batch_until_sigma_m,
                "must be finite and >= 0, m",
            ));
        }
        if !pos(self.sigma_warn_m) {
            return Err(config_error(
                "filter.sigma_warn_m",
                self.sigma_warn_m,
                "must be positive and finite, m",
            ));
        }
        if self.initial_from == InitialFrom::WindowFix && !pos(self.window_start.width_s) {
            return Err(config_error(
                "solver.window_s",
                self.window_start.width_s,
                "must be positive and finite: filter.initial.from window_fix starts from a window fix of this width",
            ));
        }
        let g = &self.nis;
        if !(g.alpha > 0.0 && g.alpha < 1.0) {
            return Err(config_error(
                "filter.nis.alpha",
                g.alpha,
                "must lie in (0, 1)",
            ));
        }
        if g.readmit_after == 0 {
            return Err(config_error(
                "filter.nis.readmit_after",
                0,
                "must be at least 1",
            ));
        }
        if g.divergence_after == 0 {
            return Err(config_error(
                "filter.nis.divergence_after",
                0,
                "must be at least 1",
            ));
        }
        if !pos(g.reset_sigma_position_m) || !pos(g.reset_sigma_velocity_mps) {
            return Err(config_error(
                "filter.nis.reset_sigma_position_m",
                g.reset_sigma_position_m,
                "the reset sigmas must be positive and finite",
            ));
        }
        Ok(())
    }
}
