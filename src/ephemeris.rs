//! Solar-system ephemeris: positions of the Sun, the planets and the Moon
//! relative to the solar-system barycentre (SSB), from NAIF SPK kernels read
//! by ANISE.
//!
//! Pure core: kernels come in as bytes ([`Ephemeris::from_spk_bytes`]). The
//! embedded default ([`Ephemeris::embedded`]) is JPL's DE421 for 2024–2034
//! (`data/ephemeris/de421_2024_2034.bsp`, built into the binary), the
//! ephemeris that made the PINT data in `data/pint`, so the tests, `demo`
//! and a fresh install need no download. [`Ephemeris::load_files`] is the
//! one I/O exception: a thin reader of kernel files for the adapters
//! (`--ephemeris FILE`, `ephemeris.files`).
//!
//! Positions are SSB-centred, ICRS (J2000) axes, metres, at a [`Tdb`]
//! instant (the SPK time argument, NAIF's "ET", is TDB). The coordinates are
//! TDB-compatible, like the ephemeris itself.

use std::fmt;
use std::path::PathBuf;

use anise::almanac::Almanac;
use anise::constants::frames::{
    EARTH_J2000, JUPITER_BARYCENTER_J2000, MARS_BARYCENTER_J2000, MERCURY_J2000, MOON_J2000,
    NEPTUNE_BARYCENTER_J2000, SATURN_BARYCENTER_J2000, SSB_J2000, SUN_J2000,
    URANUS_BARYCENTER_J2000, VENUS_J2000,
};
use anise::frames::Frame;
use anise::naif::SPK;
use hifitime::Epoch;
use nalgebra::Vector3;
use thiserror::Error;

use crate::dd::Dd;
use crate::timescale::Tdb;

/// The embedded kernel: DE421, 2024-01-01 .. 2034-01-01 TDB.
static DE421_2024_2034: &[u8] = include_bytes!("../data/ephemeris/de421_2024_2034.bsp");

/// A body the ephemeris can place. Mercury and Venus have no moons, so their
/// system barycentres (NAIF 1, 2) are the planets; Mars .. Neptune are their
/// system barycentres (4 .. 8), which is what a light-delay model wants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Body {
    /// The Sun (NAIF 10).
    Sun,
    /// Mercury (barycentre, NAIF 1).
    Mercury,
    /// Venus (barycentre, NAIF 2).
    Venus,
    /// The Earth itself (NAIF 399, through the Earth–Moon barycentre 3).
    Earth,
    /// The Moon (NAIF 301, through 3).
    Moon,
    /// Mars system barycentre (NAIF 4).
    Mars,
    /// Jupiter system barycentre (NAIF 5).
    Jupiter,
    /// Saturn system barycentre (NAIF 6).
    Saturn,
    /// Uranus system barycentre (NAIF 7).
    Uranus,
    /// Neptune system barycentre (NAIF 8).
    Neptune,
}

impl Body {
    /// Every body, Sun first.
    pub const ALL: [Body; 10] = [
        Body::Sun,
        Body::Mercury,
        Body::Venus,
        Body::Earth,
        Body::Moon,
        Body::Mars,
        Body::Jupiter,
        Body::Saturn,
        Body::Uranus,
        Body::Neptune,
    ];

    fn frame(self) -> Frame {
        match self {
            Body::Sun => SUN_J2000,
            Body::Mercury => MERCURY_J2000,
            Body::Venus => VENUS_J2000,
            Body::Earth => EARTH_J2000,
            Body::Moon => MOON_J2000,
            Body::Mars => MARS_BARYCENTER_J2000,
            Body::Jupiter => JUPITER_BARYCENTER_J2000,
            Body::Saturn => SATURN_BARYCENTER_J2000,
            Body::Uranus => URANUS_BARYCENTER_J2000,
            Body::Neptune => NEPTUNE_BARYCENTER_J2000,
        }
    }

    /// The NAIF ids of the SPK segments on the way from the body to the SSB.
    fn chain(self) -> &'static [i32] {
        match self {
            Body::Sun => &[10],
            Body::Mercury => &[1],
            Body::Venus => &[2],
            Body::Earth => &[399, 3],
            Body::Moon => &[301, 3],
            Body::Mars => &[4],
            Body::Jupiter => &[5],
            Body::Saturn => &[6],
            Body::Uranus => &[7],
            Body::Neptune => &[8],
        }
    }
}

impl fmt::Display for Body {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// A closed TDB interval covered by the loaded kernels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TdbSpan {
    /// First instant.
    pub start: Tdb,
    /// Last instant.
    pub end: Tdb,
}

impl TdbSpan {
    /// Whether `t` lies inside.
    pub fn contains(&self, t: Tdb) -> bool {
        t >= self.start && t <= self.end
    }

    fn intersect(self, o: TdbSpan) -> TdbSpan {
        TdbSpan {
            start: if o.start > self.start {
                o.start
            } else {
                self.start
            },
            end: if o.end < self.end { o.end } else { self.end },
        }
    }
}

impl fmt::Display for TdbSpan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} .. {}", self.start, self.end)
    }
}

/// Why the ephemeris could not be loaded or could not answer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EphemerisError {
    /// No kernel was given.
    #[error("no ephemeris kernel was given; give at least one SPK file (--ephemeris FILE / ephemeris.files) or use the embedded DE421")]
    NoKernel,
    /// A kernel is not a readable SPK file.
    #[error("ephemeris kernel {kernel} is not a readable SPK (DAF/SPK) file: {why}; give a NAIF SPK kernel such as de440.bsp")]
    Unreadable {
        /// The kernel's label (its path, or `kernel #k`).
        kernel: String,
        /// What ANISE said.
        why: String,
    },
    /// The kernels do not contain a body the delay model needs.
    #[error("the loaded ephemeris kernels have no data for the {body} (NAIF id {naif_id}); load a planetary kernel that does (--ephemeris FILE / ephemeris.files, e.g. de440.bsp)")]
    MissingBody {
        /// The body.
        body: Body,
        /// The NAIF id of the missing segment.
        naif_id: i32,
    },
    /// The instant lies outside the kernels' span for that body.
    #[error("the ephemeris covers {span} for the {body}, but {tdb} was asked; load a kernel that covers it (--ephemeris FILE / ephemeris.files, e.g. NAIF's de440.bsp)")]
    OutOfSpan {
        /// The body.
        body: Body,
        /// The instant asked for.
        tdb: Tdb,
        /// The span the kernels cover for that body.
        span: TdbSpan,
    },
    /// ANISE could not compute a position inside the span.
    #[error("the ephemeris could not place the {body} at {tdb}: {why}")]
    Query {
        /// The body.
        body: Body,
        /// The instant.
        tdb: Tdb,
        /// What ANISE said.
        why: String,
    },
    /// A kernel file could not be read (adapter loader only).
    #[error("cannot read ephemeris file {path}: {why}; check the path given to --ephemeris / ephemeris.files")]
    File {
        /// The path.
        path: String,
        /// The OS error.
        why: String,
    },
}

/// Loaded SPK kernels and the span each body is covered for.
#[derive(Clone)]
pub struct Ephemeris {
    almanac: Almanac,
    spans: Vec<(Body, Result<TdbSpan, EphemerisError>)>,
    labels: Vec<String>,
}

impl fmt::Debug for Ephemeris {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Ephemeris")
            .field("kernels", &self.labels)
            .field("span", &self.span())
            .finish()
    }
}

fn epoch_to_tdb(e: Epoch) -> Tdb {
    let ns = e.to_et_duration().total_nanoseconds();
    Tdb::from_seconds_since_j2000(Dd::from_i128(ns) / Dd::from_f64(1e9))
}

impl Ephemeris {
    /// The built-in DE421 (2024-01-01 .. 2034-01-01 TDB).
    pub fn embedded() -> Ephemeris {
        Ephemeris::from_labelled(vec![(
            "embedded de421_2024_2034.bsp".to_string(),
            DE421_2024_2034.to_vec(),
        )])
        .expect("the embedded DE421 kernel is a valid SPK with the Sun and the Earth")
    }

    /// Kernels from their bytes. Later kernels take precedence where they
    /// overlap (ANISE's rule). The Sun and the Earth must be present.
    pub fn from_spk_bytes(kernels: Vec<Vec<u8>>) -> Result<Ephemeris, EphemerisError> {
        Ephemeris::from_labelled(
            kernels
                .into_iter()
                .enumerate()
                .map(|(k, b)| (format!("kernel #{}", k + 1), b))
                .collect(),
        )
    }

    /// Reads kernel files and loads them (the adapters' entry point; the
    /// only file I/O of the ephemeris).
    pub fn load_files(paths: &[PathBuf]) -> Result<Ephemeris, EphemerisError> {
        let mut kernels = Vec::with_capacity(paths.len());
        for p in paths {
            let bytes = std::fs::read(p).map_err(|e| EphemerisError::File {
                path: p.display().to_string(),
                why: e.to_string(),
            })?;
            kernels.push((p.display().to_string(), bytes));
        }
        Ephemeris::from_labelled(kernels)
    }

    fn from_labelled(kernels: Vec<(String, Vec<u8>)>) -> Result<Ephemeris, EphemerisError> {
        if kernels.is_empty() {
            return Err(EphemerisError::NoKernel);
        }
        let mut almanac = Almanac::default();
        let mut labels = Vec::with_capacity(kernels.len());
        for (label, bytes) in kernels {
            let unreadable = |why: String| EphemerisError::Unreadable {
                kernel: label.clone(),
                why,
            };
            if bytes.len() < 1024 || &bytes[..7] != b"DAF/SPK" {
                return Err(unreadable(format!(
                    "it does not start with a DAF/SPK file record ({} bytes)",
                    bytes.len()
                )));
            }
            let spk = SPK::parse(&bytes[..]).map_err(|e| unreadable(e.to_string()))?;
            // A unique alias, so that a second kernel never replaces the first.
            almanac = almanac.with_spk_as(spk, Some(format!("{}: {label}", labels.len())));
            labels.push(label);
        }
        let spans = Body::ALL
            .iter()
            .map(|&b| (b, Self::body_span_in(&almanac, b)))
            .collect();
        let me = Ephemeris {
            almanac,
            spans,
            labels,
        };
        me.body_span(Body::Sun)?;
        me.body_span(Body::Earth)?;
        Ok(me)
    }

    fn body_span_in(almanac: &Almanac, body: Body) -> Result<TdbSpan, EphemerisError> {
        let mut span: Option<TdbSpan> = None;
        for &id in body.chain() {
            let (s, e) = almanac
                .spk_domain(id)
                .map_err(|_| EphemerisError::MissingBody { body, naif_id: id })?;
            let this = TdbSpan {
                start: epoch_to_tdb(s),
                end: epoch_to_tdb(e),
            };
            span = Some(span.map_or(this, |sp| sp.intersect(this)));
        }
        Ok(span.expect("every body has a non-empty chain"))
    }

    /// The labels of the loaded kernels (paths, `kernel #k` or `embedded ...`).
    pub fn kernels(&self) -> &[String] {
        &self.labels
    }

    /// The span over which a body is covered.
    pub fn body_span(&self, body: Body) -> Result<TdbSpan, EphemerisError> {
        self.spans
            .iter()
            .find(|(b, _)| *b == body)
            .map(|(_, s)| s.clone())
            .expect("every body has an entry")
    }

    /// The span of the loaded data: where both the Sun and the Earth (every
    /// delay model needs them) are covered.
    pub fn span(&self) -> TdbSpan {
        let sun = self.body_span(Body::Sun).expect("checked at load");
        let earth = self.body_span(Body::Earth).expect("checked at load");
        sun.intersect(earth)
    }

    /// Position of `body` relative to the SSB at `tdb`: ICRS axes, metres.
    pub fn position_m(&self, body: Body, tdb: Tdb) -> Result<Vector3<f64>, EphemerisError> {
        let span = self.body_span(body)?;
        if !span.contains(tdb) {
            return Err(EphemerisError::OutOfSpan { body, tdb, span });
        }
        let st = self
            .almanac
            .translate_geometric(body.frame(), SSB_J2000, tdb.to_et_epoch())
            .map_err(|e| EphemerisError::Query {
                body,
                tdb,
                why: e.to_string(),
            })?;
        let r = st.radius_km;
        Ok(Vector3::new(r[0], r[1], r[2]) * 1e3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_2025() -> Tdb {
        // 2025-01-01T00:00:00 TDB = MJD 60676.
        Tdb::from_mjd(60676, Dd::ZERO)
    }

    #[test]
    fn readme_check_vectors_at_2025() {
        let eph = Ephemeris::embedded();
        let sun = eph.position_m(Body::Sun, at_2025()).unwrap() / 1e3;
        let earth = eph.position_m(Body::Earth, at_2025()).unwrap() / 1e3;
        let want_sun = Vector3::new(-857180.855, -684625.809, -267564.509);
        let want_earth = Vector3::new(-27587843.096, 132040055.194, 57267296.021);
        // The README gives them to 1e-3 km (rounded): agree to that.
        assert!((sun - want_sun).amax() <= 1e-3, "Sun {sun} km");
        assert!((earth - want_earth).amax() <= 1e-3, "Earth {earth} km");
    }

    #[test]
    fn every_body_is_placed_at_a_plausible_distance() {
        let eph = Ephemeris::embedded();
        let au = 1.495_978_707e11;
        // (body, min, max) distance from the SSB, AU.
        let table = [
            (Body::Sun, 0.0, 0.02),
            (Body::Mercury, 0.3, 0.48),
            (Body::Venus, 0.71, 0.74),
            (Body::Earth, 0.97, 1.02),
            (Body::Moon, 0.97, 1.03),
            (Body::Mars, 1.37, 1.67),
            (Body::Jupiter, 4.9, 5.5),
            (Body::Saturn, 9.0, 10.1),
            (Body::Uranus, 18.2, 20.1),
            (Body::Neptune, 29.7, 30.4),
        ];
        for (b, lo, hi) in table {
            let d = eph.position_m(b, at_2025()).unwrap().norm() / au;
            assert!((lo..=hi).contains(&d), "{b}: {d} AU");
        }
        let em = (eph.position_m(Body::Moon, at_2025()).unwrap()
            - eph.position_m(Body::Earth, at_2025()).unwrap())
        .norm();
        assert!((3.5e8..4.1e8).contains(&em), "Earth-Moon {em} m");
    }

    #[test]
    fn span_is_the_kernels_and_outside_it_is_a_clear_error() {
        let eph = Ephemeris::embedded();
        let s = eph.span();
        // The README's JD 2460310.5 .. 2463963.5 TDB (MJD 60310 .. 63963), as
        // whole 32-day Chebyshev records: the segments say MJD 60308 .. 63964.
        assert!((s.start.mjd_f64() - 60308.0).abs() < 1e-9, "{s}");
        assert!((s.end.mjd_f64() - 63964.0).abs() < 1e-9, "{s}");
        assert!(eph.position_m(Body::Sun, s.start).is_ok());
        assert!(eph.position_m(Body::Sun, s.end).is_ok());
        let late = s.end.add_seconds(1.0);
        let e = eph.position_m(Body::Earth, late).unwrap_err();
        assert!(matches!(
            e,
            EphemerisError::OutOfSpan {
                body: Body::Earth,
                ..
            }
        ));
        let m = e.to_string();
        assert!(
            m.contains("2023-12-30T00:00:00") && m.contains("2034-01-01T23:59:59"),
            "{m}"
        );
        assert!(
            m.contains("--ephemeris FILE") && m.contains("ephemeris.files"),
            "{m}"
        );
        let early = Tdb::from_mjd(51544, Dd::ZERO);
        assert!(matches!(
            eph.position_m(Body::Sun, early),
            Err(EphemerisError::OutOfSpan {
                body: Body::Sun,
                ..
            })
        ));
    }

    #[test]
    fn garbage_and_truncated_kernels_are_typed_errors() {
        let garbage: Vec<u8> = (0..5000u32).map(|i| (i * 7919 % 251) as u8).collect();
        let e = Ephemeris::from_spk_bytes(vec![garbage]).unwrap_err();
        assert!(matches!(e, EphemerisError::Unreadable { .. }), "{e}");
        assert!(e.to_string().contains("kernel #1"), "{e}");
        let e = Ephemeris::from_spk_bytes(vec![b"DAF/SPK".to_vec()]).unwrap_err();
        assert!(matches!(e, EphemerisError::Unreadable { .. }), "{e}");
        // A real header with the data cut off: refused at load or at the
        // query, never a panic or a number.
        let cut = DE421_2024_2034[..4096].to_vec();
        if let Ok(eph) = Ephemeris::from_spk_bytes(vec![cut]) {
            let t = Tdb::from_mjd(60800, Dd::ZERO);
            let e = eph.position_m(Body::Jupiter, t).unwrap_err();
            assert!(matches!(e, EphemerisError::Query { .. }), "{e}");
        }
        assert_eq!(
            Ephemeris::from_spk_bytes(Vec::new()).unwrap_err(),
            EphemerisError::NoKernel
        );
        let e = Ephemeris::load_files(&[PathBuf::from("/nonexistent/de440.bsp")]).unwrap_err();
        assert!(matches!(e, EphemerisError::File { .. }), "{e}");
    }

    #[test]
    fn two_copies_of_a_kernel_give_the_same_answer() {
        let one = Ephemeris::embedded();
        let two =
            Ephemeris::from_spk_bytes(vec![DE421_2024_2034.to_vec(), DE421_2024_2034.to_vec()])
                .unwrap();
        assert_eq!(two.kernels().len(), 2);
        let t = at_2025().add_seconds(12345.678);
        assert_eq!(
            one.position_m(Body::Jupiter, t).unwrap(),
            two.position_m(Body::Jupiter, t).unwrap()
        );
    }
}
