//! The null frame: the sources' null four-vectors f_N, their Gram matrix
//! eta_MN = f_M · f_N, the dual basis f^N, and its weighted least-squares
//! generalisation for more than four sources; plus the dilution of precision.
//!
//! Conventions: events are r = (ct, x, y, z) in metres, ICRS axes, in the
//! frame where the sources are at rest; the Minkowski product has signature
//! (+,-,-,-). For source N with frequency f0 (wavelength lambda = c/f0) and
//! propagation direction n = -nhat,
//!
//!   f_N = (1/lambda) (1, n),     X_N = f_N · r = (ct + nhat·x) / lambda.
//!
//! So the "range" rho_N = lambda X_N = h_N · r (Euclidean) with the unit row
//! h_N = (1, nhat_N). For four sources r = X_N f^N (the paper); this equals
//! H^-1 rho, and for N > 4 the weighted least-squares r = (H'WH)^-1 H'W rho.
//! All of that is done in double-double because rho reaches 1e15 m.

use nalgebra::{Matrix4, Vector3, Vector4};
use thiserror::Error;

use crate::dd::Dd;
use crate::dd_matrix::Dd4;
use crate::name_key::{self, NameKey};
use crate::source::{Source, SourceId};

/// Minimum number of sources for a 4-D fix.
pub const MIN_SOURCES: usize = 4;

/// An event in spacetime: `(ct, x, y, z)` in metres. The time coordinate is
/// kept in double-double because ct reaches ~1e15 m over a month, where an
/// f64 resolves only 0.1 m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// c times the coordinate time, m.
    pub ct_m: Dd,
    /// Position, m, ICRS axes.
    pub pos_m: Vector3<f64>,
}

impl Event {
    /// Coordinate time in seconds (double-double).
    pub fn t_s(&self) -> Dd {
        self.ct_m / Dd::from_f64(crate::source::C_M_PER_S)
    }

    /// `self - other` as an f64 four-vector (ct, x, y, z) in metres.
    pub fn minus(&self, other: &Event) -> Vector4<f64> {
        Vector4::new(
            (self.ct_m - other.ct_m).to_f64(),
            self.pos_m.x - other.pos_m.x,
            self.pos_m.y - other.pos_m.y,
            self.pos_m.z - other.pos_m.z,
        )
    }
}

/// Why a frame or a solution could not be formed.
#[derive(Debug, Error, PartialEq)]
pub enum FrameError {
    /// Fewer than four sources.
    #[error("a null frame needs at least {MIN_SOURCES} sources, got {0}; add sources")]
    TooFewSources(usize),
    /// Two sources share a name.
    #[error("source name {0:?} appears twice; names must be unique")]
    DuplicateName(String),
    /// The directions do not span spacetime.
    #[error("the source geometry is singular (the rows (1, nhat) do not span 4-D); choose sources in other sky directions")]
    Singular,
    /// A beacon's model could not be evaluated at the estimate (light time,
    /// ephemeris span): no fix rather than a wrong one.
    #[error("beacon model: {0}")]
    Beacon(Box<crate::beacon::BeaconError>),
    /// The Gauss–Newton iteration over the beacons' time-varying frame did
    /// not settle.
    #[error("the fix did not converge over the beacons' time-varying frame in {iterations} Gauss–Newton steps (last step {step_m:.3e} m); the geometry is too weak or the estimate too far off")]
    NotConverged {
        /// Steps made.
        iterations: usize,
        /// Length of the last step, m.
        step_m: f64,
    },
    /// A weight is negative or not finite.
    #[error("weight {weight} for source {source_name} is not a finite non-negative number")]
    BadWeight {
        /// The source.
        source_name: String,
        /// The weight.
        weight: f64,
    },
}

impl From<crate::beacon::BeaconError> for FrameError {
    fn from(e: crate::beacon::BeaconError) -> FrameError {
        FrameError::Beacon(Box::new(e))
    }
}

/// Dilution of precision, for unit range errors on rows (1, n_N) in units of
/// (ct, x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dops {
    /// Geometric DOP, sqrt(trace Q).
    pub gdop: f64,
    /// Position DOP, sqrt(Qxx + Qyy + Qzz).
    pub pdop: f64,
    /// Time DOP, sqrt(Q_ct,ct).
    pub tdop: f64,
    /// The unit covariance Q = (H'H)^-1 in (ct, x, y, z).
    pub q: Matrix4<f64>,
}

/// The null frame built from a set of sources.
#[derive(Clone, Debug)]
pub struct NullFrame {
    sources: Vec<Source>,
    /// The sources' name keys ([`NullFrame::id_of`] runs per arrival).
    keys: Vec<NameKey>,
    /// Unit rows h_N = (1, nhat_N).
    rows: Vec<[f64; 4]>,
    /// Wavelengths c/f0, m.
    wavelengths: Vec<Dd>,
}

impl NullFrame {
    /// Builds the frame; needs at least four sources with unique names whose
    /// directions span spacetime.
    pub fn new(sources: Vec<Source>) -> Result<NullFrame, FrameError> {
        if sources.len() < MIN_SOURCES {
            return Err(FrameError::TooFewSources(sources.len()));
        }
        for (i, s) in sources.iter().enumerate() {
            if sources[..i].iter().any(|o| o.name == s.name) {
                return Err(FrameError::DuplicateName(s.name.clone()));
            }
        }
        let rows = sources
            .iter()
            .map(|s| {
                let n = s.nhat();
                [1.0, n.x, n.y, n.z]
            })
            .collect();
        let wavelengths = sources.iter().map(Source::wavelength_m).collect();
        let keys = sources
            .iter()
            .map(|s| NameKey::of(s.name.as_bytes()))
            .collect();
        let frame = NullFrame {
            sources,
            keys,
            rows,
            wavelengths,
        };
        // A beacon's row depends on the event: the geometry is checked at
        // each fix, not here.
        if !frame.has_beacons() {
            frame.dops(&vec![true; frame.len()])?;
        }
        Ok(frame)
    }

    /// Whether any source is a beacon (its row varies with the event).
    pub fn has_beacons(&self) -> bool {
        self.sources.iter().any(|s| s.as_beacon().is_some())
    }

    /// The same sources with other unit rows: the frame linearised about an
    /// event (a beacon's row is its gradient there). Rows must be finite.
    pub fn with_rows(&self, rows: Vec<[f64; 4]>) -> NullFrame {
        debug_assert_eq!(rows.len(), self.sources.len());
        NullFrame {
            sources: self.sources.clone(),
            keys: self.keys.clone(),
            rows,
            wavelengths: self.wavelengths.clone(),
        }
    }

    /// Number of sources.
    pub fn len(&self) -> usize {
        self.sources.len()
    }

    /// Always false: a frame has at least four sources.
    pub fn is_empty(&self) -> bool {
        self.sources.is_empty()
    }

    /// The sources, in frame order.
    pub fn sources(&self) -> &[Source] {
        &self.sources
    }

    /// One source.
    pub fn source(&self, id: SourceId) -> &Source {
        &self.sources[id.0]
    }

    /// Looks a source up by name.
    pub fn id_of(&self, name: &str) -> Option<SourceId> {
        let names = self.sources.iter().map(|s| s.name.as_bytes());
        name_key::position(&self.keys, names, name.as_bytes()).map(SourceId)
    }

    /// Wavelength c/f0 of a source, m.
    pub fn wavelength(&self, id: SourceId) -> Dd {
        self.wavelengths[id.0]
    }

    /// The unit row h_N = (1, nhat_N): rho_N = h_N · r.
    pub fn unit_row(&self, id: SourceId) -> [f64; 4] {
        self.rows[id.0]
    }

    /// The contravariant null vector f_N = (1/lambda) (1, n), 1/m.
    pub fn null_vector(&self, id: SourceId) -> Vector4<f64> {
        let k = 1.0 / self.wavelengths[id.0].to_f64();
        let n = self.sources[id.0].propagation();
        Vector4::new(k, k * n.x, k * n.y, k * n.z)
    }

    /// Minkowski product with signature (+,-,-,-).
    pub fn minkowski(a: &Vector4<f64>, b: &Vector4<f64>) -> f64 {
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    }

    /// The paper's dual basis f^N = eta^{NM} f_M, defined for exactly four
    /// sources. Computed in double-double (eta is ill-conditioned for poor
    /// geometries), returned in f64 for inspection; the solver uses
    /// [`WeightedDual`], which is the same map.
    pub fn dual_basis(&self) -> Option<Vec<Vector4<f64>>> {
        if self.len() != 4 {
            return None;
        }
        let f: Vec<[Dd; 4]> = (0..4)
            .map(|i| {
                let k = Dd::ONE / self.wavelengths[i];
                let n = self.sources[i].propagation();
                [k, k.mul_f64(n.x), k.mul_f64(n.y), k.mul_f64(n.z)]
            })
            .collect();
        let mink = |a: &[Dd; 4], b: &[Dd; 4]| a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
        let mut eta = Dd4::ZERO;
        for m in 0..4 {
            for n in 0..4 {
                eta.0[m][n] = mink(&f[m], &f[n]);
            }
        }
        let inv = eta.inverse(1e-20)?;
        Some(
            (0..4)
                .map(|n| {
                    let mut v = [Dd::ZERO; 4];
                    for (m, fm) in f.iter().enumerate() {
                        for a in 0..4 {
                            v[a] += inv.0[n][m] * fm[a];
                        }
                    }
                    Vector4::new(v[0].to_f64(), v[1].to_f64(), v[2].to_f64(), v[3].to_f64())
                })
                .collect(),
        )
    }

    /// Unit dilution of precision for the sources marked `used` (equal
    /// weights).
    pub fn dops(&self, used: &[bool]) -> Result<Dops, FrameError> {
        let w: Vec<f64> = used.iter().map(|&u| if u { 1.0 } else { 0.0 }).collect();
        let q = self.normal_inverse_f64(&w)?;
        Ok(Dops {
            gdop: q.trace().max(0.0).sqrt(),
            pdop: (q[(1, 1)] + q[(2, 2)] + q[(3, 3)]).max(0.0).sqrt(),
            tdop: q[(0, 0)].max(0.0).sqrt(),
            q,
        })
    }

    /// (H'WH)^-1 in f64 for weights `w` (0 = not used).
    fn normal_inverse_f64(&self, w: &[f64]) -> Result<Matrix4<f64>, FrameError> {
        let wd = WeightedDual::new(self, w)?;
        Ok(wd.unit_covariance())
    }
}

/// The generalised dual basis for given per-source weights: the 4×N map
/// D = (H'WH)^-1 H'W from ranges rho_N to the event, in double-double, and
/// the covariance (H'WH)^-1 of the event when the weights are 1/sigma_rho^2.
#[derive(Clone, Debug)]
pub struct WeightedDual {
    /// Columns D_N (one per source; zero for unused ones).
    cols: Vec<[Dd; 4]>,
    /// (H'WH)^-1.
    inv: Dd4,
    /// Wavelengths, copied from the frame.
    wavelengths: Vec<Dd>,
    used: usize,
}

impl WeightedDual {
    /// Forms the map; weight 0 leaves a source out. Needs four or more
    /// sources with positive weight spanning spacetime.
    pub fn new(frame: &NullFrame, weights: &[f64]) -> Result<WeightedDual, FrameError> {
        assert_eq!(weights.len(), frame.len(), "one weight per source");
        let mut n = Dd4::ZERO;
        let mut used = 0;
        for (i, &w) in weights.iter().enumerate() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(FrameError::BadWeight {
                    source_name: frame.sources[i].name.clone(),
                    weight: w,
                });
            }
            if w == 0.0 {
                continue;
            }
            used += 1;
            let h = frame.rows[i];
            for a in 0..4 {
                let wa = Dd::prod(w, h[a]);
                for b in 0..4 {
                    n.0[a][b] += wa.mul_f64(h[b]);
                }
            }
        }
        if used < MIN_SOURCES {
            return Err(FrameError::TooFewSources(used));
        }
        // Relative pivot threshold: well below any usable geometry (the
        // paper's quartet has a smallest singular value of 5e-3, i.e. a
        // normal-matrix pivot ratio of ~3e-6).
        let inv = n.inverse(1e-14).ok_or(FrameError::Singular)?;
        let cols = weights
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                let mut c = [Dd::ZERO; 4];
                if w > 0.0 {
                    let h = frame.rows[i];
                    for (a, ca) in c.iter_mut().enumerate() {
                        let mut s = Dd::ZERO;
                        for (b, hb) in h.iter().enumerate() {
                            s += inv.0[a][b].mul_f64(*hb);
                        }
                        *ca = s.mul_f64(w);
                    }
                }
                c
            })
            .collect();
        Ok(WeightedDual {
            cols,
            inv,
            wavelengths: frame.wavelengths.clone(),
            used,
        })
    }

    /// Number of sources with positive weight.
    pub fn used(&self) -> usize {
        self.used
    }

    /// (H'WH)^-1 rounded to f64: the event covariance in m^2 when the
    /// weights are 1/sigma_rho^2 (sigma_rho in m).
    pub fn unit_covariance(&self) -> Matrix4<f64> {
        self.inv.to_f64()
    }

    /// The event r = sum_N D_N lambda_N X_N for phases `X_N` (cycles, double-
    /// double; unused sources are ignored).
    pub fn event(&self, phases: &[Dd]) -> Event {
        let mut r = [Dd::ZERO; 4];
        for (i, x) in phases.iter().enumerate() {
            let c = &self.cols[i];
            if c[0].hi == 0.0 && c[1].hi == 0.0 && c[2].hi == 0.0 && c[3].hi == 0.0 {
                continue;
            }
            let rho = *x * self.wavelengths[i];
            for a in 0..4 {
                r[a] += c[a] * rho;
            }
        }
        Event {
            ct_m: r[0],
            pos_m: Vector3::new(r[1].to_f64(), r[2].to_f64(), r[3].to_f64()),
        }
    }

    /// The linear map from per-source range-like values (m, or m/s) to the
    /// 4-vector, in f64: for rates and residual propagation.
    pub fn apply_f64(&self, rho: &[f64]) -> Vector4<f64> {
        let mut r = Vector4::zeros();
        for (i, &v) in rho.iter().enumerate() {
            if v == 0.0 {
                continue;
            }
            for a in 0..4 {
                r[a] += self.cols[i][a].to_f64() * v;
            }
        }
        r
    }

    /// The column D_N in f64.
    pub fn column(&self, id: SourceId) -> Vector4<f64> {
        let c = &self.cols[id.0];
        Vector4::new(c[0].to_f64(), c[1].to_f64(), c[2].to_f64(), c[3].to_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::{paper_quartet, six_msp_set};

    #[test]
    fn paper_quartet_dops() {
        let f = NullFrame::new(paper_quartet()).unwrap();
        let d = f.dops(&[true; 4]).unwrap();
        assert!((d.gdop - 189.2).abs() < 0.1, "GDOP {}", d.gdop);
        assert!((d.pdop - 162.5).abs() < 0.1, "PDOP {}", d.pdop);
        assert!((d.tdop - 96.88).abs() < 0.05, "TDOP {}", d.tdop);
    }

    #[test]
    fn six_pulsars_fix_the_geometry() {
        let f = NullFrame::new(six_msp_set()).unwrap();
        let d = f.dops(&[true; 6]).unwrap();
        assert!((d.pdop - 1.36).abs() < 0.01, "PDOP {}", d.pdop);
        assert!(d.gdop < 1.5, "GDOP {}", d.gdop);
    }

    #[test]
    fn dual_basis_is_dual() {
        let f = NullFrame::new(paper_quartet()).unwrap();
        let dual = f.dual_basis().unwrap();
        for m in 0..4 {
            for (n, fd) in dual.iter().enumerate() {
                let v = NullFrame::minkowski(&f.null_vector(SourceId(m)), fd);
                let want = if m == n { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-12, "f_{m}.f^{n} = {v}");
            }
        }
        // Null vectors are null.
        for m in 0..4 {
            let fm = f.null_vector(SourceId(m));
            assert!(NullFrame::minkowski(&fm, &fm).abs() < 1e-24);
        }
    }

    #[test]
    fn weighted_dual_matches_paper_dual_for_four() {
        let f = NullFrame::new(paper_quartet()).unwrap();
        let dual = f.dual_basis().unwrap();
        let wd = WeightedDual::new(&f, &[1.0; 4]).unwrap();
        let phases = [1234.25, -77.5, 3.0, 99999.125];
        let r = wd.event(&phases.map(Dd::from_f64));
        let want: Vector4<f64> = (0..4).map(|n| dual[n] * phases[n]).sum();
        let got = Vector4::new(r.ct_m.to_f64(), r.pos_m.x, r.pos_m.y, r.pos_m.z);
        assert!((got - want).norm() < 1e-9 * want.norm(), "{got} vs {want}");
        // And it inverts X_N = f_N . r.
        for n in 0..4 {
            let x = NullFrame::minkowski(&f.null_vector(SourceId(n)), &got);
            assert!((x - phases[n]).abs() < 1e-6, "{x}");
        }
    }

    #[test]
    fn rejects_bad_frames() {
        let mut q = paper_quartet();
        q.pop();
        assert_eq!(NullFrame::new(q).unwrap_err(), FrameError::TooFewSources(3));
        let mut q = paper_quartet();
        q[1].name = q[0].name.clone();
        assert!(matches!(
            NullFrame::new(q).unwrap_err(),
            FrameError::DuplicateName(_)
        ));
        let mut q = paper_quartet();
        q[1] = q[0].clone();
        q[1].name = "copy".into();
        assert_eq!(NullFrame::new(q).unwrap_err(), FrameError::Singular);
        let f = NullFrame::new(paper_quartet()).unwrap();
        assert!(WeightedDual::new(&f, &[1.0, 1.0, 1.0, f64::NAN]).is_err());
        assert!(WeightedDual::new(&f, &[1.0, 1.0, 1.0, 0.0]).is_err());
    }
}
