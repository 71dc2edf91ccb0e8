//! A beacon's world-line and clock as text in `SourceDef.pepoch_mjd`.
//!
//! Why there: a pulsar's `pepoch_mjd` is an MJD (or empty), and a new
//! field would change the `SourceDef` schema text, its RIHS01 hash and the
//! bytes of every pulsar bag. A beacon's `SourceDef` keeps `name`, `f0_hz`
//! (1/period) and `direction_icrs` (its nominal direction) as for a pulsar,
//! its `f0_hz_text` is `beacon` (not a number: a reader that does not know
//! beacons refuses the set rather than take a beacon for a pulsar), and its
//! `pepoch_mjd` reads
//!
//! `beacon/1 kepler body=moon a_m=… e=… i_rad=… raan_rad=… argp_rad=…
//! mean_anomaly_rad=… epoch_j2000_s=hi,lo period_s=… clock_epoch_s=hi,lo
//! offset_s=hi,lo rate=… delays=cislunar`
//!
//! (`earth-site ecef_m=x,y,z`, `inertial pos_m=hi,lo,hi,lo,hi,lo
//! vel_m_s=x,y,z` and `spk naif_id=N` instead of `kepler …`). Numbers are
//! Rust's shortest round-trip form and double-doubles are written as their
//! two parts, so a beacon survives write → read bit for bit. Coordinate
//! time 0 is `SourceSet.time_origin_mjd` (TDB), which a beacon set needs.

use std::sync::Arc;

use crate::beacon::{
    Beacon, BeaconClock, BeaconContext, CentralBody, OrbitElements, WorldLineSpec,
};
use crate::dd::Dd;
use crate::timescale::Tdb;

/// Prefix that marks a beacon descriptor (and its format version).
pub const BEACON_PREFIX: &str = "beacon/1 ";

/// A TDB instant as MJD text (`SourceSet.time_origin_mjd`): exact for
/// whole seconds (`60800`, `60800.5`), else to 1e-12 day.
pub fn tdb_mjd_text(t: Tdb) -> String {
    // Seconds since MJD 0 TDB: (s_J2000 + 51544.5 d).
    let s = t.seconds_since_j2000() + Dd::from_i64(51_544 * 86_400 + 43_200);
    let (whole, frac) = s.floor_split();
    let day = whole.div_euclid(86_400);
    let sec = whole.rem_euclid(86_400);
    if frac == 0.0 && sec == 0 {
        return day.to_string();
    }
    let f = (sec as f64 + frac) / 86_400.0;
    let digits = format!("{f:.12}");
    format!(
        "{day}{}",
        digits.trim_start_matches('0').trim_end_matches('0')
    )
}

/// Whether a `pepoch_mjd` holds a beacon.
pub fn is_beacon_text(pepoch_mjd: &str) -> bool {
    pepoch_mjd.starts_with(BEACON_PREFIX)
}

fn dd(x: Dd) -> String {
    format!("{:?},{:?}", x.hi, x.lo)
}

fn body_name(c: &CentralBody) -> Option<&'static str> {
    ["earth", "moon", "mars", "sun"]
        .into_iter()
        .find(|n| CentralBody::by_name(n).as_ref() == Some(c))
}

/// The descriptor of a beacon; `None` for a central body that has no name
/// (custom GM or radius), which the text cannot carry.
pub fn beacon_text(b: &Beacon) -> Option<String> {
    let wl = match &b.spec {
        WorldLineSpec::Kepler { central, elements } => {
            let e = elements;
            format!(
                "kepler body={} a_m={:?} e={:?} i_rad={:?} raan_rad={:?} argp_rad={:?} mean_anomaly_rad={:?} epoch_j2000_s={}",
                body_name(central)?,
                e.a_m,
                e.e,
                e.i_rad,
                e.raan_rad,
                e.argp_rad,
                e.mean_anomaly_rad,
                dd(e.epoch.seconds_since_j2000())
            )
        }
        WorldLineSpec::EarthSite { ecef_m } => {
            format!(
                "earth-site ecef_m={:?},{:?},{:?}",
                ecef_m[0], ecef_m[1], ecef_m[2]
            )
        }
        WorldLineSpec::Spk { naif_id } => format!("spk naif_id={naif_id}"),
        WorldLineSpec::Inertial { pos_m, vel_m_s } => format!(
            "inertial pos_m={},{},{} vel_m_s={:?},{:?},{:?}",
            dd(pos_m[0]),
            dd(pos_m[1]),
            dd(pos_m[2]),
            vel_m_s[0],
            vel_m_s[1],
            vel_m_s[2]
        ),
    };
    let c = &b.clock;
    let delays = if b.context.shapiro.is_empty() {
        "none"
    } else {
        "cislunar"
    };
    Some(format!(
        "{BEACON_PREFIX}{wl} period_s={:?} clock_epoch_s={} offset_s={} rate={:?} delays={delays}",
        c.period_s,
        dd(c.epoch_s),
        dd(c.offset_s),
        c.rate
    ))
}

/// The fields of a descriptor, by key.
struct Fields<'a>(Vec<(&'a str, &'a str)>);

impl<'a> Fields<'a> {
    fn get(&self, key: &str) -> Result<&'a str, String> {
        self.0
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| *v)
            .ok_or_else(|| format!("beacon descriptor has no {key}=…"))
    }

    fn nums(&self, key: &str, n: usize) -> Result<Vec<f64>, String> {
        let v = self.get(key)?;
        let xs: Vec<f64> = v
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                format!("beacon descriptor {key}={v:?} is not {n} comma-separated numbers")
            })?;
        if xs.len() != n {
            return Err(format!(
                "beacon descriptor {key}={v:?} has {} numbers, not {n}",
                xs.len()
            ));
        }
        Ok(xs)
    }

    fn num(&self, key: &str) -> Result<f64, String> {
        Ok(self.nums(key, 1)?[0])
    }

    fn dd(&self, key: &str) -> Result<Dd, String> {
        let v = self.nums(key, 2)?;
        Ok(Dd { hi: v[0], lo: v[1] })
    }
}

/// What a descriptor says, before binding to a context.
pub struct BeaconText {
    /// The world-line.
    pub spec: WorldLineSpec,
    /// The clock.
    pub clock: BeaconClock,
    /// Whether the signal carries the Sun's, the Earth's and the Moon's
    /// delays (`delays=cislunar`) or none.
    pub cislunar: bool,
}

/// Parses a descriptor (the text after [`BEACON_PREFIX`] included).
pub fn parse_beacon_text(text: &str) -> Result<BeaconText, String> {
    let rest = text
        .strip_prefix(BEACON_PREFIX)
        .ok_or_else(|| format!("{text:?} does not start with {BEACON_PREFIX:?}"))?;
    let mut words = rest.split_whitespace();
    let kind = words.next().unwrap_or_default();
    let mut fields = Vec::new();
    for w in words {
        let (k, v) = w
            .split_once('=')
            .ok_or_else(|| format!("beacon descriptor word {w:?} is not key=value"))?;
        fields.push((k, v));
    }
    let f = Fields(fields);
    let spec = match kind {
        "kepler" => {
            let body = f.get("body")?;
            let central = CentralBody::by_name(body).ok_or_else(|| {
                format!("beacon descriptor body={body:?} is not earth, moon, mars or sun")
            })?;
            WorldLineSpec::Kepler {
                central,
                elements: OrbitElements {
                    a_m: f.num("a_m")?,
                    e: f.num("e")?,
                    i_rad: f.num("i_rad")?,
                    raan_rad: f.num("raan_rad")?,
                    argp_rad: f.num("argp_rad")?,
                    mean_anomaly_rad: f.num("mean_anomaly_rad")?,
                    epoch: Tdb::from_seconds_since_j2000(f.dd("epoch_j2000_s")?),
                },
            }
        }
        "earth-site" => {
            let x = f.nums("ecef_m", 3)?;
            WorldLineSpec::EarthSite {
                ecef_m: [x[0], x[1], x[2]],
            }
        }
        "spk" => {
            let id = f.get("naif_id")?;
            WorldLineSpec::Spk {
                naif_id: id
                    .parse()
                    .map_err(|_| format!("beacon descriptor naif_id={id:?} is not an integer"))?,
            }
        }
        "inertial" => {
            let p = f.nums("pos_m", 6)?;
            let v = f.nums("vel_m_s", 3)?;
            WorldLineSpec::Inertial {
                pos_m: [
                    Dd { hi: p[0], lo: p[1] },
                    Dd { hi: p[2], lo: p[3] },
                    Dd { hi: p[4], lo: p[5] },
                ],
                vel_m_s: [v[0], v[1], v[2]],
            }
        }
        other => {
            return Err(format!(
                "beacon descriptor world-line {other:?} is not kepler, earth-site, spk or inertial"
            ))
        }
    };
    let clock = BeaconClock {
        period_s: f.num("period_s")?,
        epoch_s: f.dd("clock_epoch_s")?,
        offset_s: f.dd("offset_s")?,
        rate: f.num("rate")?,
    };
    let cislunar = match f.get("delays")? {
        "cislunar" => true,
        "none" => false,
        d => {
            return Err(format!(
                "beacon descriptor delays={d:?} is not cislunar or none"
            ))
        }
    };
    Ok(BeaconText {
        spec,
        clock,
        cislunar,
    })
}

/// The beacon `name` of a descriptor, bound to `context` (or, when the
/// descriptor says `delays=none`, to the same ephemeris and origin without
/// delays) and checked over `[t_from, t_to]` s. SPK world-lines need their
/// kernel, which a `SourceSet` does not carry: give them through
/// `sources.*` parameters instead.
pub fn beacon_from_text(
    name: &str,
    text: &str,
    context: &Arc<BeaconContext>,
    t_from: f64,
    t_to: f64,
) -> Result<Beacon, String> {
    let t = parse_beacon_text(text)?;
    let ctx = if t.cislunar {
        context.clone()
    } else {
        Arc::new(BeaconContext::flat(
            context.ephemeris.clone(),
            context.time_origin,
        ))
    };
    if matches!(t.spec, WorldLineSpec::Spk { .. }) {
        return Err("an SPK world-line needs its kernel, which a SourceSet does not carry; give the beacon through sources.* parameters (solve --params) instead".into());
    }
    Beacon::new(name, t.spec, t.clock, ctx, &[], t_from, t_to).map_err(|e| e.to_string())
}
