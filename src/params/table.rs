//! The one table of parameters: name, type, default, description, range.
//! [`describe`] is what the ROS node declares its parameter descriptors
//! from; [`check_known`] refuses unknown names and wrong types.

use super::{ParamError, ParamMap, ParamType, ParamValue};
use crate::engine::OriginMode;
use crate::solver::{Alignment, SolverKind};

/// The allowed values of a numeric parameter (both ends inclusive, as in
/// `rcl_interfaces/msg/FloatingPointRange` / `IntegerRange`, step 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamRange {
    /// For `integer` parameters.
    Integer {
        /// Smallest value.
        from: i64,
        /// Largest value.
        to: i64,
    },
    /// For `double` parameters (and each element of a `double_array`).
    Double {
        /// Smallest value.
        from: f64,
        /// Largest value.
        to: f64,
    },
}

/// One parameter's description.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDescriptor {
    /// Dotted name, e.g. `solver.window_s`.
    pub name: &'static str,
    /// Its type.
    pub ty: ParamType,
    /// Default value; `None` for the optional `sources.*` arrays (absent
    /// means "not given").
    pub default: Option<ParamValue>,
    /// What it does (one or two sentences, units included).
    pub description: &'static str,
    /// Numeric range, where one applies.
    pub range: Option<ParamRange>,
    /// The allowed strings of a `string`/`string_array` choice (empty:
    /// free text).
    pub choices: &'static [&'static str],
    /// Whether a running node refuses to change it (set it at start-up).
    /// Source parameters are writable: the node rebuilds the null frame
    /// from them atomically (or rejects the change as a whole).
    pub read_only: bool,
    /// Read only by the ROS node; the offline commands accept and ignore it.
    pub node_only: bool,
}

/// Longest string value (and string-array element) of a parameter, bytes:
/// names, frame ids, choices, decimal text.
pub const MAX_STRING_BYTES: usize = 256;
/// Longest path (an element of `sources.par_files`), bytes (Linux PATH_MAX).
pub const MAX_PATH_BYTES: usize = 4096;
/// Most entries of an array parameter.
pub const MAX_ARRAY_LEN: usize = 10_000;

impl ParamDescriptor {
    /// Longest string (or string-array element) accepted, bytes; `None`
    /// for non-string types.
    pub fn max_string_bytes(&self) -> Option<usize> {
        match self.ty {
            ParamType::String | ParamType::StringArray if self.name == "sources.par_files" => {
                Some(MAX_PATH_BYTES)
            }
            ParamType::String | ParamType::StringArray => Some(MAX_STRING_BYTES),
            _ => None,
        }
    }

    /// Most entries accepted; `None` for scalars.
    pub fn max_items(&self) -> Option<usize> {
        matches!(
            self.ty,
            ParamType::BoolArray
                | ParamType::IntegerArray
                | ParamType::DoubleArray
                | ParamType::StringArray
        )
        .then_some(MAX_ARRAY_LEN)
    }

    /// Refuses a value longer than [`ParamDescriptor::max_string_bytes`] or
    /// with more entries than [`ParamDescriptor::max_items`], naming the limit.
    pub fn check_size(&self, value: &ParamValue) -> Result<(), ParamError> {
        let too_long =
            |what: String, got: usize, max: usize, unit: &'static str| ParamError::TooLarge {
                name: self.name.to_string(),
                what,
                got,
                max,
                unit,
            };
        let n = match value {
            ParamValue::BoolArray(v) => v.len(),
            ParamValue::IntegerArray(v) => v.len(),
            ParamValue::DoubleArray(v) => v.len(),
            ParamValue::StringArray(v) => v.len(),
            _ => 0,
        };
        if let Some(max) = self.max_items().filter(|&m| n > m) {
            return Err(too_long("the array".into(), n, max, "entries"));
        }
        let max = self.max_string_bytes().unwrap_or(MAX_PATH_BYTES);
        match value {
            ParamValue::String(s) if s.len() > max => {
                Err(too_long("the string".into(), s.len(), max, "bytes"))
            }
            ParamValue::StringArray(v) => match v.iter().position(|s| s.len() > max) {
                Some(k) => Err(too_long(format!("entry {k}"), v[k].len(), max, "bytes")),
                None => Ok(()),
            },
            _ => Ok(()),
        }
    }

    /// The text for `ParameterDescriptor.additional_constraints`: choices,
    /// ranges and size limits in words.
    pub fn constraints(&self) -> String {
        let mut parts = Vec::new();
        if !self.choices.is_empty() {
            parts.push(format!("one of: {}", self.choices.join(", ")));
        }
        match self.range {
            Some(ParamRange::Integer { from, to }) => parts.push(format!("{from} ..= {to}")),
            Some(ParamRange::Double { from, to }) => parts.push(format!("{from:e} ..= {to:e}")),
            None => {}
        }
        if let Some(n) = self.max_items() {
            parts.push(format!("at most {n} entries"));
        }
        if let Some(b) = self.max_string_bytes() {
            parts.push(format!("strings at most {b} bytes"));
        }
        parts.join("; ")
    }
}

/// Allowed values of `propagation.model`.
pub const PROPAGATION_MODELS: &[&str] = &["declared", "flat", "sun", "planets"];

/// Allowed direction frames of `sources.direction_frame`.
pub const DIRECTION_FRAMES: &[&str] = &["ecliptic", "equatorial", "icrs", "beacon"];

fn src(
    name: &'static str,
    ty: ParamType,
    description: &'static str,
    range: Option<ParamRange>,
    choices: &'static [&'static str],
) -> ParamDescriptor {
    ParamDescriptor {
        name,
        ty,
        default: None,
        description,
        range,
        choices,
        read_only: false,
        node_only: false,
    }
}

fn solver(
    name: &'static str,
    default: ParamValue,
    description: &'static str,
    range: Option<ParamRange>,
    choices: &'static [&'static str],
) -> ParamDescriptor {
    ParamDescriptor {
        name,
        ty: default.param_type(),
        default: Some(default),
        description,
        range,
        choices,
        read_only: false,
        node_only: false,
    }
}

fn node(
    name: &'static str,
    default: ParamValue,
    description: &'static str,
    range: Option<ParamRange>,
    read_only: bool,
) -> ParamDescriptor {
    ParamDescriptor {
        read_only,
        node_only: true,
        ..solver(name, default, description, range, &[])
    }
}

/// Every parameter pulsar-nav knows, in a stable order.
pub fn describe() -> Vec<ParamDescriptor> {
    use ParamType::*;
    use ParamValue as V;
    let d = |from, to| Some(ParamRange::Double { from, to });
    let i = |from, to| Some(ParamRange::Integer { from, to });
    vec![
        src("sources.names", StringArray,
            "Source names, one per source (at least 4, unique); PulseArrival.source_id refers to them. Optional with sources.par_files (then they must equal the PSR names). Absent: the source set comes from the input (a bag's SourceSet; for the node, the first SourceSet on its source_set topic).",
            None, &[]),
        src("sources.par_files", StringArray,
            "tempo2 .par files, one per source (name, F0, F1, RAJ/DECJ or ELONG/ELAT); paths relative to the parameter file's directory. Exclusive with the other sources.* arrays.",
            None, &[]),
        src("sources.f0_hz", StringArray,
            "Pulse frequency at the spin epoch, Hz, as decimal text (all 25+ digits are kept). Give this or sources.period_s.",
            None, &[]),
        src("sources.period_s", DoubleArray,
            "Pulse period, s (> 0). Give this or sources.f0_hz.",
            d(1e-9, 1e6), &[]),
        src("sources.f1_hz_per_s", DoubleArray,
            "Frequency derivative, Hz/s (finite); default 0 for every source.",
            d(-1.0, 1.0), &[]),
        src("sources.direction_frame", StringArray,
            "How each direction is given: ecliptic (sources.lon_deg/lat_deg = ELONG/ELAT, IERS2010 obliquity), equatorial (lon_deg/lat_deg = RA/Dec, ICRS), icrs (sources.direction_icrs), or beacon (no fixed direction: a beacon on the world-line of sources.beacon_orbit/beacon_elements). One entry per source, or a single entry for all.",
            None, DIRECTION_FRAMES),
        src("sources.lon_deg", DoubleArray,
            "Ecliptic longitude or right ascension, degrees, one per source (entries of icrs sources are ignored).",
            d(-360.0, 360.0), &[]),
        src("sources.lat_deg", DoubleArray,
            "Ecliptic latitude or declination, degrees, one per source (entries of icrs sources are ignored).",
            d(-90.0, 90.0), &[]),
        src("sources.direction_icrs", DoubleArray,
            "Unit vectors towards the sources, ICRS axes, flattened: x0 y0 z0 x1 y1 z1 ... (3 per source; entries of non-icrs sources are ignored; normalised on use).",
            d(-1.5, 1.5), &[]),
        src("sources.beacon_orbit", StringArray,
            "World-line of each beacon (direction_frame beacon), one entry per source (ignored for the others): earth, moon, mars or sun (Keplerian elements about that ephemeris body, two-body + J2), earth-site (fixed on the rotating Earth), or spk:<NAIF id> (a segment of the kernels of ephemeris.files).",
            None, &[]),
        src("sources.beacon_elements", DoubleArray,
            "Six numbers per source, flattened: a_m, e, i_deg, raan_deg, argp_deg, mean_anomaly_deg at sources.time_origin_mjd (Keplerian; 0 <= e < 1, a > 0); for earth-site the Earth-fixed x, y, z in m, then three ignored; ignored for spk and for non-beacons.",
            None, &[]),
        src("sources.beacon_clock", DoubleArray,
            "Two numbers per source, flattened: the beacon clock's reading at t = 0 (s) and its fractional rate error; default 0, 0. A beacon pulses every sources.period_s of its own proper time.",
            d(-1e12, 1e12), &[]),
        src("sources.time_origin_mjd", String,
            "TDB MJD (decimal text) of coordinate time 0 for beacons, and the epoch of their elements; needed when any source is a beacon.",
            None, &[]),
        solver("solver.method", V::String("window".into()),
            "octet: the paper's recipe (fixes at reception events of the largest-period source, every other source linear through its two receptions after those of the reference); octet-grid: linear interpolation of every source between its bracketing receptions at grid epochs (not the paper's recipe); window: sliding-window polynomial least squares (reaches the Cramér-Rao bound); filter: a Kalman filter over individual pulse arrivals with a process model (filter.*), for sparse, one-source-at-a-time observations (needs absolute pulse numbers and filter.initial.*).",
            None, SolverKind::NAMES),
        solver("solver.window_s", V::Double(10.0),
            "Full width of the window solver's window, s of receiver clock.",
            d(1e-3, 1e7), &[]),
        solver("solver.degree", V::Integer(2),
            "Degree of the window solver's per-source phase polynomial (1 for uniform motion, 2 to absorb acceleration).",
            i(0, 8), &[]),
        solver("solver.alignment", V::String("trailing".into()),
            "Where the fix epoch sits in the window: trailing (window ends at the epoch: real time) or centred (epoch at the centre, where the data allow: offline smoothing).",
            None, Alignment::NAMES),
        solver("solver.fix_interval_s", V::Double(1.0),
            "Spacing of the fix grid, s: fixes at the multiples of it on the receiver clock.",
            d(1e-6, 1e7), &[]),
        solver("solver.default_sigma_s", V::Double(1e-6),
            "Timing sigma, s, for arrivals whose sigma_s is 0 (unknown). Negative or NaN sigmas are always refused.",
            d(1e-15, 1.0), &[]),
        solver("solver.max_gdop", V::Double(1e4),
            "Fixes with a larger GDOP are invalid (the paper's quartet has 189).",
            d(1.0, 1e12), &[]),
        solver("solver.min_sources", V::Integer(4),
            "Fixes using fewer sources are published as invalid (4 is the minimum for a fix).",
            i(4, 1000), &[]),
        solver("solver.origin", V::String("auto".into()),
            "Origin of the coordinates: absolute (pulse numbers are phases of the timing model), first_reception (the paper's self-positioning: origin at the first reception event), or auto (decided at the first fix attempt: absolute when every source that has arrivals by then has pulse numbers; sources still silent do not count).",
            None, OriginMode::NAMES),
        solver("solver.fault_exclusion", V::Bool(true),
            "Exclude a source whose fit fails its chi-square test (or the one whose removal repairs the geometric test; needs 6+ sources).",
            None, &[]),
        solver("solver.raim.exclude_after", V::Integer(3),
            "RAIM hysteresis: a source failing its chi-square test (its own fit, or excluded by the geometric test) in this many consecutive fixes is kept out of the following fixes until it passes solver.raim.readmit_after in a row (each failing fix still excludes it at once when solver.fault_exclusion is on). 0: never kept out. False alarms on clean data: docs/robustness.md.",
            i(0, 1000), &[]),
        solver("solver.raim.readmit_after", V::Integer(3),
            "RAIM hysteresis: consecutive passes of its chi-square test (estimated alone while kept out) that readmit a source kept out by solver.raim.exclude_after.",
            i(1, 1000), &[]),
        // The navigation filter (solver.method: filter): one block.
        solver("filter.process_model", V::String("kinematic".into()),
            "The filter's process model: kinematic (constant velocity driven by white-noise acceleration, filter.noise.acceleration_psd), orbit (two-body + J2 about filter.central_body, Sun and Moon as third bodies, from the ephemeris; fixed-step RK4 of filter.step_s) or earth-site (a receiver fixed on the rotating Earth, the paper's observatory case: the site, filter.initial.site_m, and the geocentre's orbit about the Sun are estimated; the rotation is filter.earth.*; with an ephemeris, the Sun's path is read from it and the geocentre's integrated under G(M_sun + M_earth), the Moon and the planets as third bodies and the Sun's Schwarzschild term; without one, the Sun is the origin and the orbit two-body, the simulator's Earth).",
            None, crate::filter::ProcessModel::NAMES),
        solver("filter.central_body", V::String("earth".into()),
            "The body an orbit-model receiver goes round (its path comes from the ephemeris).",
            None, crate::filter::CentralBody::NAMES),
        solver("filter.j2", V::Bool(true),
            "Whether the orbit model includes the central body's J2.",
            None, &[]),
        solver("filter.pole_of_date", V::Bool(true),
            "Whether the orbit model's J2 axis is the Earth's pole of date (IAU 2006 precession) rather than the ICRS z axis (0.36 deg off in 2026).",
            None, &[]),
        solver("filter.underweighting", V::Double(0.1),
            "Underweighting beta: each update uses R + beta H P H' (keeps the filter honest while its prior is far wider than one arrival's sigma; no effect once converged). 0: a plain update.",
            d(0.0, 10.0), &[]),
        solver("filter.batch_until_sigma_m", V::Double(2e3),
            "Orbit model: while the filter's 3-D position sigma exceeds this, m, each applied arrival re-solves the arc from the initial epoch by batch Gauss-Newton orbit determination (the prior and every arrival so far, the dynamics re-linearised at each iteration, then a linear Kalman pass for the process noise) instead of one linear update; below it (or after 64 arrivals) the sequential filter goes on. 0: sequential throughout.",
            d(0.0, 1e13), &[]),
        solver("filter.step_s", V::Double(10.0),
            "Largest RK4 step of the orbit and earth-site models, s of receiver clock.",
            d(1e-3, 600.0), &[]),
        solver("filter.earth.rotation_angle_rad", V::Double(crate::filter::earth_spin::ERA_J2000_RAD),
            "earth-site: the Earth rotation angle at coordinate time 0, rad (default: the ERA of J2000.0, the simulator's convention; for a dated run, the ERA of the time origin: scripts/earth_orientation.py computes it, the rate, the pole and the site for a span).",
            d(-1e3, 1e3), &[]),
        solver("filter.earth.rotation_rate_rad_s", V::Double(crate::filter::earth_spin::EARTH_RATE_RAD_S),
            "earth-site: the Earth's rotation rate, rad/s.",
            d(-1e-2, 1e-2), &[]),
        solver("filter.earth.of_date", V::Bool(false),
            "earth-site: take the Earth's rotation of date instead of filter.earth.rotation_angle_rad / rotation_rate_rad_s / pole: the IAU 2006/2000A celestial intermediate pole and the Earth rotation angle at the filter's initial epoch (SOFA by the sofars crate; needs the SourceSet's time_origin_mjd). Polar motion is left to the site estimate (~10 m).",
            None, &[]),
        solver("filter.earth.ut1_minus_utc_s", V::Double(0.0),
            "earth-site with filter.earth.of_date: UT1 - UTC, s (IERS Bulletin A's DUT1); 0 if unknown, which moves the site's longitude by up to 320 m at the equator.",
            d(-0.999, 0.999), &[]),
        solver("filter.earth.pole", V::DoubleArray(vec![0.0, 0.0, 1.0]),
            "earth-site: the Earth's rotation pole [x, y, z], a unit vector in ICRS axes (default the z axis, the simulator's; the pole of date is 0.36 deg off it in 2026).",
            d(-1.0, 1.0), &[]),
        src("filter.initial.site_m", DoubleArray,
            "earth-site: the site's Earth-fixed position [x, y, z], m (required with filter.process_model earth-site; it is estimated, from this prior).",
            d(-1e7, 1e7), &[]),
        solver("filter.initial.sigma_site_m", V::Double(1e3),
            "earth-site: one sigma of each component of filter.initial.site_m, m.",
            d(1e-6, 1e7), &[]),
        solver("filter.initial.from", V::String("parameters".into()),
            "Where the filter's initial state comes from: parameters (filter.initial.clock_s, time_s, position_m, velocity_mps, all required) or window_fix (the first OK fix of a window solver of solver.window_s and solver.degree, trailing, on the same arrivals: its event and covariance, and its velocity when the degree is 1 or more, else filter.initial.velocity_mps +- sigma_velocity_mps; the filter gives no fix before it, and the diagnostics say which).",
            None, crate::filter::InitialFrom::NAMES),
        ParamDescriptor { range: d(-1e17, 1e17), ..src("filter.initial.clock_s", Double,
            "The receiver clock reading of the filter's initial epoch, s (required with solver.method filter and filter.initial.from parameters: the initial state is never guessed).",
            None, &[]) },
        ParamDescriptor { range: d(-1e17, 1e17), ..src("filter.initial.time_s", Double,
            "Coordinate time t at filter.initial.clock_s, s since the coordinate time origin (as NavFix.t; required with filter.initial.from parameters).",
            None, &[]) },
        src("filter.initial.position_m", DoubleArray,
            "Initial position [x, y, z], m, ICRS axes in the fixes' own frame (the SSB as origin for absolute pulse numbers); required with filter.initial.from parameters.",
            d(-1e14, 1e14), &[]),
        src("filter.initial.velocity_mps", DoubleArray,
            "Initial coordinate velocity [vx, vy, vz], m/s, same frame; required with filter.initial.from parameters (with window_fix, the fallback velocity of a degree-0 window).",
            d(-1e7, 1e7), &[]),
        solver("filter.initial.clock_rate", V::Double(0.0),
            "Initial fractional clock-rate error dt/dtau - 1 beyond the modelled part (kinematic: all of it).",
            d(-1e-3, 1e-3), &[]),
        solver("filter.initial.sigma_time_s", V::Double(1e-3),
            "One sigma of filter.initial.time_s, s.",
            d(1e-15, 1e6), &[]),
        solver("filter.initial.sigma_position_m", V::Double(1e5),
            "One sigma of each component of filter.initial.position_m, m.",
            d(1e-6, 1e13), &[]),
        solver("filter.initial.sigma_velocity_mps", V::Double(10.0),
            "One sigma of each component of filter.initial.velocity_mps, m/s.",
            d(1e-9, 1e6), &[]),
        solver("filter.initial.sigma_clock_rate", V::Double(1e-8),
            "One sigma of filter.initial.clock_rate.",
            d(1e-18, 1e-3), &[]),
        solver("filter.sigma_warn_m", V::Double(1e4),
            "The /diagnostics filter task warns while the filter's 3-D position sigma exceeds this, m.",
            d(1e-6, 1e13), &[]),
        solver("filter.noise.acceleration_psd", V::Double(1e-8),
            "Process noise: white-noise acceleration spectral density per axis, m^2/s^3 (unmodelled forces).",
            d(0.0, 1e6), &[]),
        solver("filter.noise.clock_phase_psd", V::Double(1e-20),
            "Process noise: white frequency noise of the receiver clock, s^2/s.",
            d(0.0, 1.0), &[]),
        solver("filter.noise.clock_rate_psd", V::Double(1e-26),
            "Process noise: random walk of the fractional clock rate, 1/s.",
            d(0.0, 1.0), &[]),
        solver("filter.noise.clock_drift_psd", V::Double(0.0),
            "Process noise: random walk of the clock drift, 1/s^3 (0: no drift state).",
            d(0.0, 1.0), &[]),
        solver("filter.nis.alpha", V::Double(1e-3),
            "False-alarm probability of the filter's one-measurement NIS gate (chi-square, 1 dof): an arrival beyond it is not applied.",
            d(1e-12, 0.5), &[]),
        solver("filter.nis.exclude_after", V::Integer(3),
            "A source failing the NIS gate this many times in a row is kept out until it passes filter.nis.readmit_after in a row (0: never kept out).",
            i(0, 1000), &[]),
        solver("filter.nis.readmit_after", V::Integer(3),
            "Consecutive NIS passes that readmit a source kept out.",
            i(1, 1000), &[]),
        solver("filter.nis.divergence_after", V::Integer(2),
            "This many NIS failures in a row (of two sources or more, or twice as many of one) declare divergence: the state goes back to the first failure, if moving the clock offset by the first failure's miss makes every failure pass (a receiver clock step) that is done, else its position-velocity covariance is scaled by the failures' largest NIS and widened by filter.nis.reset_sigma_*, and the failed arrivals are re-applied (counted as resets).",
            i(1, 1000), &[]),
        solver("filter.nis.reset_sigma_position_m", V::Double(1e3),
            "Position sigma added per axis on a divergence reset (after the NIS scaling), m.",
            d(1e-6, 1e13), &[]),
        solver("filter.nis.reset_sigma_velocity_mps", V::Double(0.5),
            "Velocity sigma added per axis on a divergence reset (after the NIS scaling), m/s.",
            d(1e-9, 1e6), &[]),
        solver("visibility.elevation_mask_deg", V::Double(-90.0),
            "Ground receivers: sources below this elevation at the site visibility.site_lat_deg/lon_deg are expected silent (reported occulted, not missing). -90: no mask.",
            d(-90.0, 89.0), &[]),
        solver("visibility.site_lat_deg", V::Double(0.0),
            "Geodetic latitude of the ground site for the elevation mask, degrees.",
            d(-90.0, 90.0), &[]),
        solver("visibility.site_lon_deg", V::Double(0.0),
            "East longitude of the ground site for the elevation mask, degrees.",
            d(-360.0, 360.0), &[]),
        solver("visibility.era_at_clock_zero_rad", V::Double(crate::visibility::ERA_J2000_RAD),
            "Earth rotation angle at receiver clock reading 0, rad (default: clock zero at J2000, as the simulator).",
            d(-7.0, 7.0), &[]),
        solver("visibility.occulting_bodies", V::StringArray(Vec::new()),
            "Receivers in orbit: bodies that hide the sources behind them, predicted from the previous fix and the ephemeris (needs a propagation model with an ephemeris).",
            None, crate::visibility::OCCULTING_BODIES),
        solver("visibility.sun_avoidance_deg", V::Double(0.0),
            "X-ray instruments: sources closer than this to the Sun are expected silent, degrees (0: none; needs an ephemeris).",
            d(0.0, 179.0), &[]),
        // Robustness (engine side): admission limits.
        solver("input.max_lead_s", V::Double(0.0),
            "An arrival further ahead than this, s, of the newest accepted arrival is quarantined (refused and counted as far_ahead; the fix schedule does not move), unless arrivals of 4 distinct sources in a row agree on the jump. 0: automatic, 4 x the longest of solver.window_s (window solver), solver.fix_interval_s and 30 s.",
            d(0.0, 1e9), &[]),
        solver("frame_id", V::String("icrs".into()),
            "header.frame_id of absolute fixes (pulse numbers of the timing model: ICRS axes, origin at the barycentre).",
            None, &[]),
        solver("relative_frame_id", V::String("icrs_first_reception".into()),
            "header.frame_id of fixes relative to the first reception (counted pulses: ICRS axes, origin at the receiver's first reception event, whose clock reading NavFix.origin_clock gives). Never the same as frame_id.",
            None, &[]),
        solver("child_frame_id", V::String("receiver".into()),
            "child_frame_id of published odometry / transforms (the receiver).",
            None, &[]),
        solver("sources.exclude", V::StringArray(Vec::new()),
            "Names of sources to leave out of the null frame (e.g. a faulty pulsar); they must be sources of the frame (from sources.* or the input's SourceSet), and the rest must still make a frame of at least solver.min_sources. The node applies a change atomically.",
            None, &[]),
        solver("propagation.model", V::String("declared".into()),
            "Gravitational light delay in the measurement model: declared (the input's SourceSet.propagation_model; empty there means flat), flat (none), sun (the Sun's Shapiro delay, tempo2/PINT convention) or planets (the Sun, Jupiter, Saturn, Venus, Uranus, Neptune). Anything but declared overrides the data, and fixes made under an override say so (diagnostics and solve metadata key propagation_override). Non-flat models need absolute pulse numbers.",
            None, PROPAGATION_MODELS),
        ParamDescriptor {
            read_only: true,
            ..solver("ephemeris.files", V::StringArray(Vec::new()),
            "SPK kernels (.bsp, e.g. NAIF's de440.bsp) for the gravitational delay, paths relative to the parameter file's directory; empty: the embedded DE421 (2024-2034). The ephemeris a kernel is (for a .par's EPHEM) is read from its file name (de440*.bsp is DE440). An unreadable file is refused at start-up; a fix outside the kernels' span is refused with the span named.",
            None, &[])
        },
        node("use_sim_time", V::Bool(false),
            "Take ROS time from /clock (for replay with --clock). Node only.",
            None, false),
        node("stamp.clock_zero_ns", V::Integer(-1),
            "ROS time, ns, of receiver clock reading 0; -1: learned from the first arrival (its header.stamp minus its clock reading as ROS time, or now minus that when the stamp is 0 but the reading is not). Node only; the offline commands use 0.",
            i(-1, i64::MAX), false),
        node("diagnostics.period_s", V::Double(1.0),
            "Period of /diagnostics, s of wall clock. Node only.",
            d(0.05, 60.0), false),
        node("diagnostics.hardware_id", V::String("pulsar_nav".into()),
            "hardware_id of the node's diagnostic statuses. Node only.",
            None, false),
        node("input.queue_depth", V::Integer(100_000),
            "KEEP_LAST depth of the Reliable pulse_arrivals subscription (bursts of 100k arrivals/s); also the most arrivals held while waiting for a SourceSet. Node only, start-up only.",
            i(1, 10_000_000), true),
        // ROS integration (node only): TF, lifecycle, QoS overrides.
        node("publish_tf", V::Bool(false),
            "Broadcast frame_id -> child_frame_id on /tf (tf2_msgs/msg/TFMessage) with each OK fix, stamped with the fix (relative fixes under relative_frame_id). Node only, start-up only.",
            None, true),
        node("autostart", V::Bool(true),
            "Managed lifecycle: true goes straight to active at start-up (configure, then activate), for graphs without a lifecycle manager; false starts unconfigured and waits for ~/change_state. Node only, start-up only.",
            None, true),
    ]
}

fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Whether a value of type `got` is accepted for a parameter of type
/// `want` (integers are accepted for doubles, element-wise for arrays).
pub fn compatible(got: ParamType, want: ParamType) -> bool {
    got == want
        || (got == ParamType::Integer && want == ParamType::Double)
        || (got == ParamType::IntegerArray && want == ParamType::DoubleArray)
}

/// Refuses unknown names (with the closest known one), wrong types and
/// values over their size limit ([`ParamDescriptor::check_size`]).
pub fn check_known(map: &ParamMap) -> Result<(), ParamError> {
    let table = describe();
    for (name, value) in map {
        let Some(d) = table.iter().find(|d| d.name == name) else {
            let best = table
                .iter()
                .map(|d| (distance(name, d.name), d.name))
                .min()
                .filter(|(k, _)| *k <= 4)
                .map(|(_, n)| n.to_string());
            return Err(ParamError::Unknown {
                name: name.clone(),
                suggestion: best,
                known: table.iter().map(|d| d.name).collect::<Vec<_>>().join(", "),
            });
        };
        if !compatible(value.param_type(), d.ty) {
            return Err(ParamError::WrongType {
                name: name.clone(),
                value: value.to_string(),
                got: value.param_type(),
                want: d.ty,
            });
        }
        d.check_size(value)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_described_once_with_a_sane_default() {
        let t = describe();
        for (k, d) in t.iter().enumerate() {
            assert!(!d.description.is_empty(), "{}", d.name);
            assert!(t[..k].iter().all(|o| o.name != d.name), "{} twice", d.name);
            assert!(!d.name.contains(['-', '+']), "{}: not a ROS name", d.name);
            if let Some(v) = &d.default {
                assert_eq!(v.param_type(), d.ty, "{}", d.name);
                match (v, d.range) {
                    (ParamValue::Double(x), Some(ParamRange::Double { from, to })) => {
                        assert!((from..=to).contains(x), "{}", d.name)
                    }
                    (ParamValue::Integer(x), Some(ParamRange::Integer { from, to })) => {
                        assert!((from..=to).contains(x), "{}", d.name)
                    }
                    (ParamValue::String(s), _) if !d.choices.is_empty() => {
                        assert!(d.choices.contains(&s.as_str()), "{}", d.name)
                    }
                    _ => {}
                }
            }
        }
        // 41 + 4 beacon rows (sources.*) + 35 filter.* rows.
        assert_eq!(t.len(), 80);
        let m = t.iter().find(|d| d.name == "solver.method").unwrap();
        assert_eq!(
            m.constraints(),
            "one of: octet, octet-grid, window, filter; strings at most 256 bytes"
        );
        let p = t.iter().find(|d| d.name == "sources.par_files").unwrap();
        assert_eq!(
            p.constraints(),
            "at most 10000 entries; strings at most 4096 bytes"
        );
    }

    #[test]
    fn typos_and_wrong_types_are_refused() {
        let mut m = ParamMap::new();
        m.insert("solver.windw_s".into(), ParamValue::Double(3.0));
        let e = check_known(&m).unwrap_err().to_string();
        assert!(e.contains("did you mean \"solver.window_s\""), "{e}");
        let mut m = ParamMap::new();
        m.insert("solver.degree".into(), ParamValue::String("two".into()));
        let e = check_known(&m).unwrap_err().to_string();
        assert!(
            e.contains("solver.degree = \"two\" has type string, but must be a integer"),
            "{e}"
        );
        let mut m = ParamMap::new();
        m.insert("solver.window_s".into(), ParamValue::Integer(3));
        m.insert("sources.period_s".into(), ParamValue::IntegerArray(vec![1]));
        check_known(&m).unwrap();
    }

    #[test]
    fn strings_and_arrays_over_their_limit_are_refused_naming_it() {
        let mut m = ParamMap::new();
        m.insert("frame_id".into(), ParamValue::String("x".repeat(100_000)));
        let e = check_known(&m).unwrap_err().to_string();
        assert!(
            e.contains("frame_id: the string is 100000 bytes, more than the 256 allowed"),
            "{e}"
        );
        let mut m = ParamMap::new();
        m.insert("frame_id".into(), ParamValue::String("x".repeat(256)));
        check_known(&m).unwrap();
        let mut m = ParamMap::new();
        m.insert(
            "sources.period_s".into(),
            ParamValue::DoubleArray(vec![0.01; 10_001]),
        );
        let e = check_known(&m).unwrap_err().to_string();
        assert!(
            e.contains("sources.period_s: the array is 10001 entries, more than the 10000 allowed"),
            "{e}"
        );
        let mut m = ParamMap::new();
        m.insert(
            "sources.names".into(),
            ParamValue::StringArray(vec!["A".into(), "B".repeat(257)]),
        );
        let e = check_known(&m).unwrap_err().to_string();
        assert!(
            e.contains("sources.names: entry 1 is 257 bytes, more than the 256"),
            "{e}"
        );
        let mut m = ParamMap::new();
        m.insert(
            "sources.par_files".into(),
            ParamValue::StringArray(vec!["/d/".repeat(1000)]),
        );
        check_known(&m).unwrap();
    }
}
