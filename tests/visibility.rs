//! Sources that set and rise (issue 8, items 5 and 7): Parkes with eight
//! millisecond pulsars and a 20° elevation mask. The engine keeps fixing from
//! whichever four or more are up, hands over without a jump beyond 4σ, and
//! reports the sources below the mask as occulted, a silent one above it as
//! missing. The truth of what is visible is the simulator's own geometry.

use pulsar_nav::arrival::Arrival;
use pulsar_nav::engine::{FixAttempt, Method, NavConfig, Navigator, OriginMode};
use pulsar_nav::msg::convert::nav_fix;
use pulsar_nav::msg::SourceResidual;
use pulsar_nav::sim::observatory::{EARTH_OMEGA_RAD_S, ERA_J2000_RAD};
use pulsar_nav::sim::scenario::{Scenario, Simulation};
use pulsar_nav::sim::visibility::Hidden;
use pulsar_nav::solver::{Alignment, Degradation, Fix, FixStatus, SourceNote};
use pulsar_nav::source::SourceId;
use pulsar_nav::time::ClockTime;
use pulsar_nav::visibility::{GroundSite, VisibilityModel};

const WINDOW_S: f64 = 120.0;
const MASK_DEG: f64 = 20.0;

/// The engine's model of the scenario: Parkes, the simulator's Earth
/// rotation (clock zero is J2000), the same mask.
fn model() -> VisibilityModel {
    VisibilityModel {
        elevation_mask: Some((
            GroundSite {
                lat_deg: -32.998,
                lon_deg: 148.263,
                theta0_rad: ERA_J2000_RAD,
                omega_rad_s: EARTH_OMEGA_RAD_S,
            },
            MASK_DEG,
        )),
        ..VisibilityModel::default()
    }
}

fn cfg(visibility: VisibilityModel) -> NavConfig {
    NavConfig {
        method: Method::Window {
            width_s: WINDOW_S,
            degree: 2,
            alignment: Alignment::Trailing,
        },
        fix_interval_s: 60.0,
        origin: OriginMode::Absolute,
        visibility,
        ..NavConfig::default()
    }
}

fn run(sim: &Simulation, arrivals: &[Arrival], c: NavConfig) -> Vec<FixAttempt> {
    let mut nav = Navigator::new(sim.frame.clone(), c).unwrap();
    let mut out = Vec::new();
    for a in arrivals {
        let _ = nav.push(*a);
        out.extend(nav.drain_ready());
    }
    out.extend(nav.finish());
    out
}

/// Which sources the simulator hides at clock reading `clock`.
fn hidden_at(sc: &Scenario, sim: &Simulation, clock: ClockTime) -> Vec<Option<Hidden>> {
    let t = sim.truth.at_clock(clock).unwrap().t_s;
    let st = sim.truth.worldline().state(t);
    sim.frame
        .sources()
        .iter()
        .map(|s| sc.visibility.hidden(&s.nhat(), &st))
        .collect()
}

/// Sources visible over the whole trailing window ending at `clock`.
fn up_all_window(sc: &Scenario, sim: &Simulation, clock: ClockTime) -> Vec<bool> {
    let start = clock - pulsar_nav::time::ClockDuration::from_seconds_f64(WINDOW_S).unwrap();
    let (a, b) = (hidden_at(sc, sim, start), hidden_at(sc, sim, clock));
    a.iter()
        .zip(&b)
        .map(|(x, y)| x.is_none() && y.is_none())
        .collect()
}

fn scenario(hours: f64) -> Scenario {
    Scenario::parkes8().duration_s(hours * 3600.0).seed(8)
}

struct Tally {
    epochs_with_four: usize,
    fixes_there: usize,
    handovers: usize,
    worst_jump_sigma: f64,
    occulted_notes: usize,
}

/// Runs the acceptance checks over the whole run and returns the tally.
fn check(sc: &Scenario) -> Tally {
    let sim = sc.build().unwrap();
    let attempts = run(&sim, &sim.arrivals, cfg(model()));
    let mut t = Tally {
        epochs_with_four: 0,
        fixes_there: 0,
        handovers: 0,
        worst_jump_sigma: 0.0,
        occulted_notes: 0,
    };
    let mut prev: Option<&Fix> = None;
    for att in &attempts {
        let e = att.epoch;
        if e.seconds_f64() < WINDOW_S {
            continue;
        }
        let up = up_all_window(sc, &sim, e);
        let hidden = hidden_at(sc, &sim, e);
        let n_up = up.iter().filter(|&&u| u).count();
        if n_up >= 4 {
            t.epochs_with_four += 1;
            if att.result.is_ok() {
                t.fixes_there += 1;
            }
        }
        let Ok(fix) = &att.result else {
            prev = None;
            continue;
        };
        assert!(fix.n_used() >= 4);
        let nav = nav_fix(fix, &sim.frame, "icrs").unwrap();
        let mut up_now = hidden.iter().filter(|h| h.is_none()).count();
        up_now = up_now.max(n_up);
        assert!(
            up_now >= 4,
            "{}: a fix with {up_now} sources up",
            e.seconds_f64()
        );
        for s in &fix.sources {
            let i = s.source.0;
            if !s.used && hidden[i].is_some() {
                assert!(
                    matches!(s.note, SourceNote::Occulted(_)),
                    "{}: {:?} hidden by {:?} but noted {}",
                    e.seconds_f64(),
                    i,
                    hidden[i],
                    s.note
                );
                assert_eq!(nav.sources[i].visibility, SourceResidual::OCCULTED);
                t.occulted_notes += 1;
            }
            if up[i] {
                assert_ne!(nav.sources[i].visibility, SourceResidual::OCCULTED);
                assert!(
                    !matches!(s.note, SourceNote::Occulted(_)),
                    "{}: source {i} is up but noted {}",
                    e.seconds_f64(),
                    s.note
                );
            }
        }
        if let FixStatus::Degraded(why) = &fix.status {
            for d in why {
                if let Degradation::Missing(SourceId(i)) = d {
                    assert!(
                        hidden[*i].is_none(),
                        "{}: occulted {i} reported missing",
                        e.seconds_f64()
                    );
                }
            }
        }
        if let Some(p) = prev {
            let used = |f: &Fix| f.sources.iter().map(|s| s.used).collect::<Vec<_>>();
            if used(p) != used(fix) {
                t.handovers += 1;
                let truth = |f: &Fix| sim.truth.at_clock(f.epoch).unwrap().event.pos_m;
                let d = (fix.event.pos_m - p.event.pos_m) - (truth(fix) - truth(p));
                let dir = d.normalize();
                let cov = |f: &Fix| f.covariance.fixed_view::<3, 3>(1, 1).into_owned();
                let var = (dir.transpose() * (cov(p) + cov(fix)) * dir)[(0, 0)];
                let k = d.norm() / var.sqrt();
                t.worst_jump_sigma = t.worst_jump_sigma.max(k);
            }
        }
        prev = Some(fix);
    }
    eprintln!(
        "{}: {} epochs with >= 4 up, {} fixes there, {} handovers, worst jump {:.2} sigma, {} occulted notes",
        sc.name, t.epochs_with_four, t.fixes_there, t.handovers, t.worst_jump_sigma, t.occulted_notes
    );
    t
}

#[test]
fn parkes_a_day_fixes_whenever_four_are_up_and_hands_over_smoothly() {
    let t = check(&scenario(24.0));
    assert!(t.epochs_with_four > 100, "{}", t.epochs_with_four);
    assert_eq!(t.fixes_there, t.epochs_with_four);
    assert!(t.handovers >= 2, "{}", t.handovers);
    assert!(t.worst_jump_sigma <= 4.0, "{}", t.worst_jump_sigma);
    assert!(t.occulted_notes > 0);
}

/// A source silenced while it is above the mask is missing (a degradation),
/// not occulted; the others keep fixing; when it speaks again it is used at
/// once (absolute pulse numbers, no operator action).
#[test]
fn a_source_silent_above_the_mask_is_missing() {
    let sc = scenario(24.0);
    let sim = sc.build().unwrap();
    let k = sim.frame.id_of("J1017-7156").unwrap().0;
    // The first hour on the minute grid where it and four others are up
    // throughout.
    let minute = |m: usize| ClockTime::from_seconds_f64(60.0 * m as f64).unwrap();
    let good = |j: usize| {
        let h = hidden_at(&sc, &sim, minute(j));
        h[k].is_none() && h.iter().filter(|x| x.is_none()).count() >= 5
    };
    let start = (3..1440 - 60)
        .find(|&m| (m..m + 60).all(good))
        .expect("J1017-7156 and four others are up for an hour");
    let (from, to) = (minute(start), minute(start + 30));
    let arrivals: Vec<Arrival> = sim
        .arrivals
        .iter()
        .filter(|a| !(a.source.0 == k && a.clock >= from && a.clock < to))
        .copied()
        .collect();
    assert!(arrivals.len() < sim.arrivals.len());
    let attempts = run(&sim, &arrivals, cfg(model()));
    let (mut missing, mut back) = (0, 0);
    for att in &attempts {
        let Ok(fix) = &att.result else { continue };
        let e = att.epoch;
        let note = &fix.sources[k].note;
        let degraded_missing = matches!(&fix.status, FixStatus::Degraded(w)
            if w.contains(&Degradation::Missing(SourceId(k))));
        if e >= minute(start + 1) && e < to {
            assert!(!fix.sources[k].used, "{}", e.seconds_f64());
            assert!(!matches!(note, SourceNote::Occulted(_)), "{note}");
            assert!(degraded_missing, "{}: {:?}", e.seconds_f64(), fix.status);
            let nav = nav_fix(fix, &sim.frame, "icrs").unwrap();
            assert_eq!(nav.sources[k].visibility, SourceResidual::MISSING);
            missing += 1;
        }
        if e >= to + pulsar_nav::time::ClockDuration::from_seconds_f64(WINDOW_S).unwrap()
            && e < minute(start + 60)
        {
            assert!(fix.sources[k].used, "{}: {note}", e.seconds_f64());
            back += 1;
        }
    }
    eprintln!("missing in {missing} fixes, used again in {back}");
    assert!(missing >= 28, "{missing}");
    assert!(back >= 25, "{back}");
}

/// Without a visibility model the same sources below the mask count as
/// missing and degrade the fixes: the model is what excuses them.
#[test]
fn without_a_model_set_sources_are_missing() {
    let sc = scenario(3.0);
    let sim = sc.build().unwrap();
    let plain = run(&sim, &sim.arrivals, cfg(VisibilityModel::default()));
    let modelled = run(&sim, &sim.arrivals, cfg(model()));
    let count_missing = |atts: &[FixAttempt]| {
        atts.iter()
            .filter_map(|a| a.result.as_ref().ok())
            .filter(|f| {
                matches!(&f.status, FixStatus::Degraded(w)
                if w.iter().any(|d| matches!(d, Degradation::Missing(_))))
            })
            .count()
    };
    let ok = |atts: &[FixAttempt]| atts.iter().filter(|a| a.result.is_ok()).count();
    assert_eq!(ok(&plain), ok(&modelled));
    assert!(count_missing(&plain) > 100, "{}", count_missing(&plain));
    assert_eq!(count_missing(&modelled), 0);
    // The fixes themselves are the same: visibility changes the labels only.
    for (a, b) in plain.iter().zip(&modelled) {
        if let (Ok(a), Ok(b)) = (&a.result, &b.result) {
            assert_eq!(a.event.pos_m, b.event.pos_m);
        }
    }
}
