//! A beacon's `BeaconDef`: its world-line, clock and delay model as typed
//! message fields, and back, bit for bit (double-doubles travel as
//! `DoubleDouble`, every other number as the float64 or integer it is).

use std::sync::Arc;

use super::{BeaconDef, DoubleDouble};
use crate::beacon::{
    Beacon, BeaconClock, BeaconContext, CentralBody, OrbitElements, WorldLineSpec,
};
use crate::dd::Dd;
use crate::ephemeris::Body;
use crate::timescale::Tdb;

/// What a `BeaconDef` says, before binding to a context.
#[derive(Clone, Debug, PartialEq)]
pub struct BeaconParts {
    /// The world-line.
    pub spec: WorldLineSpec,
    /// The clock.
    pub clock: BeaconClock,
    /// Whether the signal carries the Sun's, the Earth's and the Moon's
    /// delays (`DELAYS_CISLUNAR`) or none.
    pub cislunar: bool,
}

impl BeaconParts {
    /// The parts of a bound beacon (any delay bodies count as cislunar:
    /// the only non-empty set a beacon context is built with).
    pub fn of(b: &Beacon) -> BeaconParts {
        BeaconParts {
            spec: b.spec.clone(),
            clock: b.clock,
            cislunar: !b.context.shapiro.is_empty(),
        }
    }
}

/// NAIF id of an ephemeris body (the segment the ephemeris reads it from).
pub fn naif_id(b: Body) -> i32 {
    match b {
        Body::Sun => 10,
        Body::Mercury => 1,
        Body::Venus => 2,
        Body::Earth => 399,
        Body::Moon => 301,
        Body::Mars => 4,
        Body::Jupiter => 5,
        Body::Saturn => 6,
        Body::Uranus => 7,
        Body::Neptune => 8,
    }
}

/// The ephemeris body of a NAIF id ([`naif_id`] inverted).
pub fn body_of_naif_id(id: i32) -> Option<Body> {
    Body::ALL.into_iter().find(|&b| naif_id(b) == id)
}

/// The `BeaconDef` of a beacon's parts.
pub fn beacon_def(p: &BeaconParts) -> BeaconDef {
    let c = &p.clock;
    let mut d = BeaconDef {
        period_s: c.period_s,
        clock_epoch_s: c.epoch_s.into(),
        clock_offset_s: c.offset_s.into(),
        clock_rate: c.rate,
        delays: if p.cislunar {
            BeaconDef::DELAYS_CISLUNAR
        } else {
            BeaconDef::DELAYS_NONE
        },
        ..BeaconDef::default()
    };
    match &p.spec {
        WorldLineSpec::Kepler { central, elements } => {
            d.worldline = BeaconDef::WORLDLINE_KEPLER;
            d.central_naif_id = naif_id(central.body);
            d.central_gm_m3_s2 = central.gm;
            d.central_j2 = central.j2;
            d.central_radius_m = central.radius_m;
            d.a_m = elements.a_m;
            d.e = elements.e;
            d.i_rad = elements.i_rad;
            d.raan_rad = elements.raan_rad;
            d.argp_rad = elements.argp_rad;
            d.mean_anomaly_rad = elements.mean_anomaly_rad;
            d.elements_epoch_tdb_s = elements.epoch.seconds_since_j2000().into();
        }
        WorldLineSpec::EarthSite { ecef_m } => {
            d.worldline = BeaconDef::WORLDLINE_EARTH_SITE;
            d.site_ecef_m = *ecef_m;
        }
        WorldLineSpec::Inertial { pos_m, vel_m_s } => {
            d.worldline = BeaconDef::WORLDLINE_INERTIAL;
            d.position_m = pos_m.map(DoubleDouble::from);
            d.velocity_m_s = *vel_m_s;
        }
        WorldLineSpec::Spk { naif_id } => {
            d.worldline = BeaconDef::WORLDLINE_SPK;
            d.spk_naif_id = *naif_id;
        }
    }
    d
}

/// The parts a `BeaconDef` describes; an error (saying which field is
/// wrong) for an unknown world-line or delay kind, or a central body the
/// ephemeris does not have. The numbers are checked when the beacon is
/// bound ([`beacon_from_def`]).
pub fn beacon_parts(d: &BeaconDef) -> Result<BeaconParts, String> {
    let spec = match d.worldline {
        BeaconDef::WORLDLINE_KEPLER => {
            let body = body_of_naif_id(d.central_naif_id).ok_or_else(|| {
                format!(
                    "BeaconDef.central_naif_id {} is not a body of the ephemeris (399 Earth, 301 Moon, 4 Mars, 10 Sun, 1, 2, 5-8 the other planets' barycentres)",
                    d.central_naif_id
                )
            })?;
            WorldLineSpec::Kepler {
                central: CentralBody {
                    body,
                    gm: d.central_gm_m3_s2,
                    j2: d.central_j2,
                    radius_m: d.central_radius_m,
                },
                elements: OrbitElements {
                    a_m: d.a_m,
                    e: d.e,
                    i_rad: d.i_rad,
                    raan_rad: d.raan_rad,
                    argp_rad: d.argp_rad,
                    mean_anomaly_rad: d.mean_anomaly_rad,
                    epoch: Tdb::from_seconds_since_j2000(d.elements_epoch_tdb_s.into()),
                },
            }
        }
        BeaconDef::WORLDLINE_EARTH_SITE => WorldLineSpec::EarthSite {
            ecef_m: d.site_ecef_m,
        },
        BeaconDef::WORLDLINE_INERTIAL => WorldLineSpec::Inertial {
            pos_m: d.position_m.map(Dd::from),
            vel_m_s: d.velocity_m_s,
        },
        BeaconDef::WORLDLINE_SPK => WorldLineSpec::Spk {
            naif_id: d.spk_naif_id,
        },
        other => {
            return Err(format!(
                "BeaconDef.worldline {other} is not WORLDLINE_KEPLER (0), WORLDLINE_EARTH_SITE (1), WORLDLINE_INERTIAL (2) or WORLDLINE_SPK (3)"
            ))
        }
    };
    let cislunar = match d.delays {
        BeaconDef::DELAYS_NONE => false,
        BeaconDef::DELAYS_CISLUNAR => true,
        other => {
            return Err(format!(
                "BeaconDef.delays {other} is not DELAYS_NONE (0) or DELAYS_CISLUNAR (1)"
            ))
        }
    };
    Ok(BeaconParts {
        spec,
        clock: BeaconClock {
            period_s: d.period_s,
            epoch_s: d.clock_epoch_s.into(),
            offset_s: d.clock_offset_s.into(),
            rate: d.clock_rate,
        },
        cislunar,
    })
}

/// The beacon `name` of `parts`, bound to `context` (or, without delays,
/// to the same ephemeris and origin in flat spacetime) and checked over
/// `[t_from, t_to]` s. SPK world-lines need their kernel, which a
/// `SourceSet` does not carry: give them through `sources.*` parameters.
pub fn beacon_from_parts(
    name: &str,
    parts: BeaconParts,
    context: &Arc<BeaconContext>,
    t_from: f64,
    t_to: f64,
) -> Result<Beacon, String> {
    let ctx = if parts.cislunar {
        context.clone()
    } else {
        Arc::new(BeaconContext::flat(
            context.ephemeris.clone(),
            context.time_origin,
        ))
    };
    if matches!(parts.spec, WorldLineSpec::Spk { .. }) {
        return Err("an SPK world-line needs its kernel, which a SourceSet does not carry; give the beacon through sources.* parameters (solve --params) instead".into());
    }
    Beacon::new(name, parts.spec, parts.clock, ctx, &[], t_from, t_to).map_err(|e| e.to_string())
}

/// [`beacon_from_parts`] of a `BeaconDef`.
pub fn beacon_from_def(
    name: &str,
    d: &BeaconDef,
    context: &Arc<BeaconContext>,
    t_from: f64,
    t_to: f64,
) -> Result<Beacon, String> {
    beacon_from_parts(name, beacon_parts(d)?, context, t_from, t_to)
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{from_cdr, to_cdr, SourceDef};

    /// Awkward values: double-doubles with a non-zero tail, signed zeros,
    /// subnormal and extreme floats, so that any rounding on the way shows.
    fn every_kind() -> Vec<BeaconParts> {
        let dd = |hi: f64, lo: f64| Dd { hi, lo };
        let clock = BeaconClock {
            period_s: 1.0 / 3.0e3,
            epoch_s: dd(86_400.123_456_789, 3.1e-13),
            offset_s: dd(-1.0e11, -7.450_580_596_923_828e-9),
            rate: -2.5e-11,
        };
        let kepler = WorldLineSpec::Kepler {
            central: CentralBody::MOON,
            elements: OrbitElements {
                a_m: 6_142_400.000_000_001,
                e: 0.600_000_000_000_000_1,
                i_rad: 1.008_800_000_000_000_3,
                raan_rad: -0.0,
                argp_rad: std::f64::consts::FRAC_PI_2,
                mean_anomaly_rad: 5e-324,
                epoch: Tdb::from_seconds_since_j2000(dd(799_675_200.25, 1.0e-12)),
            },
        };
        let custom = WorldLineSpec::Kepler {
            central: CentralBody {
                gm: 3.986e14 + 0.5,
                ..CentralBody::EARTH
            },
            elements: OrbitElements {
                a_m: 2.656e7,
                e: 0.01,
                i_rad: 0.96,
                raan_rad: 1.0,
                argp_rad: 2.0,
                mean_anomaly_rad: 3.0,
                epoch: Tdb::from_seconds_since_j2000(dd(-1.0, 0.0)),
            },
        };
        let site = WorldLineSpec::EarthSite {
            // The float just below 2 816 759.11 m.
            ecef_m: [
                -4_554_231.533,
                f64::from_bits(2_816_759.11_f64.to_bits() - 1),
                -3_454_036.302,
            ],
        };
        let inertial = WorldLineSpec::Inertial {
            pos_m: [dd(1.0e20, 1234.5), dd(-3.0e19, -0.001), dd(0.0, 0.0)],
            vel_m_s: [1.0e-300, -29_780.5, f64::MAX],
        };
        let spk = WorldLineSpec::Spk { naif_id: -85 };
        [kepler, custom, site, inertial, spk]
            .into_iter()
            .enumerate()
            .map(|(k, spec)| BeaconParts {
                spec,
                clock,
                cislunar: k % 2 == 0,
            })
            .collect()
    }

    #[test]
    fn every_world_line_kind_survives_write_and_read_bit_for_bit() {
        let kinds = every_kind();
        let mut seen = Vec::new();
        for p in &kinds {
            let def = beacon_def(p);
            seen.push(def.worldline);
            // Through CDR inside a SourceDef, as a bag carries it.
            let sd = SourceDef {
                name: "B".into(),
                kind: SourceDef::KIND_BEACON,
                beacon: vec![def.clone()],
                ..SourceDef::default()
            };
            let back: SourceDef = from_cdr(&to_cdr(&sd).unwrap()).unwrap();
            assert_eq!(back, sd);
            let got = beacon_parts(&back.beacon[0]).unwrap();
            assert_eq!(&got, p);
            // Bit for bit, not merely ==: -0.0 and the double-double tails.
            let bits = |d: &BeaconDef| {
                let mut v: Vec<u64> = vec![
                    d.a_m.to_bits(),
                    d.raan_rad.to_bits(),
                    d.mean_anomaly_rad.to_bits(),
                    d.elements_epoch_tdb_s.lo.to_bits(),
                    d.clock_epoch_s.lo.to_bits(),
                    d.clock_offset_s.lo.to_bits(),
                    d.velocity_m_s[0].to_bits(),
                ];
                v.extend(d.position_m.iter().map(|x| x.lo.to_bits()));
                v
            };
            assert_eq!(bits(&beacon_def(&got)), bits(&def));
        }
        assert_eq!(
            seen,
            [
                BeaconDef::WORLDLINE_KEPLER,
                BeaconDef::WORLDLINE_KEPLER,
                BeaconDef::WORLDLINE_EARTH_SITE,
                BeaconDef::WORLDLINE_INERTIAL,
                BeaconDef::WORLDLINE_SPK
            ]
        );
        // The Kepler epoch's tail and the custom GM are really on the wire.
        let d = beacon_def(&kinds[0]);
        assert_eq!(d.central_naif_id, 301);
        assert_eq!(d.elements_epoch_tdb_s.lo, 1.0e-12);
        assert_eq!(beacon_def(&kinds[1]).central_gm_m3_s2, 3.986e14 + 0.5);
        assert_eq!(beacon_def(&kinds[2]).delays, BeaconDef::DELAYS_CISLUNAR);
        assert_eq!(beacon_def(&kinds[3]).delays, BeaconDef::DELAYS_NONE);
    }

    #[test]
    fn bad_kinds_and_bodies_are_refused_by_field() {
        let good = beacon_def(&every_kind()[0]);
        let e = beacon_parts(&BeaconDef {
            worldline: 9,
            ..good.clone()
        })
        .unwrap_err();
        assert!(e.contains("BeaconDef.worldline 9"), "{e}");
        let e = beacon_parts(&BeaconDef {
            delays: 2,
            ..good.clone()
        })
        .unwrap_err();
        assert!(e.contains("BeaconDef.delays 2"), "{e}");
        let e = beacon_parts(&BeaconDef {
            central_naif_id: 999,
            ..good.clone()
        })
        .unwrap_err();
        assert!(e.contains("central_naif_id 999"), "{e}");
        for b in Body::ALL {
            assert_eq!(body_of_naif_id(naif_id(b)), Some(b));
        }
    }
}
