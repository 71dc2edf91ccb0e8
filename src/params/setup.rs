//! [`ParamMap`] → [`NavSetup`]: every parameter check in one place.

use std::path::Path;

use super::table::{check_known, describe, ParamRange, DIRECTION_FRAMES};
use super::{ParamError, ParamMap, ParamValue};
use crate::dd::Dd;
use crate::engine::{Method, NavConfig, OriginMode};
use crate::ephemeris::Body;
use crate::gravity::PropagationModel;
use crate::msg::convert::{source_set_info, SourceSetInfo};
use crate::msg::SourceSet;
use crate::pipeline::PipelineConfig;
use crate::pipeline::{Output, Pipeline};
use crate::solver::{Alignment, Origin, SolverKind};
use crate::source::{Direction, Source, SpinModel};
use crate::visibility::{GroundSite, VisibilityModel};

use super::propagation::{PropagationSetup, Resolved};

/// What a parameter set configures: the sources (may be empty: then the
/// frame comes from the input, e.g. a bag's `SourceSet`), the navigator
/// configuration, and the publishing settings.
#[derive(Clone, Debug, PartialEq)]
pub struct NavSetup {
    /// The sources, in parameter order (empty when no `sources.*` is given).
    pub sources: Vec<Source>,
    /// The navigator configuration (validated).
    pub cfg: NavConfig,
    /// `solver.default_sigma_s`: the sigma for arrivals with sigma 0, s.
    pub default_sigma_s: f64,
    /// `solver.min_sources`: fixes using fewer sources are invalid.
    pub min_sources: usize,
    /// `frame_id`.
    pub frame_id: String,
    /// `relative_frame_id`: the frame of fixes relative to the first
    /// reception.
    pub relative_frame_id: String,
    /// `child_frame_id`.
    pub child_frame_id: String,
    /// `sources.exclude`: names left out of the frame (applied by [`crate::pipeline::PipelineConfig::frame_sources`]).
    pub exclude: Vec<String>,
    /// `propagation.model` and `ephemeris.files` (the kernels loaded).
    pub propagation: PropagationSetup,
    /// The settings only the ROS node reads.
    pub node: NodeSettings,
}

/// The parameters only the ROS node reads (validated with the rest; the
/// offline commands ignore them).
#[derive(Clone, Debug, PartialEq)]
pub struct NodeSettings {
    /// `use_sim_time`.
    pub use_sim_time: bool,
    /// `stamp.clock_zero_ns`: `None` (-1) means learned from the first arrival.
    pub clock_zero_ns: Option<i64>,
    /// `diagnostics.period_s`.
    pub diagnostics_period_s: f64,
    /// `diagnostics.hardware_id`.
    pub hardware_id: String,
    /// `input.queue_depth`.
    pub queue_depth: usize,
}

impl NavSetup {
    /// The `header.frame_id` of a fix with this origin: `frame_id` for
    /// absolute fixes, `relative_frame_id` for relative ones.
    pub fn frame_id_of(&self, origin: Origin) -> &str {
        match origin {
            Origin::Absolute => &self.frame_id,
            Origin::FirstReception { .. } => &self.relative_frame_id,
        }
    }

    /// The pipeline configuration these parameters describe (hold-back
    /// limit: `input.queue_depth`).
    pub fn pipeline_config(&self) -> PipelineConfig {
        PipelineConfig {
            nav: self.cfg.clone(),
            sources: self.sources.clone(),
            exclude: self.exclude.clone(),
            default_sigma_s: self.default_sigma_s,
            min_sources: self.min_sources,
            hold_limit: self.node.queue_depth.max(1),
        }
    }

    /// The pipeline configuration for data whose `SourceSet` says `info`:
    /// the declared propagation model (or `propagation.model`'s override)
    /// with the set's time origin and the loaded ephemeris. Front ends call
    /// this when the first `SourceSet` arrives and reconfigure the pipeline
    /// with it ([`crate::pipeline::Pipeline::reconfigured`]).
    pub fn pipeline_config_for(
        &self,
        info: &SourceSetInfo,
    ) -> Result<(PipelineConfig, Resolved), ParamError> {
        let r = self
            .propagation
            .resolve(info.propagation_model, &info.time_origin_mjd)?;
        let mut cfg = self.pipeline_config();
        cfg.nav.propagation = r.propagation.clone();
        cfg.nav
            .validate()
            .map_err(|e| ParamError::Inconsistent(format!("propagation: {e}")))?;
        Ok((cfg, r))
    }
}

/// The first `SourceSet` of the input declares the propagation model: the
/// pipeline is rebuilt with [`NavSetup::pipeline_config_for`] (keeping its
/// held-back arrivals and counters) before the set is offered. Every front
/// end (`solve`, the node) calls this once, on the first set, so that they
/// solve the same model.
pub fn adopt_declared_propagation(
    setup: &NavSetup,
    pipe: &mut Pipeline,
    set: &SourceSet,
    out: &mut Vec<Output>,
) -> Result<Resolved, String> {
    let info = source_set_info(set).map_err(|e| e.to_string())?;
    let (cfg, r) = setup
        .pipeline_config_for(&info)
        .map_err(|e| e.to_string())?;
    let mut next = pipe.reconfigured(cfg).map_err(|e| e.to_string())?;
    next.take_held_from(pipe, out);
    *pipe = next;
    Ok(r)
}

/// Typed access to a checked map, with the table's defaults.
struct Get<'a> {
    map: &'a ParamMap,
}

fn invalid(name: &str, value: impl ToString, allowed: impl Into<String>) -> ParamError {
    ParamError::Invalid {
        name: name.to_string(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

impl Get<'_> {
    fn value(&self, name: &str) -> Option<ParamValue> {
        self.map.get(name).cloned().or_else(|| {
            describe()
                .into_iter()
                .find(|d| d.name == name)
                .and_then(|d| d.default)
        })
    }

    fn range_check(&self, name: &str, x: f64) -> Result<f64, ParamError> {
        let d = describe().into_iter().find(|d| d.name == name);
        if let Some(ParamRange::Double { from, to }) = d.and_then(|d| d.range) {
            if !(x.is_finite() && x >= from && x <= to) {
                return Err(invalid(
                    name,
                    format!("{x:?}"),
                    format!("must be a finite number in [{from:e}, {to:e}]"),
                ));
            }
        }
        Ok(x)
    }

    fn double(&self, name: &str) -> Result<f64, ParamError> {
        let x = match self.value(name) {
            Some(ParamValue::Double(x)) => x,
            Some(ParamValue::Integer(i)) => i as f64,
            _ => return Err(untyped(name)),
        };
        self.range_check(name, x)
    }

    fn integer(&self, name: &str) -> Result<i64, ParamError> {
        let Some(ParamValue::Integer(v)) = self.value(name) else {
            return Err(untyped(name));
        };
        let d = describe().into_iter().find(|d| d.name == name);
        if let Some(ParamRange::Integer { from, to }) = d.and_then(|d| d.range) {
            if !(from..=to).contains(&v) {
                return Err(invalid(
                    name,
                    v,
                    format!("must be an integer in {from} ..= {to}"),
                ));
            }
        }
        Ok(v)
    }

    fn boolean(&self, name: &str) -> bool {
        matches!(self.value(name), Some(ParamValue::Bool(true)))
    }

    /// A choice parameter as its settings enum ([`crate::names`]); the
    /// table's choices are the enum's names, so an unknown one is refused
    /// with the list.
    fn named<T: std::str::FromStr<Err = crate::names::UnknownName>>(
        &self,
        name: &str,
    ) -> Result<T, ParamError> {
        let s = self.choice(name)?;
        s.parse::<T>().map_err(|e| {
            invalid(
                name,
                format!("{s:?}"),
                format!("must be one of: {}", e.valid.join(", ")),
            )
        })
    }

    fn choice(&self, name: &str) -> Result<String, ParamError> {
        let Some(ParamValue::String(s)) = self.value(name) else {
            return Err(untyped(name));
        };
        let d = describe().into_iter().find(|d| d.name == name);
        if let Some(d) = d.filter(|d| !d.choices.is_empty()) {
            if !d.choices.contains(&s.as_str()) {
                return Err(invalid(
                    name,
                    format!("{s:?}"),
                    format!("must be one of: {}", d.choices.join(", ")),
                ));
            }
        }
        Ok(s)
    }

    fn text(&self, name: &str) -> Result<String, ParamError> {
        let Some(ParamValue::String(s)) = self.value(name) else {
            return Err(untyped(name));
        };
        if s.trim().is_empty() || s.contains(char::is_whitespace) {
            return Err(invalid(
                name,
                format!("{s:?}"),
                "must be a non-empty name without spaces",
            ));
        }
        Ok(s)
    }

    fn strings(&self, name: &str) -> Option<Vec<String>> {
        match self.map.get(name) {
            Some(ParamValue::StringArray(v)) => Some(v.clone()),
            _ => None,
        }
    }

    fn doubles(&self, name: &str) -> Result<Option<Vec<f64>>, ParamError> {
        let v = match self.map.get(name) {
            Some(ParamValue::DoubleArray(v)) => v.clone(),
            Some(ParamValue::IntegerArray(v)) => v.iter().map(|&i| i as f64).collect(),
            _ => return Ok(None),
        };
        for (k, &x) in v.iter().enumerate() {
            self.range_check(name, x)
                .map_err(|e| rename(e, &format!("{name}[{k}]")))?;
        }
        Ok(Some(v))
    }
}

fn rename(e: ParamError, name: &str) -> ParamError {
    match e {
        ParamError::Invalid { value, allowed, .. } => ParamError::Invalid {
            name: name.to_string(),
            value,
            allowed,
        },
        other => other,
    }
}

/// Cannot happen after [`check_known`] (types checked, every scalar has a
/// default); an error rather than a panic all the same.
fn untyped(name: &str) -> ParamError {
    ParamError::Inconsistent(format!(
        "parameter {name}: no value of its type (an inconsistency in the parameter table)"
    ))
}

/// The `filter.*` block; the initial state must be given (never guessed):
/// by `filter.initial.*`, or (`filter.initial.from: window_fix`) by the
/// first OK fix of the window solver of `solver.window_s` and
/// `solver.degree`.
fn filter_config(g: &Get) -> Result<crate::filter::FilterConfig, ParamError> {
    use crate::filter::{CentralBody, FilterConfig, InitialFrom, ProcessModel, WindowStart};
    let from = g.named::<InitialFrom>("filter.initial.from")?;
    let required = |name: &str| -> Result<(), ParamError> {
        if g.map.contains_key(name) {
            Ok(())
        } else {
            Err(ParamError::Inconsistent(format!(
                "solver.method filter starts from an explicit initial state, but {name} is not given: set filter.initial.clock_s, time_s, position_m and velocity_mps (and their sigma_*), or filter.initial.from: window_fix to start from the first OK window fix"
            )))
        }
    };
    let given = [
        "filter.initial.clock_s",
        "filter.initial.time_s",
        "filter.initial.position_m",
    ];
    match from {
        InitialFrom::Parameters => {
            for name in given.iter().chain(&["filter.initial.velocity_mps"]) {
                required(name)?;
            }
        }
        InitialFrom::WindowFix => {
            if let Some(name) = given.iter().find(|n| g.map.contains_key(**n)) {
                return Err(ParamError::Inconsistent(format!(
                    "filter.initial.from is window_fix, so the initial state is the first OK window fix, but {name} is given too: drop it, or set filter.initial.from: parameters"
                )));
            }
        }
    }
    let triple = |name: &str| -> Result<[f64; 3], ParamError> {
        let v = g.doubles(name)?.unwrap_or_default();
        <[f64; 3]>::try_from(v.as_slice())
            .map_err(|_| invalid(name, format!("{v:?}"), "must be three numbers [x, y, z]"))
    };
    let exact = |name: &str| -> Result<f64, ParamError> {
        match g.map.get(name) {
            Some(ParamValue::Double(x)) => g.range_check(name, *x),
            Some(ParamValue::Integer(i)) => g.range_check(name, *i as f64),
            _ => Err(untyped(name)),
        }
    };
    let d = FilterConfig::default();
    let mut f = FilterConfig {
        process_model: g.named::<ProcessModel>("filter.process_model")?,
        central_body: g.named::<CentralBody>("filter.central_body")?,
        j2: g.boolean("filter.j2"),
        pole_of_date: g.boolean("filter.pole_of_date"),
        underweighting: g.double("filter.underweighting")?,
        batch_until_sigma_m: g.double("filter.batch_until_sigma_m")?,
        step_s: g.double("filter.step_s")?,
        ..d
    };
    f.initial_from = from;
    f.window_start = WindowStart {
        width_s: g.double("solver.window_s")?,
        degree: g.integer("solver.degree")? as usize,
    };
    f.sigma_warn_m = g.double("filter.sigma_warn_m")?;
    if from == InitialFrom::Parameters {
        f.initial.clock_s = exact("filter.initial.clock_s")?;
        f.initial.time_s = exact("filter.initial.time_s")?;
        f.initial.position_m = triple("filter.initial.position_m")?;
    }
    if g.map.contains_key("filter.initial.velocity_mps") {
        f.initial.velocity_mps = triple("filter.initial.velocity_mps")?;
    }
    f.initial.clock_rate = g.double("filter.initial.clock_rate")?;
    f.initial.sigma_time_s = g.double("filter.initial.sigma_time_s")?;
    f.initial.sigma_position_m = g.double("filter.initial.sigma_position_m")?;
    f.initial.sigma_velocity_mps = g.double("filter.initial.sigma_velocity_mps")?;
    f.initial.sigma_clock_rate = g.double("filter.initial.sigma_clock_rate")?;
    if f.process_model == ProcessModel::EarthSite {
        if !g.map.contains_key("filter.initial.site_m") {
            return Err(ParamError::Inconsistent(
                "filter.process_model earth-site estimates the site from a prior, but filter.initial.site_m is not given: set it to the site's Earth-fixed [x, y, z], m, and filter.initial.sigma_site_m to its one sigma".into(),
            ));
        }
        f.initial.site_m = triple("filter.initial.site_m")?;
    }
    f.initial.sigma_site_m = g.double("filter.initial.sigma_site_m")?;
    f.earth.angle_at_t0_rad = g.double("filter.earth.rotation_angle_rad")?;
    f.earth.rate_rad_s = g.double("filter.earth.rotation_rate_rad_s")?;
    if g.map.contains_key("filter.earth.pole") {
        f.earth.pole = triple("filter.earth.pole")?;
    }
    if g.boolean("filter.earth.of_date") {
        let given: Vec<&str> = [
            "filter.earth.rotation_angle_rad",
            "filter.earth.rotation_rate_rad_s",
            "filter.earth.pole",
        ]
        .into_iter()
        .filter(|k| g.map.contains_key(*k))
        .collect();
        if !given.is_empty() {
            return Err(ParamError::Inconsistent(format!(
                "filter.earth.of_date computes the Earth's rotation, but {} is also given: drop one or the other",
                given.join(", ")
            )));
        }
        f.earth_of_date = Some(g.double("filter.earth.ut1_minus_utc_s")?);
    }
    f.noise.acceleration_psd = g.double("filter.noise.acceleration_psd")?;
    f.noise.clock_phase_psd = g.double("filter.noise.clock_phase_psd")?;
    f.noise.clock_rate_psd = g.double("filter.noise.clock_rate_psd")?;
    f.noise.clock_drift_psd = g.double("filter.noise.clock_drift_psd")?;
    f.nis.alpha = g.double("filter.nis.alpha")?;
    f.nis.exclude_after = g.integer("filter.nis.exclude_after")? as u32;
    f.nis.readmit_after = g.integer("filter.nis.readmit_after")? as u32;
    f.nis.divergence_after = g.integer("filter.nis.divergence_after")? as u32;
    f.nis.reset_sigma_position_m = g.double("filter.nis.reset_sigma_position_m")?;
    f.nis.reset_sigma_velocity_mps = g.double("filter.nis.reset_sigma_velocity_mps")?;
    f.validate()
        .map_err(|e| ParamError::Inconsistent(e.to_string()))?;
    Ok(f)
}

/// Validates `map` (names, types, ranges, consistency) and builds the setup.
/// `.par` files named in `sources.par_files` are read here.
pub fn nav_setup(map: &ParamMap) -> Result<NavSetup, ParamError> {
    check_known(map)?;
    let g = Get { map };
    let method = match g.named::<SolverKind>("solver.method")? {
        SolverKind::Octet => Method::Octet,
        SolverKind::OctetGrid => Method::OctetGrid,
        SolverKind::Window => Method::Window {
            width_s: g.double("solver.window_s")?,
            degree: g.integer("solver.degree")? as usize,
            alignment: g.named::<Alignment>("solver.alignment")?,
        },
        SolverKind::Filter => Method::Filter(filter_config(&g)?),
    };
    let origin = g.named::<OriginMode>("solver.origin")?;
    let mut cfg = NavConfig {
        method,
        fix_interval_s: g.double("solver.fix_interval_s")?,
        origin,
        ..NavConfig::default()
    };
    cfg.max_lead_s = g.double("input.max_lead_s")?;
    cfg.combine.max_gdop = g.double("solver.max_gdop")?;
    cfg.combine.warn_gdop = cfg.combine.warn_gdop.min(cfg.combine.max_gdop);
    cfg.combine.fault_exclusion = g.boolean("solver.fault_exclusion");
    cfg.raim = crate::solver::raim::RaimConfig {
        exclude_after: g.integer("solver.raim.exclude_after")? as u32,
        readmit_after: g.integer("solver.raim.readmit_after")? as u32,
    };
    cfg.visibility = visibility(&g)?;
    cfg.validate()
        .map_err(|e| ParamError::Inconsistent(format!("solver settings: {e}")))?;
    if g.text("relative_frame_id")? == g.text("frame_id")? {
        return Err(ParamError::Inconsistent(
            "relative_frame_id equals frame_id: relative fixes (origin at the first reception) must not be published in the absolute frame; give them different names".into(),
        ));
    }
    let forced = match g.choice("propagation.model")?.as_str() {
        "declared" => None,
        m => Some(
            m.parse::<PropagationModel>()
                .map_err(|e| invalid("propagation.model", format!("{m:?}"), e.to_string()))?,
        ),
    };
    let propagation =
        PropagationSetup::new(forced, g.strings("ephemeris.files").unwrap_or_default())?;
    Ok(NavSetup {
        sources: sources(&g, &propagation)?,
        propagation,
        cfg,
        default_sigma_s: g.double("solver.default_sigma_s")?,
        min_sources: g.integer("solver.min_sources")? as usize,
        frame_id: g.text("frame_id")?,
        relative_frame_id: g.text("relative_frame_id")?,
        child_frame_id: g.text("child_frame_id")?,
        exclude: g.strings("sources.exclude").unwrap_or_default(),
        node: NodeSettings {
            use_sim_time: g.boolean("use_sim_time"),
            clock_zero_ns: Some(g.integer("stamp.clock_zero_ns")?).filter(|z| *z >= 0),
            diagnostics_period_s: g.double("diagnostics.period_s")?,
            hardware_id: g.text("diagnostics.hardware_id")?,
            queue_depth: g.integer("input.queue_depth")? as usize,
        },
    })
}

/// The `visibility.*` block: what can hide a source.
fn visibility(g: &Get) -> Result<VisibilityModel, ParamError> {
    let mask = g.double("visibility.elevation_mask_deg")?;
    let site = GroundSite {
        lat_deg: g.double("visibility.site_lat_deg")?,
        lon_deg: g.double("visibility.site_lon_deg")?,
        theta0_rad: g.double("visibility.era_at_clock_zero_rad")?,
        omega_rad_s: crate::visibility::EARTH_OMEGA_RAD_S,
    };
    let mut occulting = Vec::new();
    for name in g.strings("visibility.occulting_bodies").unwrap_or_default() {
        occulting.push(match name.as_str() {
            "earth" => Body::Earth,
            "moon" => Body::Moon,
            other => {
                return Err(ParamError::Inconsistent(format!(
                    "visibility.occulting_bodies: {other:?} is not one of earth, moon"
                )))
            }
        });
    }
    let sun = g.double("visibility.sun_avoidance_deg")?;
    Ok(VisibilityModel {
        elevation_mask: (mask > -90.0).then_some((site, mask)),
        occulting,
        sun_avoidance_deg: (sun > 0.0).then_some(sun),
    })
}

fn check_len<T>(name: &str, v: &[T], n: usize, what: &str) -> Result<(), ParamError> {
    if v.len() != n {
        return Err(ParamError::Inconsistent(format!(
            "{name} has {} entries, but {what} has {n}; give one per source",
            v.len()
        )));
    }
    Ok(())
}

fn sources(g: &Get, prop: &PropagationSetup) -> Result<Vec<Source>, ParamError> {
    let given: Vec<&str> = g
        .map
        .keys()
        .filter(|k| k.starts_with("sources.") && *k != "sources.exclude")
        .map(String::as_str)
        .collect();
    if given.is_empty() {
        return Ok(Vec::new());
    }
    if let Some(files) = g.strings("sources.par_files") {
        if let Some(other) = given
            .iter()
            .find(|k| **k != "sources.par_files" && **k != "sources.names")
        {
            return Err(ParamError::Inconsistent(format!(
                "{other} cannot be combined with sources.par_files (the .par files define the sources)"
            )));
        }
        let list = par_sources(&files, prop)?;
        if let Some(names) = g.strings("sources.names") {
            check_len("sources.names", &names, list.len(), "sources.par_files")?;
            for (k, (n, s)) in names.iter().zip(&list).enumerate() {
                if *n != s.name {
                    return Err(invalid(
                        &format!("sources.names[{k}]"),
                        format!("{n:?}"),
                        format!("must equal the PSR name {:?} of {}", s.name, files[k]),
                    ));
                }
            }
        }
        return finish(list);
    }
    let names = g.strings("sources.names").ok_or_else(|| {
        ParamError::Inconsistent(format!(
            "{} given without sources.names; name every source (or give sources.par_files)",
            given[0]
        ))
    })?;
    let n = names.len();
    let f0 = g.strings("sources.f0_hz");
    let period = g.doubles("sources.period_s")?;
    let spins: Vec<SpinModel> = match (f0, period) {
        (Some(_), Some(_)) => {
            return Err(ParamError::Inconsistent(
                "give sources.f0_hz or sources.period_s, not both".into(),
            ))
        }
        (None, None) => {
            return Err(ParamError::Inconsistent(
                "sources.names needs sources.f0_hz (decimal text, Hz) or sources.period_s (s)"
                    .into(),
            ))
        }
        (Some(f0), None) => {
            check_len("sources.f0_hz", &f0, n, "sources.names")?;
            f0.iter()
                .enumerate()
                .map(|(k, t)| {
                    Dd::parse_decimal(t)
                        .filter(|x| x.is_finite() && x.to_f64() > 0.0)
                        .map(|f0_hz| SpinModel { f0_hz, f1_hz_per_s: 0.0 })
                        .ok_or_else(|| {
                            invalid(
                                &format!("sources.f0_hz[{k}]"),
                                format!("{t:?}"),
                                "must be a positive decimal number of Hz, e.g. \"173.6879458121843067861936\"",
                            )
                        })
                })
                .collect::<Result<_, _>>()?
        }
        (None, Some(p)) => {
            check_len("sources.period_s", &p, n, "sources.names")?;
            p.iter()
                .map(|&p| SpinModel {
                    f0_hz: Dd::ONE / Dd::from_f64(p),
                    f1_hz_per_s: 0.0,
                })
                .collect()
        }
    };
    let f1 = g.doubles("sources.f1_hz_per_s")?.unwrap_or(vec![0.0; n]);
    check_len("sources.f1_hz_per_s", &f1, n, "sources.names")?;
    let dirs = directions(g, n)?;
    let beacons = if dirs.iter().any(Option::is_none) {
        Some(BeaconParams::read(g, n, prop)?)
    } else {
        None
    };
    let mut list = Vec::with_capacity(n);
    for k in 0..n {
        let spin = SpinModel {
            f1_hz_per_s: f1[k],
            ..spins[k]
        };
        let s = match (dirs[k], &beacons) {
            (Some(dir), _) => Source::new(names[k].clone(), spin, dir)
                .map_err(|e| ParamError::Source(format!("sources[{k}] ({}): {e}", names[k])))?,
            (None, None) => {
                return Err(ParamError::Inconsistent("beacon parameters missing".into()))
            }
            (None, Some(b)) => {
                let period = (Dd::ONE / spin.f0_hz).to_f64();
                super::beacons::beacon_source(
                    k,
                    &names[k],
                    period,
                    &b.orbit[k],
                    &b.elements[6 * k..6 * k + 6],
                    &b.clock[2 * k..2 * k + 2],
                    &b.context,
                    &b.kernels,
                )?
            }
        };
        list.push(s);
    }
    finish(list)
}

/// The beacon arrays of a parameter file, checked for length.
struct BeaconParams {
    orbit: Vec<String>,
    elements: Vec<f64>,
    clock: Vec<f64>,
    context: std::sync::Arc<crate::beacon::BeaconContext>,
    kernels: Vec<Vec<u8>>,
}

impl BeaconParams {
    fn read(g: &Get, n: usize, prop: &PropagationSetup) -> Result<BeaconParams, ParamError> {
        let need = |name: &str| {
            ParamError::Inconsistent(format!(
                "a beacon source (direction_frame beacon) needs {name}"
            ))
        };
        let orbit = g
            .strings("sources.beacon_orbit")
            .ok_or_else(|| need("sources.beacon_orbit"))?;
        check_len("sources.beacon_orbit", &orbit, n, "sources.names")?;
        let elements = g
            .doubles("sources.beacon_elements")?
            .ok_or_else(|| need("sources.beacon_elements (6 per source)"))?;
        check_len(
            "sources.beacon_elements",
            &elements,
            6 * n,
            "6 x sources.names",
        )?;
        let clock = g
            .doubles("sources.beacon_clock")?
            .unwrap_or(vec![0.0; 2 * n]);
        check_len("sources.beacon_clock", &clock, 2 * n, "2 x sources.names")?;
        let origin = match g.value("sources.time_origin_mjd") {
            Some(ParamValue::String(s)) => s,
            _ => return Err(need("sources.time_origin_mjd (TDB MJD as text)")),
        };
        let context = super::beacons::context(&origin, prop.ephemeris().clone())?;
        let mut kernels = Vec::new();
        if orbit.iter().any(|o| o.starts_with("spk:")) {
            if prop.files.is_empty() {
                return Err(need(
                    "ephemeris.files (the kernels an spk:<NAIF id> beacon is read from)",
                ));
            }
            for f in &prop.files {
                kernels.push(std::fs::read(f).map_err(|e| {
                    ParamError::Source(format!("cannot read kernel {f} for an spk beacon: {e}"))
                })?);
            }
        }
        Ok(BeaconParams {
            orbit,
            elements,
            clock,
            context,
            kernels,
        })
    }
}

fn finish(list: Vec<Source>) -> Result<Vec<Source>, ParamError> {
    crate::frame::NullFrame::new(list.clone())
        .map_err(|e| ParamError::Source(format!("the sources do not make a null frame: {e}")))?;
    Ok(list)
}

/// Each source's direction; `None` for a beacon (its direction varies).
fn directions(g: &Get, n: usize) -> Result<Vec<Option<Direction>>, ParamError> {
    let frames = g.strings("sources.direction_frame").ok_or_else(|| {
        ParamError::Inconsistent(format!(
            "sources.direction_frame is missing: say for each source how its direction is given ({})",
            DIRECTION_FRAMES.join(", ")
        ))
    })?;
    let frames = if frames.len() == 1 {
        vec![frames[0].clone(); n]
    } else {
        check_len("sources.direction_frame", &frames, n, "sources.names")?;
        frames
    };
    let lon = g.doubles("sources.lon_deg")?;
    let lat = g.doubles("sources.lat_deg")?;
    let icrs = g.doubles("sources.direction_icrs")?;
    let need_angles = frames.iter().any(|f| f != "icrs" && f != "beacon");
    let need_icrs = frames.iter().any(|f| f == "icrs");
    if need_angles {
        match (&lon, &lat) {
            (Some(a), Some(b)) => {
                check_len("sources.lon_deg", a, n, "sources.names")?;
                check_len("sources.lat_deg", b, n, "sources.names")?;
            }
            _ => {
                return Err(ParamError::Inconsistent(
                    "ecliptic and equatorial directions need sources.lon_deg and sources.lat_deg"
                        .into(),
                ))
            }
        }
    }
    if need_icrs {
        match &icrs {
            Some(v) => check_len("sources.direction_icrs", v, 3 * n, "3 x sources.names")?,
            None => {
                return Err(ParamError::Inconsistent(
                    "icrs directions need sources.direction_icrs (3 numbers per source)".into(),
                ))
            }
        }
    }
    frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let (lo, la) = (
                lon.as_ref().map_or(0.0, |v| v[k]),
                lat.as_ref().map_or(0.0, |v| v[k]),
            );
            match f.as_str() {
                "ecliptic" => Ok(Some(Direction::ecliptic_deg(lo, la))),
                "equatorial" => Ok(Some(Direction::radec_deg(lo, la))),
                "icrs" => {
                    let v = icrs.as_ref().expect("checked above");
                    Ok(Some(Direction::Icrs([
                        v[3 * k],
                        v[3 * k + 1],
                        v[3 * k + 2],
                    ])))
                }
                "beacon" => Ok(None),
                other => Err(invalid(
                    &format!("sources.direction_frame[{k}]"),
                    format!("{other:?}"),
                    format!("must be one of: {}", DIRECTION_FRAMES.join(", ")),
                )),
            }
        })
        .collect()
}

fn par_sources(files: &[String], prop: &PropagationSetup) -> Result<Vec<Source>, ParamError> {
    files
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let par = crate::timing::load_par(Path::new(f))
                .map_err(|e| ParamError::Source(format!("sources.par_files[{k}]: {e}")))?;
            if let Some(eph) = &par.ephem {
                prop.check_ephem(eph, f)
                    .map_err(|e| ParamError::Source(format!("sources.par_files[{k}]: {e}")))?;
            }
            par.to_source()
                .map_err(|e| ParamError::Source(format!("sources.par_files[{k}]: {e}")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::parse_params_yaml;

    fn setup(body: &str) -> Result<NavSetup, ParamError> {
        let text = format!("pulsar_nav:\n  ros__parameters:\n{body}");
        nav_setup(&parse_params_yaml(&text, "pulsar_nav", None).unwrap())
    }

    #[test]
    fn defaults_match_the_engine() {
        let s = setup("    {}\n").unwrap();
        assert_eq!(s.cfg, NavConfig::default());
        assert_eq!(s.frame_id, "icrs");
        assert_eq!(s.child_frame_id, "receiver");
        assert_eq!(s.default_sigma_s, 1e-6);
        assert_eq!(s.min_sources, 4);
        let p = s.pipeline_config();
        assert_eq!(p.effective_sigma(0.0), Some(1e-6));
        assert_eq!(p.effective_sigma(2e-9), Some(2e-9));
        assert_eq!(p.effective_sigma(-1.0), None);
        assert_eq!(p.effective_sigma(f64::NAN), None);
    }

    #[test]
    fn solver_settings_are_read() {
        let s = setup(
            "    solver:\n      method: window\n      window_s: 60\n      degree: 1\n      alignment: centred\n      fix_interval_s: 5.0\n      origin: first_reception\n      fault_exclusion: false\n      max_gdop: 500.0\n",
        )
        .unwrap();
        assert_eq!(
            s.cfg.method,
            Method::Window {
                width_s: 60.0,
                degree: 1,
                alignment: Alignment::Centred
            }
        );
        assert_eq!(s.cfg.fix_interval_s, 5.0);
        assert_eq!(s.cfg.origin, OriginMode::FirstReception);
        assert!(!s.cfg.combine.fault_exclusion);
        assert_eq!(s.cfg.combine.max_gdop, 500.0);
        assert_eq!(s.cfg.combine.warn_gdop, 500.0);
    }

    const FILTER_INIT: &str = "    solver.method: filter\n    filter.initial.clock_s: 10.0\n    filter.initial.time_s: 12.5\n    filter.initial.position_m: [1.0e11, 2.0, 3.0]\n    filter.initial.velocity_mps: [3.0e4, 0.0, 1.0]\n";

    #[test]
    fn the_earth_site_model_needs_the_site_and_reads_the_rotation() {
        let base = format!("{FILTER_INIT}    filter.process_model: earth-site\n");
        let e = setup(&base).unwrap_err().to_string();
        assert!(e.contains("filter.initial.site_m is not given"), "{e}");
        let s = setup(&format!(
            "{base}    filter.initial.site_m: [-4554231.5, 2816759.1, -3454036.3]\n    filter.initial.sigma_site_m: 50.0\n    filter.earth.rotation_angle_rad: 1.25\n    filter.earth.pole: [0.0, 0.6, 0.8]\n"
        ))
        .unwrap();
        let Method::Filter(f) = s.cfg.method else {
            panic!("{:?}", s.cfg.method);
        };
        assert_eq!(f.process_model, crate::filter::ProcessModel::EarthSite);
        assert_eq!(f.initial.site_m, [-4554231.5, 2816759.1, -3454036.3]);
        assert_eq!(f.initial.sigma_site_m, 50.0);
        assert_eq!(f.earth.angle_at_t0_rad, 1.25);
        assert_eq!(f.earth.pole, [0.0, 0.6, 0.8]);
        assert_eq!(
            f.earth.rate_rad_s,
            crate::filter::earth_spin::EARTH_RATE_RAD_S
        );
        let e = setup(&format!(
            "{base}    filter.initial.site_m: [1.0, 2.0, 3.0]\n    filter.earth.pole: [0.0, 0.0, 0.0]\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("filter.earth.pole"), "{e}");
        // Of date: computed at the start, so the three may not be given.
        let site = "    filter.initial.site_m: [1.0, 2.0, 3.0]\n";
        let s = setup(&format!(
            "{base}{site}    filter.earth.of_date: true\n    filter.earth.ut1_minus_utc_s: 0.03\n"
        ))
        .unwrap();
        let Method::Filter(f) = s.cfg.method else {
            panic!("{:?}", s.cfg.method);
        };
        assert_eq!(f.earth_of_date, Some(0.03));
        let e = setup(&format!(
            "{base}{site}    filter.earth.of_date: true\n    filter.earth.rotation_angle_rad: 1.25\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("filter.earth.of_date computes") && e.contains("rotation_angle_rad"),
            "{e}"
        );
    }

    #[test]
    fn filter_settings_are_read_and_the_initial_state_is_required() {
        let s = setup(&format!(
            "{FILTER_INIT}    filter.process_model: orbit\n    filter.central_body: moon\n    filter.initial.sigma_position_m: 5.0e4\n    filter.noise.acceleration_psd: 1.0e-9\n    filter.nis.divergence_after: 3\n"
        ))
        .unwrap();
        let Method::Filter(f) = s.cfg.method else {
            panic!("{:?}", s.cfg.method);
        };
        assert_eq!(f.process_model, crate::filter::ProcessModel::Orbit);
        assert_eq!(f.central_body, crate::filter::CentralBody::Moon);
        assert_eq!(f.initial.clock_s, 10.0);
        assert_eq!(f.initial.time_s, 12.5);
        assert_eq!(f.initial.position_m, [1.0e11, 2.0, 3.0]);
        assert_eq!(f.initial.velocity_mps, [3.0e4, 0.0, 1.0]);
        assert_eq!(f.initial.sigma_position_m, 5.0e4);
        assert_eq!(f.noise.acceleration_psd, 1.0e-9);
        assert_eq!(f.nis.divergence_after, 3);
        for missing in ["clock_s", "time_s", "position_m", "velocity_mps"] {
            let body: String = FILTER_INIT
                .lines()
                .filter(|l| !l.contains(missing))
                .map(|l| format!("{l}\n"))
                .collect();
            let e = setup(&body).unwrap_err().to_string();
            assert!(
                e.contains(&format!("filter.initial.{missing} is not given")),
                "{e}"
            );
        }
        for (extra, want) in [
            (
                "    filter.process_model: spline\n",
                "filter.process_model = \"spline\" is invalid: must be one of: kinematic, orbit, earth-site",
            ),
            (
                "    filter.central_body: mars\n",
                "must be one of: earth, moon",
            ),
            (
                "    filter.initial.sigma_position_m: 0.0\n",
                "filter.initial.sigma_position_m = 0.0 is invalid",
            ),
            (
                "    filter.nis.alpha: 0.9\n",
                "filter.nis.alpha = 0.9 is invalid",
            ),
            (
                "    filter.nis.readmit_after: 0\n",
                "filter.nis.readmit_after = 0 is invalid",
            ),
            (
                "    filter.step_s: 1000.0\n",
                "filter.step_s = 1000.0 is invalid",
            ),
            (
                "    solver.origin: first_reception\n",
                "filter needs absolute pulse numbers",
            ),
        ] {
            let e = setup(&format!("{FILTER_INIT}{extra}"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{extra}: {e}");
        }
        let e = setup(&FILTER_INIT.replace("[1.0e11, 2.0, 3.0]", "[1.0, 2.0]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("filter.initial.position_m") && e.contains("three numbers"),
            "{e}"
        );
    }

    #[test]
    fn the_filter_can_start_from_the_first_window_fix_but_never_silently_from_both() {
        let s = setup(
            "    solver.method: filter\n    filter.initial.from: window_fix\n    solver.window_s: 30.0\n    solver.degree: 1\n    filter.sigma_warn_m: 250.0\n",
        )
        .unwrap();
        let Method::Filter(f) = s.cfg.method else {
            panic!("{:?}", s.cfg.method);
        };
        assert_eq!(f.initial_from, crate::filter::InitialFrom::WindowFix);
        assert_eq!(f.window_start.width_s, 30.0);
        assert_eq!(f.window_start.degree, 1);
        assert_eq!(f.sigma_warn_m, 250.0);
        assert_eq!(f.initial.velocity_mps, [0.0; 3]);
        // The default is the parameters, which must then be given.
        let e = setup("    solver.method: filter\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("filter.initial.clock_s is not given") && e.contains("window_fix"),
            "{e}"
        );
        // An initial state given as well as window_fix is refused, naming it.
        let e = setup(&format!(
            "{FILTER_INIT}    filter.initial.from: window_fix\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("filter.initial.from is window_fix")
                && e.contains("filter.initial.clock_s is given too"),
            "{e}"
        );
        let e = setup("    solver.method: filter\n    filter.initial.from: guess\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("must be one of: parameters, window_fix"), "{e}");
        let e = setup(&format!("{FILTER_INIT}    filter.sigma_warn_m: 0.0\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("filter.sigma_warn_m"), "{e}");
    }

    #[test]
    fn bad_values_name_parameter_value_and_what_is_allowed() {
        for (body, want) in [
            ("    solver.method: simplex\n", "solver.method = \"simplex\" is invalid: must be one of: octet, octet-grid, window, filter"),
            ("    solver.window_s: -1.0\n", "solver.window_s = -1.0 is invalid: must be a finite number in [1e-3, 1e7]"),
            ("    solver.degree: 9\n", "solver.degree = 9 is invalid: must be an integer in 0 ..= 8"),
            ("    solver.alignment: middle\n", "must be one of: trailing, centred"),
            ("    solver.origin: here\n", "must be one of: auto, absolute, first_reception"),
            ("    solver.default_sigma_s: 0.0\n", "solver.default_sigma_s = 0.0 is invalid"),
            ("    solver.min_sources: 3\n", "solver.min_sources = 3 is invalid: must be an integer in 4 ..= 1000"),
            ("    frame_id: \"\"\n", "frame_id = \"\" is invalid: must be a non-empty name"),
            ("    solver.fix_interval_s: .nan\n", "solver.fix_interval_s = NaN is invalid"),
            ("    solver.metod: octet\n", "did you mean \"solver.method\""),
            ("    sources.period_s: [1.0]\n", "without sources.names"),
            ("    sources.names: [a, b, c, d]\n    sources.period_s: [1.0, 2.0]\n", "sources.period_s has 2 entries, but sources.names has 4"),
            ("    sources.names: [a, b, c, d]\n    sources.f0_hz: [\"1\", \"2\", \"x\", \"4\"]\n    sources.direction_frame: [icrs]\n", "sources.f0_hz[2] = \"x\" is invalid"),
            ("    sources.names: [a, b, c, d]\n    sources.period_s: [1, 2, 3, -4.0]\n", "sources.period_s[3] = -4.0 is invalid"),
            ("    sources.names: [a, b, c, d]\n    sources.period_s: [1, 2, 3, 4]\n", "sources.direction_frame is missing"),
            ("    sources.names: [a, b, c, d]\n    sources.period_s: [1, 2, 3, 4]\n    sources.direction_frame: [galactic]\n    sources.lon_deg: [0, 90, 180, 270]\n    sources.lat_deg: [0, 0, 0, 0]\n", "sources.direction_frame[0] = \"galactic\" is invalid: must be one of: ecliptic, equatorial, icrs"),
            ("    sources.names: [a, b, c, d]\n    sources.period_s: [1, 2, 3, 4]\n    sources.direction_frame: [equatorial]\n    sources.lon_deg: [0, 90, 180, 270]\n    sources.lat_deg: [0, 0, 0, 0]\n", "null frame"),
            ("    sources.par_files: [a.par]\n    sources.period_s: [1.0]\n", "cannot be combined with sources.par_files"),
        ] {
            let e = setup(body).unwrap_err().to_string();
            assert!(e.contains(want), "{body:?}\n got: {e}\nwant: {want}");
        }
    }

    #[test]
    fn f0_text_keeps_all_digits_and_icrs_directions_normalise() {
        let s = setup(
            "    sources:\n      names: [a, b, c, d]\n      f0_hz: [\"173.6879458121843067861936\", \"100\", \"200\", \"300\"]\n      f1_hz_per_s: [-1.0e-15, 0, 0, 0]\n      direction_frame: [icrs]\n      direction_icrs: [1.2, 0, 0, 0, 1, 0, 0, 0, 1, -0.6, -0.6, -0.6]\n",
        )
        .unwrap();
        let want = Dd::parse_decimal("173.6879458121843067861936").unwrap();
        assert_eq!(s.sources[0].spin.f0_hz, want);
        assert_eq!(s.sources[0].spin.f1_hz_per_s, -1e-15);
        assert_eq!(s.sources[0].nhat(), nalgebra::Vector3::new(1.0, 0.0, 0.0));
        assert!((s.sources[3].nhat().norm() - 1.0).abs() < 1e-15);
    }
}
