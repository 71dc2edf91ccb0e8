//! Double-double ("compensated") arithmetic: an unevaluated sum `hi + lo` of
//! two f64 with |lo| <= ulp(hi)/2, giving about 106 bits of significand.
//!
//! Why: over days the terms X_N f^N of r = X_N f^N reach ~1e16 m and cancel to
//! ~1e11 m, so plain f64 loses about a metre. Every large-magnitude sum in the
//! engine (dual basis, anchor events, simulated coordinate time) goes through
//! this type; small corrections stay plain f64.
//!
//! The algorithms are the classical error-free transformations (Knuth's
//! TwoSum, FMA-based TwoProd) and the "accurate" double-double add and divide.

use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// A double-double number `hi + lo`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dd {
    /// Leading part: the value rounded to f64.
    pub hi: f64,
    /// Trailing part: the rounding error of `hi`.
    pub lo: f64,
}

/// 2^64 and 2^32.
const TWO_64: f64 = 18_446_744_073_709_551_616.0;
const TWO_32: f64 = 4_294_967_296.0;

/// Error-free sum: returns (s, e) with s = fl(a + b) and a + b = s + e exactly.
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s, e)
}

/// Error-free sum for |a| >= |b|.
#[inline]
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let e = b - (s - a);
    (s, e)
}

/// Error-free product: via fused multiply-add where the target has it in
/// hardware, else by Dekker's splitting (a software `fma` call is ~10x
/// slower than the split).
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    #[cfg(target_feature = "fma")]
    let e = a.mul_add(b, -p);
    #[cfg(not(target_feature = "fma"))]
    let e = {
        let (ah, al) = split(a);
        let (bh, bl) = split(b);
        ((ah * bh - p) + ah * bl + al * bh) + al * bl
    };
    (p, e)
}

/// Veltkamp split of a into two 26-bit halves (exact for |a| < 1e300).
#[cfg(not(target_feature = "fma"))]
#[inline]
fn split(a: f64) -> (f64, f64) {
    const SPLITTER: f64 = 134_217_729.0; // 2^27 + 1
    let t = SPLITTER * a;
    let hi = t - (t - a);
    (hi, a - hi)
}

impl Dd {
    /// Zero.
    pub const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };
    /// One.
    pub const ONE: Dd = Dd { hi: 1.0, lo: 0.0 };

    /// A double-double equal to the f64 `x`.
    #[inline]
    pub const fn from_f64(x: f64) -> Dd {
        Dd { hi: x, lo: 0.0 }
    }

    /// The exact sum of two f64 values.
    #[inline]
    pub fn sum(a: f64, b: f64) -> Dd {
        let (hi, lo) = two_sum(a, b);
        Dd { hi, lo }
    }

    /// The exact product of two f64 values.
    #[inline]
    pub fn prod(a: f64, b: f64) -> Dd {
        let (hi, lo) = two_prod(a, b);
        Dd { hi, lo }
    }

    /// An integer, exact for |n| < 2^106.
    #[inline]
    pub fn from_i128(n: i128) -> Dd {
        // n = h 2^64 + a 2^32 + b with 0 <= a, b < 2^32: three terms exact
        // in f64, summed without error, in a dozen flops instead of the
        // software i128 conversions (~10 % of a window solve's time in
        // them). The same bits as the general path below wherever it is
        // exact (|n| < 2^106).
        let h = (n >> 64) as i64;
        if h.unsigned_abs() < 1 << 41 {
            let low = n as u64;
            let hh = h as f64 * TWO_64;
            let a = (low >> 32) as f64 * TWO_32;
            let b = (low & 0xffff_ffff) as f64;
            let (s, e) = two_sum(hh, a);
            let (s, f) = two_sum(s, b);
            let (hi, lo) = quick_two_sum(s, e + f);
            return Dd { hi, lo };
        }
        let hi = n as f64;
        // `hi` is within 2^-53 relative of n, so n - hi fits an i128 and, being
        // below 2^75, converts to f64 with one rounding that `renorm` absorbs.
        let rest = n - hi as i128;
        let (hi, lo) = quick_two_sum(hi, rest as f64);
        Dd { hi, lo }
    }

    /// An integer, exact.
    #[inline]
    pub fn from_i64(n: i64) -> Dd {
        Dd::from_i128(n as i128)
    }

    /// The nearest f64.
    #[inline]
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    /// Absolute value.
    #[inline]
    pub fn abs(self) -> Dd {
        if self.hi < 0.0 || (self.hi == 0.0 && self.lo < 0.0) {
            -self
        } else {
            self
        }
    }

    /// True when both parts are finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.hi.is_finite() && self.lo.is_finite()
    }

    /// Largest integer not above the value, as an i128, and the remaining
    /// fraction in [0, 1) as an f64. Panics never; non-finite input gives (0, NaN).
    pub fn floor_split(self) -> (i128, f64) {
        if !self.is_finite() || self.hi.abs() >= 1.0e36 {
            return (0, f64::NAN);
        }
        let fh = self.hi.floor();
        let mut n = fh as i128;
        // Remainder is exact: hi - floor(hi) is exact, then add lo.
        let mut frac = Dd::sum(self.hi - fh, self.lo).to_f64();
        while frac < 0.0 {
            frac += 1.0;
            n -= 1;
        }
        while frac >= 1.0 {
            frac -= 1.0;
            n += 1;
        }
        (n, frac)
    }

    /// Decimal text rounded to `sig_digits` significant digits (at most 31,
    /// what a double-double holds; trailing zeros removed), e.g. for a
    /// frequency in a message: [`Dd::parse_decimal`] reads it back to within
    /// 1e-30 relative, and a `.par` F0 of up to 31 digits comes back as
    /// written. `None` for a non-finite value or one of 1e30 or more.
    pub fn to_decimal(self, sig_digits: usize) -> Option<String> {
        if !self.is_finite() || self.hi.abs() >= 1.0e30 {
            return None;
        }
        if self.hi == 0.0 {
            return Some("0".into());
        }
        let sig = sig_digits.clamp(1, 31) as i32;
        let neg = self.hi < 0.0;
        let mut x = self.abs();
        let int_digits = x.hi.log10().floor() as i32 + 1;
        let frac_digits = (sig - int_digits).max(0) as usize;
        let mut p = Dd::ONE;
        for _ in 0..frac_digits {
            p = p.mul_f64(10.0);
        }
        x += Dd::from_f64(0.5) / p;
        let (ip, _) = x.floor_split();
        let mut rem = x - Dd::from_i128(ip);
        let mut digits = String::new();
        while digits.len() < frac_digits {
            let take = (frac_digits - digits.len()).min(15);
            rem = rem.mul_f64(10f64.powi(take as i32));
            let (k, _) = rem.floor_split();
            let k = k.clamp(0, 10i128.pow(take as u32) - 1);
            rem -= Dd::from_i128(k);
            digits.push_str(&format!("{k:0take$}"));
        }
        let digits = digits.trim_end_matches('0');
        let sign = if neg { "-" } else { "" };
        Some(if digits.is_empty() {
            format!("{sign}{ip}")
        } else {
            format!("{sign}{ip}.{digits}")
        })
    }

    /// Multiply by an f64.
    #[inline]
    pub fn mul_f64(self, b: f64) -> Dd {
        let (p, e) = two_prod(self.hi, b);
        let e = e + self.lo * b;
        let (hi, lo) = quick_two_sum(p, e);
        Dd { hi, lo }
    }

    /// Add an f64.
    #[inline]
    pub fn add_f64(self, b: f64) -> Dd {
        let (s, e) = two_sum(self.hi, b);
        let e = e + self.lo;
        let (hi, lo) = quick_two_sum(s, e);
        Dd { hi, lo }
    }

    /// Adds an f64 without renormalising: `lo` gathers the rounding errors
    /// (7 flops instead of 10, for long sums); [`Dd::renormalized`] makes
    /// the value a proper double-double again.
    #[inline]
    pub fn add_f64_loose(self, b: f64) -> Dd {
        let (hi, e) = two_sum(self.hi, b);
        Dd {
            hi,
            lo: self.lo + e,
        }
    }

    /// The same value with `|lo| <= ulp(hi) / 2` (after
    /// [`Dd::add_f64_loose`]).
    #[inline]
    pub fn renormalized(self) -> Dd {
        let (hi, lo) = two_sum(self.hi, self.lo);
        Dd { hi, lo }
    }

    /// Parses decimal text such as `"123.1072263941893389141943"` or
    /// `"-1.5e-3"` to double-double, keeping ~32 significant digits (f64
    /// parsing keeps 17, which for a pulsar frequency is 1e-16 relative:
    /// 3 cm of range after 3e8 cycles). Returns `None` on malformed text.
    pub fn parse_decimal(text: &str) -> Option<Dd> {
        let t = text.trim();
        let (mant, exp) = match t.find(['e', 'E', 'd', 'D']) {
            Some(i) => (&t[..i], t[i + 1..].parse::<i32>().ok()?),
            None => (t, 0),
        };
        let (neg, body) = match mant.strip_prefix('-') {
            Some(r) => (true, r),
            None => (false, mant.strip_prefix('+').unwrap_or(mant)),
        };
        let (ip, fp) = body.split_once('.').unwrap_or((body, ""));
        if ip.is_empty() && fp.is_empty() {
            return None;
        }
        if !ip.bytes().all(|b| b.is_ascii_digit()) || !fp.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        // Keep at most 34 significant digits (fits an i128 exactly).
        let mut digits: String = format!("{ip}{fp}");
        let mut scale = exp - fp.len() as i32;
        let lead = digits.len() - digits.trim_start_matches('0').len();
        digits.drain(..lead.min(digits.len().saturating_sub(1)));
        if digits.len() > 34 {
            scale += (digits.len() - 34) as i32;
            digits.truncate(34);
        }
        let m: i128 = digits.parse().ok()?;
        let mut v = Dd::from_i128(m);
        let ten = Dd::from_f64(10.0);
        let mut p = Dd::ONE;
        for _ in 0..scale.unsigned_abs() {
            p = p * ten;
        }
        if scale >= 0 {
            v = v * p;
        } else {
            v = v / p;
        }
        if !v.is_finite() {
            return None;
        }
        Some(if neg { -v } else { v })
    }

    /// Square root (one Newton step on the f64 estimate).
    pub fn sqrt(self) -> Dd {
        if self.hi <= 0.0 {
            return Dd::from_f64(self.hi.max(0.0).sqrt());
        }
        let x = self.hi.sqrt();
        let xx = Dd::prod(x, x);
        let corr = (self - xx).to_f64() / (2.0 * x);
        Dd::sum(x, corr)
    }
}

impl From<f64> for Dd {
    fn from(x: f64) -> Dd {
        Dd::from_f64(x)
    }
}

impl Add for Dd {
    type Output = Dd;
    #[inline]
    fn add(self, b: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, b.hi);
        let (t, f) = two_sum(self.lo, b.lo);
        let e = e + t;
        let (s, e) = quick_two_sum(s, e);
        let e = e + f;
        let (hi, lo) = quick_two_sum(s, e);
        Dd { hi, lo }
    }
}

impl Sub for Dd {
    type Output = Dd;
    #[inline]
    fn sub(self, b: Dd) -> Dd {
        self + (-b)
    }
}

impl Neg for Dd {
    type Output = Dd;
    #[inline]
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Mul for Dd {
    type Output = Dd;
    #[inline]
    fn mul(self, b: Dd) -> Dd {
        let (p, e) = two_prod(self.hi, b.hi);
        let e = e + (self.hi * b.lo + self.lo * b.hi);
        let (hi, lo) = quick_two_sum(p, e);
        Dd { hi, lo }
    }
}

impl Div for Dd {
    type Output = Dd;
    #[inline]
    fn div(self, b: Dd) -> Dd {
        let q1 = self.hi / b.hi;
        let r = self - b.mul_f64(q1);
        let q2 = r.hi / b.hi;
        let r = r - b.mul_f64(q2);
        let q3 = r.hi / b.hi;
        let (hi, lo) = quick_two_sum(q1, q2);
        Dd { hi, lo }.add_f64(q3)
    }
}

impl AddAssign for Dd {
    #[inline]
    fn add_assign(&mut self, b: Dd) {
        *self = *self + b;
    }
}

impl SubAssign for Dd {
    #[inline]
    fn sub_assign(&mut self, b: Dd) {
        *self = *self - b;
    }
}

impl PartialOrd for Dd {
    fn partial_cmp(&self, other: &Dd) -> Option<Ordering> {
        match self.hi.partial_cmp(&other.hi) {
            Some(Ordering::Equal) => self.lo.partial_cmp(&other.lo),
            o => o,
        }
    }
}

impl fmt::Display for Dd {
    /// Shows the value with about 32 significant digits.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.lo == 0.0 {
            return write!(f, "{}", self.hi);
        }
        write!(f, "{:e}{:+e}", self.hi, self.lo)
    }
}

#[cfg(test)]
mod tests {

    /// The general conversion (n as f64, then the exact remainder), the
    /// reference of the fast path.
    fn from_i128_reference(n: i128) -> Dd {
        let hi = n as f64;
        let rest = n - hi as i128;
        let (hi, lo) = quick_two_sum(hi, rest as f64);
        Dd { hi, lo }
    }

    #[test]
    fn the_fast_integer_conversion_is_the_general_one_bit_for_bit() {
        // Seeded xorshift over every magnitude up to 2^105, both signs,
        // and the edges of the split.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut cases: Vec<i128> = vec![0, 1, -1, 1 << 32, -(1 << 32), 1 << 64, -(1 << 64)];
        cases.extend([(1i128 << 64) - 1, -(1i128 << 64) + 1, (1i128 << 105) - 1]);
        for _ in 0..200_000 {
            let bits = next() % 106;
            let v = ((i128::from(next()) << 64) | i128::from(next())) & ((1i128 << bits) - 1);
            cases.push(if next() % 2 == 0 { v } else { -v });
        }
        for n in cases {
            let (a, b) = (Dd::from_i128(n), from_i128_reference(n));
            assert_eq!(
                (a.hi.to_bits(), a.lo.to_bits()),
                (b.hi.to_bits(), b.lo.to_bits()),
                "{n}"
            );
        }
    }

    use super::*;

    #[test]
    fn sum_and_product_are_exact() {
        let a = Dd::sum(1.0e16, 1.0);
        assert_eq!(a.hi, 1.0e16);
        assert_eq!(a.lo, 1.0);
        let third = Dd::ONE / Dd::from_f64(3.0);
        let back = third * Dd::from_f64(3.0) - Dd::ONE;
        assert!(back.to_f64().abs() < 1e-31, "{back}");
    }

    #[test]
    fn product_error_is_exact() {
        // (1 + 2^-30)^2 = 1 + 2^-29 + 2^-60: the 2^-60 is the error term.
        let a = 1.0 + 2f64.powi(-30);
        let p = Dd::prod(a, a);
        assert_eq!(p.hi, 1.0 + 2f64.powi(-29));
        assert_eq!(p.lo, 2f64.powi(-60));
    }

    #[test]
    fn decimal_text_round_trips() {
        for text in [
            "173.6879458121843067861936",
            "-0.5",
            "0",
            "1000",
            "641.92822458203",
        ] {
            let d = Dd::parse_decimal(text).unwrap();
            assert_eq!(d.to_decimal(31).unwrap(), text);
        }
        let third = Dd::ONE / Dd::from_f64(3.0);
        let t = third.to_decimal(31).unwrap();
        assert_eq!(t, "0.3333333333333333333333333333333");
        let back = Dd::parse_decimal(&t).unwrap();
        assert!(((back - third) / third).to_f64().abs() < 1e-30);
        let p = Dd::ONE / Dd::from_f64(1.558e-3);
        let back = Dd::parse_decimal(&p.to_decimal(31).unwrap()).unwrap();
        assert!(((back - p) / p).to_f64().abs() < 1e-30);
        assert_eq!(Dd::from_f64(f64::NAN).to_decimal(3), None);
    }

    #[test]
    fn integers_round_trip() {
        for n in [0i128, 1, -1, 1 << 60, (1 << 100) + 12345, -(1 << 90) - 7] {
            let d = Dd::from_i128(n);
            let (k, frac) = d.floor_split();
            assert_eq!(k, n);
            assert_eq!(frac, 0.0);
        }
    }

    #[test]
    fn floor_split_of_negative_fraction() {
        let d = Dd::sum(-3.0, 0.25);
        assert_eq!(d.floor_split(), (-3, 0.25));
        let d = Dd::sum(1.0e20, -0.5);
        let (k, f) = d.floor_split();
        assert_eq!(k, 100_000_000_000_000_000_000 - 1);
        assert_eq!(f, 0.5);
    }

    #[test]
    fn parses_long_decimals() {
        let f0 = Dd::parse_decimal("123.1072263941893389141943").unwrap();
        // Check digits beyond f64: (f0 - 123) * 1e16 = 1072263941893389.141943
        let rest = (f0 - Dd::from_f64(123.0)) * Dd::from_f64(1e16);
        let want = Dd::from_f64(1072263941893389.0).add_f64(0.141943);
        assert!(
            (rest - want).to_f64().abs() < 1e-6,
            "{}",
            (rest - want).to_f64()
        );
        assert_eq!(Dd::parse_decimal("-1.5e-3").unwrap().to_f64(), -1.5e-3);
        assert_eq!(Dd::parse_decimal("0").unwrap().to_f64(), 0.0);
        for bad in ["", "x", "1.2.3", "1e", "--1"] {
            assert!(Dd::parse_decimal(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn sqrt_is_accurate() {
        let two = Dd::from_f64(2.0);
        let s = two.sqrt();
        let err = (s * s - two).to_f64().abs();
        assert!(err < 1e-30, "{err}");
    }

    #[test]
    fn non_finite_floor_does_not_panic() {
        assert!(Dd::from_f64(f64::NAN).floor_split().1.is_nan());
        assert!(Dd::from_f64(f64::INFINITY).floor_split().1.is_nan());
    }
}
