//! Test helper: the PINT-simulated data sets in `data/pint` of this
//! repository (see its README.md for what they are and how they were made).
//!
//! * [`load`] reads a set (`gbt_6h_10s`, `gbt_dense_60s`), a variant
//!   (`flat_noisefree`, `flat_1us`, `flat_1ns`, `pint_noisefree`, `pint_1us`,
//!   `pint_1ns`) and a pulsar subset through [`pulsar_nav::timing`], plus
//!   `dataset.json` and `truth.csv`.
//! * [`Truth`] implements the README's truth interpolation: TDB from a cubic
//!   spline of `(tdb_s_since_pepoch - clock_s)` against `clock_s`, then
//!   position and velocity by cubic Hermite interpolation in TDB through the
//!   node positions and velocities.
//!
//! The spline is **not-a-knot** by default (scipy's `CubicSpline` default);
//! [`SplineEnd::Natural`] is available for comparison. The two differ only
//! near the ends of the node range (their difference decays by a factor
//! ~3.7 per node), far below a picosecond a few nodes in.
//!
//! The data directory is `$PULSAR_NAV_PINT_DIR` if set, else
//! `$CARGO_MANIFEST_DIR/data/pint` (committed with the repository).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use pulsar_nav::arrival::Arrival;
use pulsar_nav::dd::Dd;
use pulsar_nav::frame::Event;
use pulsar_nav::source::{Source, C_M_PER_S};
use pulsar_nav::time::ClockTime;
use pulsar_nav::timing::{self, ParFile, ParOptions, TimFile, TimingSet};

/// Environment variable that overrides the PINT data root.
pub const ENV_DIR: &str = "PULSAR_NAV_PINT_DIR";

/// The six pulsars of the data sets, in the README table's order (the
/// first four are the paper's quartet).
pub const PULSARS: [&str; 6] = [
    "J1730-2304",
    "J2322+2057",
    "B0021-72N",
    "B1937+21",
    "J0437-4715",
    "J1012+5307",
];

/// The 6-h set (one TOA per pulsar every 10 s).
pub const SET_6H: &str = "gbt_6h_10s";
/// The dense 60-s set (every pulse).
pub const SET_DENSE: &str = "gbt_dense_60s";

/// The directory holding the data sets.
pub fn pint_root() -> PathBuf {
    match std::env::var_os(ENV_DIR) {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("data/pint"),
    }
}

/// The directory of one data set; panics with a hint if it is missing.
pub fn set_dir(set: &str) -> PathBuf {
    let d = pint_root().join(set);
    assert!(
        d.join("dataset.json").is_file(),
        "PINT data set {} not found (no dataset.json); set {ENV_DIR} to the directory that holds {set}/",
        d.display()
    );
    d
}

/// Per-pulsar facts from `dataset.json`.
#[derive(Clone, Debug)]
pub struct PulsarInfo {
    /// Name (also the file stem).
    pub name: String,
    /// Number of TOAs per variant.
    pub n_toas: usize,
    /// First pulse number.
    pub first_pulse: i64,
    /// Last pulse number.
    pub last_pulse: i64,
    /// PINT's unit vector SSB -> pulsar, ICRS.
    pub nhat_icrs: [f64; 3],
    /// F0 as written in the .par.
    pub f0_par: String,
    /// Solar Shapiro delay over the set (PINT), µs: (mean, min, max).
    pub shapiro_us: (f64, f64, f64),
}

/// The parts of `dataset.json` the tests use.
#[derive(Clone, Debug)]
pub struct DatasetInfo {
    /// Integer MJD E of clock zero.
    pub clock_epoch_mjd: i64,
    /// PEPOCH (TDB MJD).
    pub pepoch_tdb_mjd: i64,
    /// The site's ITRF x, y, z, m (PINT's `gbt`).
    pub site_itrf_m: [f64; 3],
    /// Pulsars in the README table's order.
    pub pulsars: Vec<PulsarInfo>,
}

impl DatasetInfo {
    /// Reads `<dir>/dataset.json`.
    pub fn load(dir: &Path) -> DatasetInfo {
        let path = dir.join("dataset.json");
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let v: serde_json::Value = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()));
        let int = |v: &serde_json::Value, k: &str| {
            v[k].as_i64()
                .unwrap_or_else(|| panic!("{}: {k} is not an integer", path.display()))
        };
        let num = |v: &serde_json::Value| v.as_f64().expect("number");
        let pulsars = v["pulsars"]
            .as_array()
            .expect("pulsars array")
            .iter()
            .map(|p| {
                let n = p["nhat_icrs"].as_array().expect("nhat_icrs");
                let s = &p["shapiro_us"];
                PulsarInfo {
                    name: p["name"].as_str().expect("name").to_string(),
                    n_toas: int(p, "n_toas") as usize,
                    first_pulse: int(p, "first_pulse"),
                    last_pulse: int(p, "last_pulse"),
                    nhat_icrs: [num(&n[0]), num(&n[1]), num(&n[2])],
                    f0_par: p["F0_par"].as_str().expect("F0_par").to_string(),
                    shapiro_us: (num(&s["mean"]), num(&s["min"]), num(&s["max"])),
                }
            })
            .collect();
        DatasetInfo {
            clock_epoch_mjd: int(&v, "clock_epoch_mjd"),
            pepoch_tdb_mjd: int(&v, "pepoch_tdb_mjd"),
            site_itrf_m: {
                let x = v["site"]["itrf_xyz_m"].as_array().expect("site.itrf_xyz_m");
                [num(&x[0]), num(&x[1]), num(&x[2])]
            },
            pulsars,
        }
    }

    /// One pulsar by name.
    pub fn pulsar(&self, name: &str) -> &PulsarInfo {
        self.pulsars
            .iter()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("pulsar {name} is not in dataset.json"))
    }
}

/// A loaded data set variant.
#[derive(Clone, Debug)]
pub struct PintSet {
    /// The set's directory.
    pub dir: PathBuf,
    /// The variant (sub-directory of `.tim` files).
    pub variant: String,
    /// `dataset.json`.
    pub info: DatasetInfo,
    /// The `.par` files, in the order asked for.
    pub pars: Vec<ParFile>,
    /// The `.tim` files, same order, on the common clock epoch.
    pub tims: Vec<TimFile>,
    /// Sources (`SourceId(i)` = i-th pulsar asked for) and merged arrivals.
    pub timing: TimingSet,
    /// The receiver's world line.
    pub truth: Truth,
}

impl PintSet {
    /// The sources.
    pub fn sources(&self) -> &[Source] {
        &self.timing.sources
    }

    /// All arrivals, merged in clock order.
    pub fn arrivals(&self) -> &[Arrival] {
        &self.timing.arrivals
    }

    /// The `dataset.json` entry of source `i`.
    pub fn pulsar_info(&self, i: usize) -> &PulsarInfo {
        self.info.pulsar(&self.pars[i].name)
    }
}

/// Loads `set` / `variant` for `pulsars` (in that order; empty = all, in
/// the README table's order). Panics with a clear message on any problem.
pub fn load(set: &str, variant: &str, pulsars: &[&str]) -> PintSet {
    let dir = set_dir(set);
    let info = DatasetInfo::load(&dir);
    let names: Vec<String> = if pulsars.is_empty() {
        info.pulsars.iter().map(|p| p.name.clone()).collect()
    } else {
        pulsars
            .iter()
            .map(|n| info.pulsar(n).name.clone())
            .collect()
    };
    let vdir = dir.join(variant);
    assert!(
        vdir.is_dir(),
        "variant {variant} not found in {}",
        dir.display()
    );
    let pairs: Vec<(PathBuf, PathBuf)> = names
        .iter()
        .map(|n| {
            let plain = vdir.join(format!("{n}.tim"));
            let gz = vdir.join(format!("{n}.tim.gz"));
            let tim = if plain.is_file() { plain } else { gz };
            (dir.join("par").join(format!("{n}.par")), tim)
        })
        .collect();
    let (pars, tims, timing) = timing::load_pairs(&pairs, ParOptions::default())
        .unwrap_or_else(|e| panic!("loading {set}/{variant}: {e}"));
    assert_eq!(
        timing.epoch_mjd, info.clock_epoch_mjd,
        "the earliest TOA day differs from dataset.json's clock epoch"
    );
    let truth = Truth::load(&dir.join("truth.csv"), SplineEnd::NotAKnot);
    PintSet {
        dir,
        variant: variant.to_string(),
        info,
        pars,
        tims,
        timing,
        truth,
    }
}

/// End condition of the clock -> TDB spline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SplineEnd {
    /// Third derivative continuous at the second and penultimate nodes
    /// (scipy `CubicSpline` default).
    NotAKnot,
    /// Zero second derivative at the ends.
    Natural,
}

/// The truth at one reception event.
#[derive(Clone, Copy, Debug)]
pub struct TruthState {
    /// TDB - PEPOCH, s.
    pub tdb_since_pepoch_s: Dd,
    /// `(c (TDB - PEPOCH), x_SSB)`, m.
    pub event: Event,
    /// dx/dTDB, m/s.
    pub vel_mps: Vector3<f64>,
}

/// The receiver's world line and clock from `truth.csv`.
#[derive(Clone, Debug)]
pub struct Truth {
    /// Node clock readings, s since the clock epoch.
    pub clock_s: Vec<Dd>,
    /// Node TDB - PEPOCH, s.
    pub tdb_s: Vec<Dd>,
    /// Node positions, m.
    pub pos_m: Vec<Vector3<f64>>,
    /// Node velocities dx/dTDB, m/s.
    pub vel_mps: Vec<Vector3<f64>>,
    /// Constant removed from tdb - clock before splining (node 0's value),
    /// so that the f64 spline only carries the ~µs variation.
    offset: Dd,
    /// (tdb - clock) - offset at the nodes, s.
    z: Vec<f64>,
    /// Spline second derivatives at the nodes.
    m: Vec<f64>,
}

impl Truth {
    /// Reads `truth.csv`.
    pub fn load(path: &Path, end: SplineEnd) -> Truth {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        Truth::parse(&text, end)
    }

    /// Parses `truth.csv` text (header line + rows).
    pub fn parse(text: &str, end: SplineEnd) -> Truth {
        let mut lines = text.lines();
        let header = lines.next().expect("truth.csv has a header");
        assert_eq!(
            header, "utc_mjd,clock_s,tdb_s_since_pepoch,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps",
            "unexpected truth.csv columns"
        );
        let (mut clock_s, mut tdb_s, mut pos_m, mut vel_mps) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (i, l) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 9, "truth.csv row {}: {l}", i + 2);
            let dd = |s: &str| {
                Dd::parse_decimal(s).unwrap_or_else(|| panic!("truth.csv row {}: {s:?}", i + 2))
            };
            let fl = |s: &str| -> f64 {
                s.parse()
                    .unwrap_or_else(|_| panic!("truth.csv row {}: {s:?}", i + 2))
            };
            clock_s.push(dd(f[1]));
            tdb_s.push(dd(f[2]));
            pos_m.push(Vector3::new(fl(f[3]), fl(f[4]), fl(f[5])));
            vel_mps.push(Vector3::new(fl(f[6]), fl(f[7]), fl(f[8])));
        }
        let n = clock_s.len();
        assert!(n >= 4, "truth.csv needs at least 4 nodes");
        let offset = tdb_s[0] - clock_s[0];
        let z: Vec<f64> = (0..n)
            .map(|i| (tdb_s[i] - clock_s[i] - offset).to_f64())
            .collect();
        let h: Vec<f64> = (0..n - 1)
            .map(|i| (clock_s[i + 1] - clock_s[i]).to_f64())
            .collect();
        assert!(
            h.iter().all(|&h| h > 0.0),
            "truth.csv clock_s must increase"
        );
        for i in 0..n - 1 {
            assert!(tdb_s[i + 1] > tdb_s[i], "truth.csv TDB must increase");
        }
        let m = spline_second_derivatives(&h, &z, end);
        Truth {
            clock_s,
            tdb_s,
            pos_m,
            vel_mps,
            offset,
            z,
            m,
        }
    }

    /// The first and last node clock readings, s.
    pub fn clock_range_s(&self) -> (Dd, Dd) {
        (self.clock_s[0], self.clock_s[self.clock_s.len() - 1])
    }

    /// TDB - PEPOCH (s) at the event whose clock reads `clock` (same clock
    /// epoch as truth.csv); `None` outside the node range.
    pub fn tdb_since_pepoch(&self, clock: ClockTime) -> Option<Dd> {
        let t = clock.seconds_dd();
        let (lo, hi) = self.clock_range_s();
        if t < lo || t > hi {
            return None;
        }
        let n = self.clock_s.len();
        let i = self.clock_s.partition_point(|c| *c <= t).clamp(1, n - 1) - 1;
        let h = (self.clock_s[i + 1] - self.clock_s[i]).to_f64();
        let u = (t - self.clock_s[i]).to_f64();
        let w = h - u;
        let (mi, mj) = (self.m[i], self.m[i + 1]);
        let (zi, zj) = (self.z[i], self.z[i + 1]);
        let s = mi * w * w * w / (6.0 * h)
            + mj * u * u * u / (6.0 * h)
            + (zi / h - mi * h / 6.0) * w
            + (zj / h - mj * h / 6.0) * u;
        Some(t + self.offset + Dd::from_f64(s))
    }

    /// Full truth at the event whose clock reads `clock`; `None` outside the
    /// node range.
    pub fn state(&self, clock: ClockTime) -> Option<TruthState> {
        let tdb = self.tdb_since_pepoch(clock)?;
        let n = self.tdb_s.len();
        // The clock range was checked; allow the spline's rounding (~1e-16 s)
        // at the end nodes, where s goes a hair outside [0, 1].
        let slack = 1e-9;
        if tdb < self.tdb_s[0].add_f64(-slack) || tdb > self.tdb_s[n - 1].add_f64(slack) {
            return None;
        }
        let i = self.tdb_s.partition_point(|c| *c <= tdb).clamp(1, n - 1) - 1;
        let h = (self.tdb_s[i + 1] - self.tdb_s[i]).to_f64();
        let s = (tdb - self.tdb_s[i]).to_f64() / h;
        let (s2, s3) = (s * s, s * s * s);
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h10 = s3 - 2.0 * s2 + s;
        let h11 = s3 - s2;
        let (x0, x1) = (self.pos_m[i], self.pos_m[i + 1]);
        let (v0, v1) = (self.vel_mps[i], self.vel_mps[i + 1]);
        // h00 + h01 = 1: add the small terms to x0 last.
        let dx = x1 - x0;
        let pos = x0 + (dx * h01 + (v0 * h10 + v1 * h11) * h);
        let vel = dx * ((6.0 * s - 6.0 * s2) / h)
            + v0 * (3.0 * s2 - 4.0 * s + 1.0)
            + v1 * (3.0 * s2 - 2.0 * s);
        Some(TruthState {
            tdb_since_pepoch_s: tdb,
            event: Event {
                ct_m: tdb.mul_f64(C_M_PER_S),
                pos_m: pos,
            },
            vel_mps: vel,
        })
    }

    /// The truth event `(c (TDB - PEPOCH), x)` at clock reading `clock`.
    /// Panics outside the node range.
    pub fn event(&self, clock: ClockTime) -> Event {
        self.state(clock)
            .unwrap_or_else(|| panic!("clock {clock} s is outside truth.csv's node range"))
            .event
    }
}

/// Second derivatives M_i of the cubic spline through (x_i, z_i), with
/// intervals h_i = x_{i+1} - x_i.
fn spline_second_derivatives(h: &[f64], z: &[f64], end: SplineEnd) -> Vec<f64> {
    let n = z.len();
    let d: Vec<f64> = (0..n - 1).map(|i| (z[i + 1] - z[i]) / h[i]).collect();
    // Unknowns M_1..M_{n-2}; rows i = 1..n-2:
    // h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}).
    let k = n - 2;
    let mut sub = vec![0.0; k];
    let mut diag = vec![0.0; k];
    let mut sup = vec![0.0; k];
    let mut rhs = vec![0.0; k];
    for j in 0..k {
        let i = j + 1;
        sub[j] = h[i - 1];
        diag[j] = 2.0 * (h[i - 1] + h[i]);
        sup[j] = h[i];
        rhs[j] = 6.0 * (d[i] - d[i - 1]);
    }
    if end == SplineEnd::NotAKnot {
        // M_0 = ((h0 + h1) M_1 - h0 M_2) / h1, folded into row 1.
        let (h0, h1) = (h[0], h[1]);
        diag[0] += h0 * (h0 + h1) / h1;
        sup[0] -= h0 * h0 / h1;
        // M_{n-1} = ((a + b) M_{n-2} - b M_{n-3}) / a, a = h_{n-3}, b = h_{n-2}.
        let (a, b) = (h[n - 3], h[n - 2]);
        diag[k - 1] += b * (a + b) / a;
        sub[k - 1] -= b * b / a;
    }
    // Thomas algorithm (sub[0] and sup[k-1] are outside the system: with
    // not-a-knot they multiply the eliminated M_0 / M_{n-1}, already folded).
    for j in 1..k {
        let w = sub[j] / diag[j - 1];
        diag[j] -= w * sup[j - 1];
        rhs[j] -= w * rhs[j - 1];
    }
    let mut m = vec![0.0; n];
    m[k] = rhs[k - 1] / diag[k - 1];
    for j in (0..k - 1).rev() {
        m[j + 1] = (rhs[j] - sup[j] * m[j + 2]) / diag[j];
    }
    match end {
        SplineEnd::NotAKnot => {
            let (h0, h1) = (h[0], h[1]);
            m[0] = ((h0 + h1) * m[1] - h0 * m[2]) / h1;
            let (a, b) = (h[n - 3], h[n - 2]);
            m[n - 1] = ((a + b) * m[n - 2] - b * m[n - 3]) / a;
        }
        SplineEnd::Natural => {
            m[0] = 0.0;
            m[n - 1] = 0.0;
        }
    }
    m
}

/// The paper's four pulsars (the first four of [`PULSARS`]).
pub const PAPER_FOUR: [&str; 4] = ["J1730-2304", "J2322+2057", "B0021-72N", "B1937+21"];

/// The sources with PINT's own unit vectors (dataset.json) instead of the
/// ones computed from the .par coordinates. They differ by <= 5e-16, which is
/// 7e-5 m of range at 1 AU and, through PDOP 163, ~1 cm of position: only
/// the noise-free millimetre comparisons need this.
pub fn pint_directions(set: &PintSet) -> Vec<Source> {
    set.sources()
        .iter()
        .enumerate()
        .map(|(i, s)| {
            Source::new(
                s.name.clone(),
                s.spin,
                pulsar_nav::source::Direction::Icrs(set.pulsar_info(i).nhat_icrs),
            )
            .unwrap()
        })
        .collect()
}

/// The reference's least-squares setting: a centred window of degree 2.
pub fn ls(width_s: f64) -> pulsar_nav::engine::Method {
    pulsar_nav::engine::Method::Window {
        width_s,
        degree: 2,
        alignment: pulsar_nav::solver::Alignment::Centred,
    }
}

/// Six-hour set: centres every 300 s, half-way between 10-s grid times.
pub fn six_hour_centres(half: f64) -> Vec<f64> {
    (1..=70)
        .map(|k| 300.0 * k as f64 + 5.0)
        .filter(|&c| c - half >= 0.0 && c + half <= 21590.0)
        .collect()
}

/// Dense set: 40 centres.
pub fn dense_centres() -> Vec<f64> {
    (0..40).map(|i| 5.5 + 49.0 * i as f64 / 39.0).collect()
}

/// Every arrival of `set` through a navigator with `sources` and `cfg`, then
/// a fix at each of the clock readings `epochs_s` (the reference's
/// evaluation events, not a grid), with their errors against the truth.
pub fn solve_at_epochs(
    set: &PintSet,
    sources: Vec<Source>,
    cfg: pulsar_nav::engine::NavConfig,
    epochs_s: &[f64],
) -> (
    pulsar_nav::evaluate::ErrorStats,
    Vec<pulsar_nav::solver::Fix>,
) {
    use pulsar_nav::evaluate::{compare, summarize};
    let frame = pulsar_nav::frame::NullFrame::new(sources).unwrap();
    let mut nav = pulsar_nav::engine::Navigator::new(frame, cfg).unwrap();
    for a in set.arrivals() {
        nav.push(*a).unwrap();
    }
    let fixes: Vec<_> = epochs_s
        .iter()
        .map(|&t| {
            nav.solve_at(ClockTime::from_seconds_f64(t).unwrap())
                .unwrap()
        })
        .collect();
    let st = summarize(&compare(&fixes, |t| {
        set.truth.state(t).map(|s| (s.event, s.vel_mps))
    }));
    (st, fixes)
}
