//! Tests of the `.par` parser.

use super::*;
use nalgebra::Vector3;

/// The PINT set's `.par` files (data/pint/*/par, verbatim) and the unit vectors PINT
/// used for them (`dataset.json`, `nhat_icrs`).
const PARS: &[(&str, &str, [f64; 3])] = &[
    (
        "J1730-2304",
        "PSR J1730-2304\nELONG 263.19\nELAT 0.19\nPOSEPOCH 60795\nF0 123.1072263941893389141943\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
        [-0.11857661969889445, -0.9123232152914891, -0.39192593190676095],
    ),
    (
        "J2322+2057",
        "PSR J2322+2057\nELONG 0.14\nELAT 22.88\nPOSEPOCH 60795\nF0 207.9866888519134775374376\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
        [0.9213184289503654, -0.15259118409231723, 0.35761471308341736],
    ),
    (
        "B0021-72N",
        "PSR B0021-72N\nELONG 311.27\nELAT -62.35\nPOSEPOCH 60795\nF0 327.4394237066142763588736\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
        [0.3061038686539497, 0.03233367202207471, -0.9514488715893537],
    ),
    (
        "B1937+21",
        "PSR B1937+21\nELONG 301.97\nELAT 42.30\nPOSEPOCH 60795\nF0 641.8485237483953786906290\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nECL IERS2010\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
        [0.3916162884114411, -0.8433811013511031, 0.36789264811171135],
    ),
    (
        "J0437-4715",
        "PSR J0437-4715\nRAJ 04:37:15.9\nDECJ -47:15:09\nPOSEPOCH 60795\nF0 173.7015806843842278964739\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
        [0.239747569950528, 0.635018154278848, -0.7343521270065893],
    ),
    (
        "J1012+5307",
        "PSR J1012+5307\nRAJ 10:12:33.4\nDECJ +53:07:02\nPOSEPOCH 60795\nF0 190.2587519025875190258752\nF1 0\nPEPOCH 60795\nDM 0\nEPHEM DE421\nUNITS TDB\nCLOCK TT(TAI)\nPLANET_SHAPIRO N\nTZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n",
        [-0.5354243833316804, 0.2711762389267198, 0.7998650993607912],
    ),
];

const J0437: &str = PARS[4].1;

#[test]
fn pint_set_pars_give_pint_unit_vectors() {
    for (name, text, want) in PARS {
        let p = parse_par(text, name).unwrap();
        assert_eq!(p.name, *name);
        assert!(p.unmodelled.is_empty() && p.unhandled.is_empty(), "{p:?}");
        let is_ecl = matches!(p.direction, Direction::Ecliptic { .. });
        assert_eq!(is_ecl, text.contains("ELONG"), "{name}");
        let s = p.to_source().unwrap();
        let d = (s.nhat() - Vector3::from(*want)).norm();
        assert!(d <= 1e-15, "{name}: |nhat - PINT| = {d:e}");
        eprintln!("{name}: |nhat - PINT| = {d:e}");
        assert_eq!(p.pepoch_text.as_deref(), Some("60795"));
        assert_eq!(p.f1, 0.0);
    }
}

#[test]
fn f0_keeps_digits_beyond_f64() {
    let p = parse_par(PARS[0].1, "J1730").unwrap();
    // 123.1072263941893389141943 - 123.10722639418933 (the f64) is about
    // -1.9e-15 Hz, which an f64 parse would lose.
    let want_rest = Dd::parse_decimal("0.0000000000000089141943").unwrap();
    let got_rest = p.f0 - Dd::parse_decimal("123.10722639418933").unwrap();
    assert!(
        (got_rest - want_rest).to_f64().abs() < 1e-28,
        "{}",
        (got_rest - want_rest).to_f64()
    );
    assert_eq!(p.f0_text, "123.1072263941893389141943");
    assert!(p.f0.lo != 0.0);
}

#[test]
fn fit_flags_uncertainties_and_comments_are_tolerated() {
    let text = "# a comment\nC another\nPSRJ   J0437-4715\nRAJ 04:37:15.9 1 0.00001\nDECJ -47:15:09 1 1e-4\n\nF0 173.7015806843842278964739 1 1.0D-12\nF1 -1.7D-15 1 2e-18\nPEPOCH 60795.5\nUNITS TDB\nEFAC 1.1\nDM 0 0\nPMRA 0\nPX 0.0\nF2 0\nDMX 14.0\nDMX_0001 0\nSWM 1\nNE_SW 0.0\nTZRMJD 60795.5\nTZRSITE @\n";
    let p = parse_par(text, "t.par").unwrap();
    assert_eq!(p.name, "J0437-4715");
    assert!((p.f1 + 1.7e-15).abs() < 1e-30);
    assert_eq!(p.pepoch_mjd.unwrap().to_f64(), 60795.5);
    assert_eq!(p.unhandled.len(), 1);
    assert_eq!(p.unhandled[0].key, "EFAC");
    assert_eq!(p.unhandled[0].line, 11);
    let want = Vector3::from(PARS[4].2);
    assert!((p.to_source().unwrap().nhat() - want).norm() <= 1e-15);
}

#[test]
fn missing_f0_is_an_error_naming_the_file() {
    let text = J0437.replace("F0 173.7015806843842278964739\n", "");
    let e = parse_par(&text, "J0437-4715.par").unwrap_err();
    assert!(matches!(e, ParError::MissingKey { key: "F0", .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("J0437-4715.par") && msg.contains("F0"),
        "{msg}"
    );
}

#[test]
fn missing_or_partial_position_is_an_error() {
    let text = J0437.replace("RAJ 04:37:15.9\nDECJ -47:15:09\n", "");
    let e = parse_par(&text, "p.par").unwrap_err();
    assert!(matches!(e, ParError::MissingPosition { .. }), "{e:?}");
    let text = J0437.replace("DECJ -47:15:09\n", "");
    let e = parse_par(&text, "p.par").unwrap_err();
    assert!(e.to_string().contains("RAJ without DECJ"), "{e}");
    let text = format!("{J0437}ELONG 10\nELAT 3\nECL IERS2010\n");
    let e = parse_par(&text, "p.par").unwrap_err();
    assert!(
        matches!(e, ParError::ConflictingPosition { line: 16, .. }),
        "{e:?}"
    );
}

#[test]
fn bad_values_name_the_line() {
    for (from, to, line) in [
        ("F0 173.7015806843842278964739", "F0 abc", 5),
        ("F0 173.7015806843842278964739", "F0 -173.7", 5),
        ("RAJ 04:37:15.9", "RAJ 04:77:15.9", 2),
        ("RAJ 04:37:15.9", "RAJ 25:00:00", 2),
        ("DECJ -47:15:09", "DECJ -47:1x:09", 3),
        ("DECJ -47:15:09", "DECJ -97:00:00", 3),
        ("F1 0", "F1 nan", 6),
    ] {
        let text = J0437.replace(from, to);
        let e = parse_par(&text, "p.par").unwrap_err();
        match &e {
            ParError::BadValue { line: l, .. } => assert_eq!(*l, line, "{e}"),
            _ => panic!("{to}: {e:?}"),
        }
        assert!(e.to_string().contains(&format!("line {line}")), "{e}");
    }
    let e = parse_par(&J0437.replace("F0 173.7015806843842278964739", "F0"), "p").unwrap_err();
    assert!(matches!(e, ParError::MissingValue { line: 5, .. }), "{e:?}");
    let e = parse_par(&format!("{J0437}F0 1.0\n"), "p").unwrap_err();
    assert!(
        matches!(
            e,
            ParError::Duplicate {
                first_line: 5,
                line: 16,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn binary_model_is_an_error_or_a_warning() {
    let text = format!("{J0437}BINARY DD\nPB 5.741 1 1e-9\nA1 3.36 1\nDM 2.64\nPMRA 121.4\nF2 1e-27\nGLEP_1 55000\nDMX_0001 1e-3\nPX 6.4\nJUMP -fe L 1e-6 1\n");
    let e = parse_par(&text, "j0437.par").unwrap_err();
    let ParError::Unmodelled { items, .. } = &e else {
        panic!("{e:?}");
    };
    let kinds: Vec<_> = items.iter().map(|u| u.kind).collect();
    use UnmodelledKind::*;
    assert_eq!(
        kinds,
        [
            BinaryModel,
            BinaryModel,
            BinaryModel,
            Dispersion,
            ProperMotion,
            SpinDerivative,
            Glitch,
            Dispersion,
            Parallax,
            Jump,
        ]
    );
    assert_eq!(items[0].line, Some(16));
    let msg = e.to_string();
    assert!(msg.contains("line 16: BINARY DD (binary orbit)"), "{msg}");
    assert!(msg.contains("allow_unmodelled"), "{msg}");

    let p = parse_par_with(
        &text,
        "j0437.par",
        ParOptions {
            allow_unmodelled: true,
        },
    )
    .unwrap();
    assert_eq!(p.unmodelled.len(), 10);
    assert!(p.to_source().is_ok());
}

#[test]
fn units_and_ecliptic_frame_are_checked() {
    let tcb = J0437.replace("UNITS TDB", "UNITS TCB");
    let e = parse_par(&tcb, "p").unwrap_err();
    assert!(
        matches!(&e, ParError::Unmodelled { items, .. } if items[0].kind == UnmodelledKind::Units),
        "{e:?}"
    );
    let none = J0437.replace("UNITS TDB\n", "");
    assert!(parse_par(&none, "p")
        .unwrap_err()
        .to_string()
        .contains("TCB"));

    let j1730 = PARS[0].1;
    let e = parse_par(&j1730.replace("ECL IERS2010", "ECL IERS2003"), "p").unwrap_err();
    assert!(
        matches!(e, ParError::UnsupportedEcl { line: 10, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("IERS2010"));
    let e = parse_par(&j1730.replace("ECL IERS2010\n", ""), "p").unwrap_err();
    assert!(e.to_string().contains("add `ECL IERS2010`"), "{e}");
}

#[test]
fn garbage_never_panics() {
    for text in [
        "",
        "\n\n",
        "PSR",
        "F0 1e400\nPSR x",
        "PSR x\nF0 1\nRAJ :\nDECJ 0",
        "PSR x\nF0 1\nRAJ 1:2:3:4\nDECJ 0\nUNITS TDB",
    ] {
        assert!(parse_par(text, "g").is_err(), "{text:?}");
    }
}

/// J0437 with `from` replaced by `to`.
fn j0437_with(from: &str, to: &str) -> String {
    assert!(J0437.contains(from), "{from}");
    J0437.replacen(from, to, 1)
}

#[test]
fn tzrmjd_other_than_pepoch_is_refused() {
    let e = parse_par(&j0437_with("TZRMJD 60795", "TZRMJD 60796"), "p.par").unwrap_err();
    assert!(
        matches!(
            &e,
            ParError::PhaseReference {
                line: 13,
                key: "TZRMJD",
                ..
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("p.par: line 13: TZRMJD 60796 differs from PEPOCH 60795")
            && msg.contains("not be counted from PEPOCH at the SSB")
            && msg.contains("TZRMJD = PEPOCH"),
        "{msg}"
    );
    // Equal as numbers is equal, however written.
    let p = parse_par(&j0437_with("TZRMJD 60795", "TZRMJD 60795.000"), "p").unwrap();
    assert_eq!(p.pepoch_text.as_deref(), Some("60795"));
    // A reference epoch without a spin epoch says nothing about PEPOCH.
    let e = parse_par(&j0437_with("PEPOCH 60795\n", ""), "p").unwrap_err();
    assert!(
        matches!(&e, ParError::PhaseReference { key: "TZRMJD", .. })
            && e.to_string().contains("no PEPOCH"),
        "{e:?}"
    );
    let e = parse_par(&j0437_with("TZRMJD 60795", "TZRMJD soon"), "p").unwrap_err();
    assert!(matches!(e, ParError::BadValue { line: 13, .. }), "{e:?}");
}

#[test]
fn tzrsite_off_the_barycentre_is_refused() {
    let e = parse_par(&j0437_with("TZRSITE @", "TZRSITE gbt"), "p.par").unwrap_err();
    assert!(
        matches!(
            &e,
            ParError::PhaseReference {
                line: 14,
                key: "TZRSITE",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("TZRSITE gbt"), "{e}");
    for site in ["ssb", "SSB", "bat", "BAT", "@"] {
        let text = j0437_with("TZRSITE @", &format!("TZRSITE {site}"));
        assert!(parse_par(&text, "p").is_ok(), "{site}");
    }
}

#[test]
fn finite_tzrfrq_is_refused() {
    let e = parse_par(&j0437_with("TZRFRQ 0", "TZRFRQ 1400"), "p.par").unwrap_err();
    assert!(
        matches!(
            &e,
            ParError::PhaseReference {
                line: 15,
                key: "TZRFRQ",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("TZRFRQ 1400"), "{e}");
    for f in ["inf", "INF", "0.0", "0"] {
        let text = j0437_with("TZRFRQ 0", &format!("TZRFRQ {f}"));
        assert!(parse_par(&text, "p").is_ok(), "{f}");
    }
}

#[test]
fn spin_down_needs_pulse_numbers_from_pepoch_at_the_ssb() {
    let with_f1 = j0437_with("F1 0", "F1 -1.7D-15");
    // TZRMJD = PEPOCH at the SSB: accepted, F1 kept.
    let p = parse_par(&with_f1, "p").unwrap();
    assert!((p.f1 + 1.7e-15).abs() < 1e-30, "{}", p.f1);
    assert_eq!(p.to_source().unwrap().spin.f1_hz_per_s, p.f1);
    // Without the reference lines the file does not say where pulse 0 is.
    for (line, key) in [("TZRMJD 60795\n", "TZRMJD"), ("TZRSITE @\n", "TZRSITE")] {
        let e = parse_par(&with_f1.replace(line, ""), "p.par").unwrap_err();
        assert!(
            matches!(&e, ParError::SpinDownUnreferenced { missing, .. } if *missing == key),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("no {key} line")) && msg.contains("TZRSITE = @"),
            "{msg}"
        );
    }
    // With F1 = 0 the phase model is linear and no reference lines are needed.
    let plain = J0437.replace("TZRMJD 60795\nTZRSITE @\nTZRFRQ 0\n", "");
    assert!(parse_par(&plain, "p").is_ok());
}

#[test]
fn phase_reference_lines_are_given_once() {
    let e = parse_par(&format!("{J0437}TZRSITE @\n"), "p").unwrap_err();
    assert!(
        matches!(
            e,
            ParError::Duplicate {
                first_line: 14,
                line: 16,
                ..
            }
        ),
        "{e:?}"
    );
}
