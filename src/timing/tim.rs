//! tempo2 FORMAT 1 `.tim` text → [`TimFile`] (a list of [`TimToa`]).
//!
//! A TOA line is `name freq_MHz MJD error_us site [-flag value ...]`. The MJD
//! is parsed **exactly** from its decimal text ([`ClockTime::from_mjd_text`]:
//! 1e-20 day = 864 as), never through f64 (which would cost ~1 µs at MJD
//! 6e4). Clock readings are relative to an integer MJD epoch E:
//! `clock = (MJD - E) × 86400 s`. Use [`earliest_epoch_mjd`] /
//! [`rebase_to_common_epoch`] to put several files on the earliest integer
//! day.
//!
//! Accepted: `FORMAT 1`, `MODE n` (ignored: it is a fitting option), comment
//! lines (`C ...`, `#...`), blank lines, and `END` (stops reading, as in
//! tempo2). Commands that would change the TOAs or their weights (`TIME`,
//! `JUMP`, `EFAC`, `EQUAD`, `SKIP`, `INCLUDE`, ...) are refused rather than
//! ignored. The parser does no I/O.

use thiserror::Error;

use crate::time::{ClockTime, AS_PER_DAY};

/// One time of arrival from a `.tim` line.
#[derive(Clone, Debug, PartialEq)]
pub struct TimToa {
    /// 1-based line number in the file.
    pub line: usize,
    /// First field (tempo2: the observation/file name; here the pulsar name).
    pub name: String,
    /// Observing frequency, MHz (0 means infinite frequency).
    pub freq_mhz: f64,
    /// The MJD exactly as written.
    pub mjd_text: String,
    /// The clock reading `(MJD - epoch_mjd) × 86400 s`, exact.
    pub clock: ClockTime,
    /// TOA uncertainty, µs (> 0).
    pub error_us: f64,
    /// Observatory code.
    pub site: String,
    /// The `-pn` pulse number, when given.
    pub pulse_number: Option<i64>,
    /// All `-flag value` pairs in order, flag names without the leading `-`
    /// (`-pn` included).
    pub flags: Vec<(String, String)>,
}

impl TimToa {
    /// The value of flag `name` (without `-`), if present.
    pub fn flag(&self, name: &str) -> Option<&str> {
        self.flags
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// The TOAs of one `.tim` text.
#[derive(Clone, Debug, PartialEq)]
pub struct TimFile {
    /// Where the text came from (file name), for messages.
    pub origin: String,
    /// The integer MJD E that the clock readings count from.
    pub epoch_mjd: i64,
    /// The TOAs in file order.
    pub toas: Vec<TimToa>,
}

/// Why a `.tim` text was refused.
#[derive(Debug, Error, PartialEq)]
pub enum TimError {
    /// A TOA line before any `FORMAT 1`.
    #[error("{origin}: line {line}: TOA line before `FORMAT 1`; only tempo2 FORMAT 1 files are supported (add `FORMAT 1` as the first line)")]
    NoFormat {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
    },
    /// `FORMAT` other than 1.
    #[error("{origin}: line {line}: FORMAT {value}: only tempo2 FORMAT 1 is supported")]
    UnsupportedFormat {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// The value as written.
        value: String,
    },
    /// A tempo2 command that would change the TOAs.
    #[error("{origin}: line {line}: the `{command}` command is not supported (it changes the TOAs or their weights); apply it to the TOAs beforehand or remove it")]
    UnsupportedCommand {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// The command.
        command: String,
    },
    /// Fewer than five fields.
    #[error("{origin}: line {line}: a TOA line needs 5 fields `name freq_MHz MJD error_us site`, found {found}")]
    MissingFields {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// How many fields there were.
        found: usize,
    },
    /// A field that is not a valid number.
    #[error("{origin}: line {line}: {field} {text:?}: {why}")]
    BadField {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// Which field (`frequency`, `MJD`, `error`, `-pn`, a flag...).
        field: &'static str,
        /// The text as written.
        text: String,
        /// What is wrong and what is expected.
        why: String,
    },
    /// A malformed flag list.
    #[error("{origin}: line {line}: flag {flag:?}: {why}")]
    BadFlag {
        /// Where the text came from.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// The token.
        flag: String,
        /// What is wrong.
        why: &'static str,
    },
}

/// tempo2 commands that would change the TOAs or their weights.
const UNSUPPORTED: &[&str] = &[
    "TIME",
    "JUMP",
    "EFAC",
    "EQUAD",
    "T2EFAC",
    "T2EQUAD",
    "GLOBAL_EFAC",
    "INCLUDE",
    "SKIP",
    "NOSKIP",
    "PHASE",
    "PHA1",
    "PHA2",
    "TRACK",
    "SIGMA",
    "FMIN",
    "FMAX",
    "EMIN",
    "EMAX",
];

/// Parses FORMAT 1 `.tim` text, with clock readings relative to the integer
/// MJD `epoch_mjd`.
pub fn parse_tim(text: &str, origin: &str, epoch_mjd: i64) -> Result<TimFile, TimError> {
    let mut toas = Vec::new();
    let mut format_seen = false;
    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        let fields: Vec<&str> = raw.split_whitespace().collect();
        let Some(&first) = fields.first() else {
            continue;
        };
        if first.starts_with('#') || first == "C" || first == "c" {
            continue;
        }
        match first {
            "FORMAT" => {
                let v = fields.get(1).copied().unwrap_or("");
                if v != "1" {
                    return Err(TimError::UnsupportedFormat {
                        origin: origin.into(),
                        line,
                        value: v.into(),
                    });
                }
                format_seen = true;
                continue;
            }
            "MODE" | "INFO" => continue,
            "END" => break,
            c if UNSUPPORTED.contains(&c) => {
                return Err(TimError::UnsupportedCommand {
                    origin: origin.into(),
                    line,
                    command: c.into(),
                })
            }
            _ => {}
        }
        if !format_seen {
            return Err(TimError::NoFormat {
                origin: origin.into(),
                line,
            });
        }
        toas.push(parse_toa_line(&fields, origin, line, epoch_mjd)?);
    }
    Ok(TimFile {
        origin: origin.into(),
        epoch_mjd,
        toas,
    })
}

fn parse_toa_line(
    fields: &[&str],
    origin: &str,
    line: usize,
    epoch_mjd: i64,
) -> Result<TimToa, TimError> {
    if fields.len() < 5 {
        return Err(TimError::MissingFields {
            origin: origin.into(),
            line,
            found: fields.len(),
        });
    }
    let bad = |field: &'static str, text: &str, why: String| TimError::BadField {
        origin: origin.into(),
        line,
        field,
        text: text.into(),
        why,
    };
    let freq_mhz: f64 = fields[1]
        .parse()
        .ok()
        .filter(|f: &f64| f.is_finite() && *f >= 0.0)
        .ok_or_else(|| {
            bad(
                "frequency",
                fields[1],
                "expected a finite frequency >= 0 MHz (0 = infinite)".into(),
            )
        })?;
    let mjd_text = fields[2];
    if mjd_text.starts_with(['-', '+']) {
        return Err(bad(
            "MJD",
            mjd_text,
            "expected an unsigned decimal MJD such as 60800.00000006055898545795".into(),
        ));
    }
    let clock = ClockTime::from_mjd_text(mjd_text, epoch_mjd)
        .map_err(|e| bad("MJD", mjd_text, e.to_string()))?;
    let error_us: f64 = fields[3].parse().map_err(|_| {
        bad(
            "error",
            fields[3],
            "expected a number of microseconds".into(),
        )
    })?;
    if !error_us.is_finite() || error_us <= 0.0 {
        return Err(bad(
            "error",
            fields[3],
            "the TOA uncertainty must be a positive, finite number of microseconds".into(),
        ));
    }
    let mut flags = Vec::new();
    let mut pulse_number = None;
    let mut rest = fields[5..].iter();
    while let Some(&flag) = rest.next() {
        let name = flag
            .strip_prefix('-')
            .filter(|n| n.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_'))
            .ok_or_else(|| TimError::BadFlag {
                origin: origin.into(),
                line,
                flag: flag.into(),
                why: "expected a `-name value` pair after the site field",
            })?;
        let Some(&value) = rest.next() else {
            return Err(TimError::BadFlag {
                origin: origin.into(),
                line,
                flag: flag.into(),
                why: "the flag has no value",
            });
        };
        if name == "pn" {
            if pulse_number.is_some() {
                return Err(TimError::BadFlag {
                    origin: origin.into(),
                    line,
                    flag: flag.into(),
                    why: "-pn is given twice",
                });
            }
            pulse_number =
                Some(value.parse::<i64>().map_err(|_| {
                    bad("-pn", value, "the pulse number must be an integer".into())
                })?);
        }
        flags.push((name.to_string(), value.to_string()));
    }
    Ok(TimToa {
        line,
        name: fields[0].into(),
        freq_mhz,
        mjd_text: mjd_text.into(),
        clock,
        error_us,
        site: fields[4].into(),
        pulse_number,
        flags,
    })
}

impl TimFile {
    /// Parses FORMAT 1 text: see [`parse_tim`].
    pub fn parse(text: &str, origin: &str, epoch_mjd: i64) -> Result<TimFile, TimError> {
        parse_tim(text, origin, epoch_mjd)
    }

    /// floor(MJD) of the earliest TOA, if there is any.
    pub fn earliest_mjd_floor(&self) -> Option<i64> {
        self.toas
            .iter()
            .map(|t| t.clock)
            .min()
            .map(|c| self.epoch_mjd + c.attos().div_euclid(AS_PER_DAY) as i64)
    }

    /// Re-expresses every clock reading relative to `epoch_mjd` (exact: the
    /// readings shift by whole days).
    pub fn rebase(&mut self, epoch_mjd: i64) {
        let shift = (self.epoch_mjd as i128 - epoch_mjd as i128) * AS_PER_DAY;
        for t in &mut self.toas {
            t.clock = ClockTime::from_attos(t.clock.attos() + shift);
        }
        self.epoch_mjd = epoch_mjd;
    }
}

/// The earliest integer MJD over several files: E = floor(earliest TOA MJD),
/// so that every `clock_s = (MJD - E) × 86400` is >= 0. `None` if there are no
/// TOAs at all.
pub fn earliest_epoch_mjd<'a>(files: impl IntoIterator<Item = &'a TimFile>) -> Option<i64> {
    files
        .into_iter()
        .filter_map(TimFile::earliest_mjd_floor)
        .min()
}

/// Finds [`earliest_epoch_mjd`] and rebases every file onto it; returns it.
pub fn rebase_to_common_epoch(files: &mut [TimFile]) -> Option<i64> {
    let e = earliest_epoch_mjd(files.iter())?;
    for f in files.iter_mut() {
        f.rebase(e);
    }
    Some(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::AS_PER_S;

    const TIM: &str = "FORMAT 1\nC a comment\n# another\n\nMODE 1\nJ1730-2304 0.0 60800.00000000645657875465 0.001 gbt -pn 53239490\nJ1730-2304 0.0 60800.00000010046680164997 0.001 gbt -pn 53239491 -fe L-wide\n";

    #[test]
    fn mjd_is_exact_in_attoseconds() {
        let f = parse_tim(TIM, "t.tim", 60800).unwrap();
        assert_eq!(f.toas.len(), 2);
        let t = &f.toas[0];
        // 0.00000000645657875465 day = 645657875465e-20 day, and
        // 1e-20 day = 864 as: 645657875465 * 864 = 557848404401760 as.
        assert_eq!(t.clock.attos(), 557_848_404_401_760);
        // Second line: 10046680164997 * 864 = 8680331662557408 as.
        assert_eq!(f.toas[1].clock.attos(), 8_680_331_662_557_408);
        assert_eq!(t.line, 6);
        assert_eq!(t.name, "J1730-2304");
        assert_eq!(t.freq_mhz, 0.0);
        assert_eq!(t.mjd_text, "60800.00000000645657875465");
        assert_eq!(t.error_us, 0.001);
        assert_eq!(t.site, "gbt");
        assert_eq!(t.pulse_number, Some(53239490));
        assert_eq!(f.toas[1].flag("fe"), Some("L-wide"));
        assert_eq!(f.toas[1].flags.len(), 2);

        // Another epoch: one more whole day, exactly.
        let g = parse_tim(TIM, "t.tim", 60799).unwrap();
        assert_eq!(
            g.toas[0].clock.attos(),
            557_848_404_401_760 + 86_400 * AS_PER_S
        );
        // A digit in the last (20th) place is 864 as, which f64 would lose.
        let a = parse_tim(
            "FORMAT 1\nx 0 60800.00000000000000000001 1 gbt\n",
            "a",
            60800,
        )
        .unwrap();
        assert_eq!(a.toas[0].clock.attos(), 864);
        assert_eq!(a.toas[0].pulse_number, None);
    }

    #[test]
    fn epochs_and_rebasing() {
        let a = parse_tim("FORMAT 1\nx 0 60801.75 1 gbt\nx 0 60800.5 1 gbt\n", "a", 0).unwrap();
        let b = parse_tim("FORMAT 1\ny 0 60802.25 1 gbt\n", "b", 60000).unwrap();
        assert_eq!(a.earliest_mjd_floor(), Some(60800));
        assert_eq!(earliest_epoch_mjd([&a, &b]), Some(60800));
        let mut files = vec![a, b];
        assert_eq!(rebase_to_common_epoch(&mut files), Some(60800));
        assert_eq!(files[0].toas[1].clock.attos(), AS_PER_DAY / 2);
        assert_eq!(files[1].toas[0].clock.attos(), AS_PER_DAY * 9 / 4);
        assert_eq!(files[1].epoch_mjd, 60800);
        let empty = parse_tim("FORMAT 1\n", "e", 0).unwrap();
        assert_eq!(earliest_epoch_mjd([&empty]), None);
    }

    #[test]
    fn end_stops_reading() {
        let f = parse_tim(&format!("{TIM}END\nthis is not a TOA\n"), "t", 60800).unwrap();
        assert_eq!(f.toas.len(), 2);
    }

    fn err(line: &str) -> TimError {
        parse_tim(&format!("FORMAT 1\n{line}\n"), "bad.tim", 60800).unwrap_err()
    }

    #[test]
    fn malformed_lines_name_the_line() {
        let e = err("J1730-2304 0.0 60800.1 0.001");
        assert_eq!(
            e,
            TimError::MissingFields {
                origin: "bad.tim".into(),
                line: 2,
                found: 4
            }
        );
        assert!(e.to_string().contains("bad.tim: line 2"), "{e}");
        for (l, field) in [
            ("x 0.0 60800.1x 0.001 gbt", "MJD"),
            ("x 0.0 6.08e4 0.001 gbt", "MJD"),
            ("x 0.0 -60800.1 0.001 gbt", "MJD"),
            ("x 0.0 60800.1.2 0.001 gbt", "MJD"),
            ("x abc 60800.1 0.001 gbt", "frequency"),
            ("x -1400 60800.1 0.001 gbt", "frequency"),
            ("x 0.0 60800.1 NaN gbt", "error"),
            ("x 0.0 60800.1 nan gbt", "error"),
            ("x 0.0 60800.1 -1.0 gbt", "error"),
            ("x 0.0 60800.1 0 gbt", "error"),
            ("x 0.0 60800.1 inf gbt", "error"),
            ("x 0.0 60800.1 1.0 gbt -pn 12.5", "-pn"),
        ] {
            match err(l) {
                TimError::BadField { line, field: f, .. } => {
                    assert_eq!((line, f), (2, field), "{l}")
                }
                e => panic!("{l}: {e:?}"),
            }
        }
        for l in [
            "x 0.0 60800.1 1.0 gbt -pn",
            "x 0.0 60800.1 1.0 gbt 17",
            "x 0.0 60800.1 1.0 gbt -pn 1 -pn 2",
        ] {
            assert!(matches!(err(l), TimError::BadFlag { line: 2, .. }), "{l}");
        }
        let e = err("x 0.0 60800.1 NaN gbt");
        assert!(e.to_string().contains("positive"), "{e}");
    }

    #[test]
    fn format_and_commands_are_checked() {
        let e = parse_tim("x 0.0 60800.1 1.0 gbt\n", "t", 0).unwrap_err();
        assert!(matches!(e, TimError::NoFormat { line: 1, .. }), "{e:?}");
        let e = parse_tim("FORMAT 2\n", "t", 0).unwrap_err();
        assert!(matches!(e, TimError::UnsupportedFormat { .. }), "{e:?}");
        let e = parse_tim("FORMAT 1\nTIME 0.5\n", "t", 0).unwrap_err();
        assert!(
            matches!(e, TimError::UnsupportedCommand { line: 2, .. }),
            "{e:?}"
        );
        let e = parse_tim("FORMAT 1\nEFAC 2\n", "t", 0).unwrap_err();
        assert!(e.to_string().contains("EFAC"), "{e}");
    }

    #[test]
    fn windows_line_endings_and_tabs() {
        let f = parse_tim("FORMAT 1\r\nx\t0.0  60800.5\t1.0 gbt -pn 7\r\n", "t", 60800).unwrap();
        assert_eq!(f.toas[0].clock.attos(), AS_PER_DAY / 2);
        assert_eq!(f.toas[0].pulse_number, Some(7));
    }
}
