//! A fixes bag → CSV, one row per `NavFix`, columns [`CSV_HEADER`].
//!
//! * `clock_s`: the exact clock reading, 18 decimals (from the attosecond
//!   integer, no float in between);
//! * `t_s`: coordinate time, 15 decimals (what `CoordinateTime` holds);
//! * positions in ICRS axes, m; sigmas from the covariance diagonal
//!   (`sigma_t_s` = sqrt(cov_ct,ct) / c); other numbers as the shortest
//!   text that reads back to the same float64;
//! * `status`: `ok`, `degraded` or `invalid`.

use std::io::Write;
use std::path::Path;

use super::fixes::read_fixes_bag;
use super::output::{create_text, PartialFile};
use super::OfflineError;
use crate::bag::BagReader;
use crate::msg::{CoordinateTime, NavFix};
use crate::source::C_M_PER_S;

/// The CSV header line.
pub const CSV_HEADER: &str = "clock_s,t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,sigma_x_m,sigma_y_m,sigma_z_m,sigma_t_s,gdop,pdop,tdop,n_sources,chi2,dof,status";

/// `sec + frac` with 15 decimals, without going through one f64.
pub fn coordinate_time_text(t: CoordinateTime) -> String {
    let mut sec = t.sec as i128;
    let mut f = format!("{:.15}", t.frac);
    if let Some(rest) = f.strip_prefix("1.") {
        sec += 1;
        f = format!("0.{rest}");
    }
    let frac = f.strip_prefix("0.").unwrap_or("000000000000000");
    if sec < 0 {
        // sec + frac with sec < 0 and 0 <= frac < 1: -(|sec| - frac).
        let total_fs = -sec * 1_000_000_000_000_000 - frac.parse::<i128>().unwrap_or(0);
        return format!(
            "-{}.{:015}",
            total_fs / 1_000_000_000_000_000,
            total_fs % 1_000_000_000_000_000
        );
    }
    format!("{sec}.{frac}")
}

/// One CSV row (no newline).
pub fn csv_row(f: &NavFix) -> Result<String, OfflineError> {
    let clock = f.epoch.to_clock_time()?;
    let s = |k: usize| f.covariance[5 * k].max(0.0).sqrt();
    let status = match f.status {
        NavFix::OK => "ok",
        NavFix::DEGRADED => "degraded",
        _ => "invalid",
    };
    let used = f.sources.iter().filter(|s| s.used).count();
    Ok(format!(
        "{clock},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{used},{},{},{status}",
        coordinate_time_text(f.t),
        f.x,
        f.y,
        f.z,
        f.vx,
        f.vy,
        f.vz,
        s(1),
        s(2),
        s(3),
        s(0) / C_M_PER_S,
        f.gdop,
        f.pdop,
        f.tdop,
        f.chi2,
        f.dof,
    ))
}

/// Writes the CSV of every fix of `bag` to `csv` (via `csv.partial`);
/// returns the number of rows.
///
/// An unfinished bag (a killed recorder's) is read up to its last complete
/// record, with a warning on stderr.
pub fn export_csv(bag: &Path, csv: &Path) -> Result<usize, OfflineError> {
    if let Some(w) = BagReader::open(bag)?.unfinished_warning() {
        eprintln!("warning: {w}");
    }
    let fb = read_fixes_bag(bag)?;
    if fb.fixes.is_empty() {
        return Err(OfflineError::Input(format!(
            "{}: no NavFix messages; export reads the output of `pulsar-nav solve`",
            bag.display()
        )));
    }
    let part = PartialFile::new(csv)?;
    let mut out = create_text(&part)?;
    let io = |source| OfflineError::Io {
        path: part.path().to_path_buf(),
        what: "writing the CSV",
        source,
    };
    writeln!(out, "{CSV_HEADER}").map_err(io)?;
    for f in &fb.fixes {
        writeln!(out, "{}", csv_row(f)?).map_err(io)?;
    }
    out.flush().map_err(io)?;
    drop(out);
    part.commit()?;
    Ok(fb.fixes.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinate_time_text_is_exact_and_carries() {
        let t = |sec, frac| coordinate_time_text(CoordinateTime { sec, frac });
        assert_eq!(t(2_592_000, 0.25), "2592000.250000000000000");
        assert_eq!(t(5, 0.9999999999999999), "6.000000000000000");
        assert_eq!(t(0, 0.0), "0.000000000000000");
        assert_eq!(t(-2, 0.75), "-1.250000000000000");
        assert_eq!(t(-1, 0.0), "-1.000000000000000");
    }

    #[test]
    fn row_has_every_column() {
        let mut f = NavFix {
            status: NavFix::OK,
            ..NavFix::default()
        };
        f.covariance[0] = (C_M_PER_S * 1e-9).powi(2);
        f.covariance[5] = 4.0;
        let r = csv_row(&f).unwrap();
        assert_eq!(r.split(',').count(), CSV_HEADER.split(',').count());
        assert!(
            r.starts_with("0.000000000000000000,0.000000000000000,"),
            "{r}"
        );
        assert!(r.contains(",2,0,0,0.000000001,"), "{r}");
        assert!(r.ends_with(",0,0,0,ok"), "{r}");
    }
}
