//! The time scale of a set of TOAs: tempo2 reads an observatory's TOAs as
//! its clock, i.e. UTC (via the observatory's clock corrections), and
//! barycentric TOAs (site `@`, `bat`) as TDB.

use super::tim::TimFile;
use crate::timescale::TimeScale;

/// Whether a site code is the solar-system barycentre.
fn is_barycentre(site: &str) -> bool {
    site == "@" || site.eq_ignore_ascii_case("bat")
}

/// TDB when every TOA is barycentric, else UTC.
pub fn toa_timescale(tims: &[TimFile]) -> TimeScale {
    let all_bary = tims
        .iter()
        .flat_map(|t| &t.toas)
        .all(|a| is_barycentre(&a.site));
    if all_bary && tims.iter().any(|t| !t.toas.is_empty()) {
        TimeScale::Tdb
    } else {
        TimeScale::Utc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::tim::parse_tim;

    #[test]
    fn observatory_toas_are_utc_barycentric_ones_tdb() {
        let gbt = parse_tim("FORMAT 1\nA 0 60800.1 1.0 gbt\n", "a.tim", 60800).unwrap();
        let bary = parse_tim("FORMAT 1\nA 0 60800.1 1.0 @\n", "b.tim", 60800).unwrap();
        assert_eq!(toa_timescale(std::slice::from_ref(&gbt)), TimeScale::Utc);
        assert_eq!(toa_timescale(std::slice::from_ref(&bary)), TimeScale::Tdb);
        assert_eq!(toa_timescale(&[bary, gbt]), TimeScale::Utc);
    }
}
