//! Reading the beacon text of old bags: before `SourceDef` had a `kind`
//! and a `BeaconDef` (`msg/msg/BeaconDef.msg`), a beacon travelled in the
//! v1 `SourceDef` ([`super::legacy`]) with `f0_hz_text` = `beacon` and its
//! world-line and clock as text in `pepoch_mjd`:
//!
//! `beacon/1 kepler body=moon a_m=… e=… i_rad=… raan_rad=… argp_rad=…
//! mean_anomaly_rad=… epoch_j2000_s=hi,lo period_s=… clock_epoch_s=hi,lo
//! offset_s=hi,lo rate=… delays=cislunar`
//!
//! (`earth-site ecef_m=x,y,z`, `inertial pos_m=hi,lo,hi,lo,hi,lo
//! vel_m_s=x,y,z` and `spk naif_id=N` instead of `kepler …`), numbers in
//! Rust's shortest round-trip form, double-doubles as their two parts.
//! pulsar-nav no longer writes it; this module parses it (bit for bit) so
//! that bags recorded with the old schema still read.

use super::beacon_def::BeaconParts;
use crate::beacon::{BeaconClock, CentralBody, OrbitElements, WorldLineSpec};
use crate::dd::Dd;
use crate::timescale::Tdb;

/// Prefix that marks a beacon descriptor (and its format version).
pub const BEACON_PREFIX: &str = "beacon/1 ";

/// Whether a `pepoch_mjd` holds a beacon.
pub fn is_beacon_text(pepoch_mjd: &str) -> bool {
    pepoch_mjd.starts_with(BEACON_PREFIX)
}

#[cfg(test)]
fn dd(x: Dd) -> String {
    format!("{:?},{:?}", x.hi, x.lo)
}

#[cfg(test)]
fn body_name(c: &CentralBody) -> Option<&'static str> {
    ["earth", "moon", "mars", "sun"]
        .into_iter()
        .find(|n| CentralBody::by_name(n).as_ref() == Some(c))
}

/// The descriptor the old writer gave a beacon (tests only: to show that
/// the reader takes it back bit for bit); `None` for a central body that
/// has no name (custom GM or radius), which the text cannot carry.
#[cfg(test)]
pub(crate) fn legacy_beacon_text(b: &BeaconParts) -> Option<String> {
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
    let delays = if b.cislunar { "cislunar" } else { "none" };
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

/// Parses a descriptor (the text after [`BEACON_PREFIX`] included).
pub fn parse_beacon_text(text: &str) -> Result<BeaconParts, String> {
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
    Ok(BeaconParts {
        spec,
        clock,
        cislunar,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_old_text_reads_back_bit_for_bit_for_every_world_line_kind() {
        let dd = |hi: f64, lo: f64| Dd { hi, lo };
        let clock = BeaconClock {
            period_s: 1e-3,
            epoch_s: dd(12.5, 1.0e-16),
            offset_s: dd(-1.0e11, -7.450_580_596_923_828e-9),
            rate: 3e-12,
        };
        let specs = [
            WorldLineSpec::Kepler {
                central: CentralBody::MOON,
                elements: OrbitElements {
                    a_m: 6_142_400.000_000_001,
                    e: 0.6,
                    i_rad: 1.0088,
                    raan_rad: -0.0,
                    argp_rad: std::f64::consts::FRAC_PI_2,
                    mean_anomaly_rad: 5e-324,
                    epoch: Tdb::from_seconds_since_j2000(dd(799_675_200.25, 1.0e-12)),
                },
            },
            WorldLineSpec::EarthSite {
                ecef_m: [-4_554_231.533, 2_816_759.1, -3_454_036.302],
            },
            WorldLineSpec::Inertial {
                pos_m: [dd(1.0e20, 1234.5), dd(-3.0e19, -0.001), dd(0.0, 0.0)],
                vel_m_s: [1.0e-300, -29_780.5, 0.0],
            },
            WorldLineSpec::Spk { naif_id: -85 },
        ];
        for (k, spec) in specs.into_iter().enumerate() {
            let p = BeaconParts {
                spec,
                clock,
                cislunar: k % 2 == 0,
            };
            let text = legacy_beacon_text(&p).unwrap();
            assert!(is_beacon_text(&text), "{text}");
            let back = parse_beacon_text(&text).unwrap();
            assert_eq!(back, p, "{text}");
            // The new message takes the same parts, bit for bit.
            let def = super::super::beacon_def::beacon_def(&back);
            assert_eq!(super::super::beacon_def::beacon_parts(&def).unwrap(), p);
        }
        assert!(parse_beacon_text("beacon/1 kepler body=pluto").is_err());
        assert!(parse_beacon_text("beacon/1 warp")
            .unwrap_err()
            .contains("warp"));
    }
}
