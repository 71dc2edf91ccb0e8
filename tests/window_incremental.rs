//! The running-sums window solver (what the navigator runs) gives the
//! refit's fixes: every field of every fix within 1e-9 relative, with an
//! absolute floor of 1e-6 of the quantity's own standard deviation where the
//! value itself is ~0 (positions of a receiver at the origin, residuals).
//!
//! Both solvers see the same histories at every epoch, driven the way the
//! navigator drives them: arrivals in clock order, a fix on a 1 s grid once
//! the data past the window are in, pruning before the window after each
//! fix, and re-counts (`shift_counts`), slips and a late pulse inserted
//! inside the window, which the running sums must notice.

use pulsar_nav::arrival::Arrival;
use pulsar_nav::frame::NullFrame;
use pulsar_nav::gravity::Propagation;
use pulsar_nav::sim::faults::FaultConfig;
use pulsar_nav::sim::scenario::Scenario;
use pulsar_nav::solver::running::RunningWindowSolver;
use pulsar_nav::solver::window::WindowSolver;
use pulsar_nav::solver::{Alignment, CombineConfig, Fix, Prior, SolveError, Solver};
use pulsar_nav::time::{ClockDuration, ClockTime};
use pulsar_nav::tracker::{PulseStore, SourceTracker, TrackerConfig};

const REL: f64 = 1e-9;
const FLOOR_SIGMAS: f64 = 1e-6;

fn close(a: f64, b: f64, sigma: f64) -> bool {
    (a - b).abs() <= REL * a.abs().max(b.abs()) + FLOOR_SIGMAS * sigma
}

#[track_caller]
fn check(what: &str, a: f64, b: f64, sigma: f64) {
    assert!(
        close(a, b, sigma),
        "{what}: running {a:e} vs refit {b:e} (diff {:e}, sigma {sigma:e})",
        a - b
    );
}

/// Every field of two fixes (running `a`, refit `b`).
fn compare(a: &Fix, b: &Fix, at: &str) {
    assert_eq!(a.epoch, b.epoch, "{at}");
    assert_eq!(a.method, b.method, "{at}");
    assert_eq!(
        a.status.label(),
        b.status.label(),
        "{at}: {:?} vs {:?}",
        a.status,
        b.status
    );
    assert_eq!(a.dof, b.dof, "{at}");
    let sd = |c: &nalgebra::Matrix4<f64>, i: usize| c[(i, i)].max(0.0).sqrt();
    let ct = (a.event.ct_m - b.event.ct_m).to_f64();
    assert!(
        ct.abs() <= REL * b.event.ct_m.to_f64().abs() + FLOOR_SIGMAS * sd(&b.covariance, 0),
        "{at}: ct differs by {ct:e} m"
    );
    for i in 0..3 {
        let s = sd(&b.covariance, i + 1);
        check(
            &format!("{at}: pos[{i}]"),
            a.event.pos_m[i],
            b.event.pos_m[i],
            s,
        );
        let sv = sd(&b.velocity_covariance, i + 1);
        check(
            &format!("{at}: vel[{i}]"),
            a.velocity_mps[i],
            b.velocity_mps[i],
            sv,
        );
    }
    for i in 0..4 {
        check(
            &format!("{at}: u[{i}]"),
            a.four_velocity[i],
            b.four_velocity[i],
            sd(&b.velocity_covariance, i) / 299_792_458.0,
        );
        for j in 0..4 {
            let s = sd(&b.covariance, i) * sd(&b.covariance, j);
            check(
                &format!("{at}: cov[{i},{j}]"),
                a.covariance[(i, j)],
                b.covariance[(i, j)],
                s,
            );
            let s = sd(&b.velocity_covariance, i) * sd(&b.velocity_covariance, j);
            check(
                &format!("{at}: vcov[{i},{j}]"),
                a.velocity_covariance[(i, j)],
                b.velocity_covariance[(i, j)],
                s,
            );
        }
    }
    // The clock rate is formed as a difference from 1: its resolution is
    // one ulp of 1 whatever its sigma.
    let rate_sd = sd(&b.velocity_covariance, 0) / 299_792_458.0;
    check(
        &format!("{at}: clock_rate"),
        a.clock_rate,
        b.clock_rate,
        (f64::EPSILON / FLOOR_SIGMAS).max(rate_sd),
    );
    check(&format!("{at}: gdop"), a.dops.gdop, b.dops.gdop, 0.0);
    check(&format!("{at}: chi2"), a.chi2, b.chi2, 1.0);
    assert_eq!(a.sources.len(), b.sources.len(), "{at}");
    for (ra, rb) in a.sources.iter().zip(&b.sources) {
        let at = format!("{at}: source {:?}", rb.source);
        assert_eq!(ra.used, rb.used, "{at}");
        assert_eq!(ra.pulses_in_window, rb.pulses_in_window, "{at}");
        assert_eq!(ra.fit_dof, rb.fit_dof, "{at}");
        check(&format!("{at}: fit_chi2"), ra.fit_chi2, rb.fit_chi2, 1.0);
        check(&format!("{at}: sigma_m"), ra.sigma_m, rb.sigma_m, 0.0);
        check(
            &format!("{at}: postfit"),
            ra.postfit_m,
            rb.postfit_m,
            rb.sigma_m,
        );
        check(
            &format!("{at}: normalized"),
            ra.normalized,
            rb.normalized,
            1.0,
        );
        match (ra.prefit_m, rb.prefit_m) {
            (Some(x), Some(y)) => check(&format!("{at}: prefit"), x, y, rb.sigma_m),
            (x, y) => assert_eq!(x.is_some(), y.is_some(), "{at}: prefit"),
        }
    }
}

/// A re-count the driver applies to one source's tracker.
#[derive(Clone, Copy)]
struct Recount {
    /// After the fix at this grid epoch, s.
    after_s: f64,
    source: usize,
    by: i64,
}

struct Run {
    frame: NullFrame,
    /// In delivery order (clock order, except where a test delays one).
    arrivals: Vec<Arrival>,
    /// The true pulse numbers, when the arrivals carry none (counted).
    true_pulse: Option<Vec<i64>>,
    recounts: Vec<Recount>,
}

struct Outcome {
    fixes: usize,
    failures: usize,
    rebuilds: Vec<u64>,
}

/// The state of one drive: both solvers, the trackers they read.
struct Driver<'r> {
    run: &'r Run,
    running: RunningWindowSolver,
    refit: WindowSolver,
    cfg: TrackerConfig,
    trackers: Vec<SourceTracker>,
    last_true: Vec<Option<i64>>,
    /// Re-counts applied so far, per source (added to the true numbers).
    recounted: Vec<i64>,
    prior: Option<Prior>,
    out: Outcome,
}

impl Driver<'_> {
    fn fix_at(&mut self, epoch: ClockTime) {
        let run = self.run;
        // A counted source is put on the true numbering while anchored (at
        // the first fix) and re-anchored one fix after a slip, as the engine
        // does from a fix.
        for (i, t) in self.trackers.iter_mut().enumerate() {
            if let (true, Some(truth), Some(last)) =
                (t.is_anchored(), self.last_true[i], t.history().back())
            {
                if truth != last.count {
                    t.shift_counts(truth - last.count);
                }
            }
        }
        let hist: Vec<&PulseStore> = self.trackers.iter().map(|t| t.history()).collect();
        let usable: Vec<bool> = self
            .trackers
            .iter()
            .map(|t| t.is_anchored() && !t.history().is_empty())
            .collect();
        let offsets = vec![(0.0, 0.0); hist.len()];
        let (ccfg, flat) = (CombineConfig::default(), Propagation::flat());
        let prior = self.prior;
        let go = |s: &dyn Solver| {
            s.solve(
                &run.frame,
                &hist,
                &usable,
                &offsets,
                true,
                epoch,
                prior.as_ref(),
                &ccfg,
                &flat,
            )
        };
        let (a, b) = (go(&self.running), go(&self.refit));
        let at = format!("epoch {}", epoch.seconds_f64());
        match (&a, &b) {
            (Ok(fa), Ok(fb)) => {
                compare(fa, fb, &at);
                self.out.fixes += 1;
                self.prior = Some(Prior::from_fix(fb));
            }
            (Err(ea), Err(eb)) => {
                assert_eq!(ea.to_string(), eb.to_string(), "{at}");
                assert!(matches!(eb, SolveError::TooFewSources { .. }), "{at}: {eb}");
                self.out.failures += 1;
            }
            _ => panic!("{at}: running {a:?} vs refit {b:?}"),
        }
        for (i, t) in self.trackers.iter_mut().enumerate() {
            if !t.is_anchored() {
                if let (Some(truth), Some(last)) = (self.last_true[i], t.history().back()) {
                    t.shift_counts(truth - last.count);
                }
            }
        }
        for r in &run.recounts {
            if (epoch.seconds_f64() - r.after_s).abs() < 1e-6 {
                self.trackers[r.source].shift_counts(r.by);
                self.recounted[r.source] += r.by;
                if let Some(t) = self.last_true[r.source].as_mut() {
                    *t += r.by;
                }
            }
        }
        let keep_from = epoch - self.running.lookback();
        for t in self.trackers.iter_mut() {
            t.prune_before(keep_from, self.cfg.period_fit_pulses + 2);
        }
    }
}

/// Drives both solvers over `run` with `window` and compares every fix.
fn drive(run: &Run, window: WindowSolver) -> Outcome {
    let cfg = TrackerConfig::default();
    let trackers: Vec<SourceTracker> = run
        .frame
        .sources()
        .iter()
        .map(|s| SourceTracker::new(s.period_s(), cfg))
        .collect();
    let n = trackers.len();
    let mut d = Driver {
        run,
        running: RunningWindowSolver::new(window),
        refit: window,
        cfg,
        trackers,
        last_true: vec![None; n],
        recounted: vec![0; n],
        prior: None,
        out: Outcome {
            fixes: 0,
            failures: 0,
            rebuilds: vec![],
        },
    };
    let interval = ClockDuration::from_seconds_f64(1.0).unwrap();
    let margin = ClockDuration::from_seconds_f64(0.05).unwrap();
    let start = run.arrivals[0].clock + d.running.lookback();
    let mut epoch = ClockTime::from_seconds_f64(start.seconds_f64().ceil()).unwrap();
    for (k, a) in run.arrivals.iter().enumerate() {
        while a.clock > epoch + d.running.lookahead() + margin {
            d.fix_at(epoch);
            epoch += interval;
        }
        let i = a.source.0;
        let _ = d.trackers[i].push(a.clock, a.pulse, a.sigma_s);
        if let Some(tp) = &run.true_pulse {
            d.last_true[i] = Some(tp[k] + d.recounted[i]);
        }
    }
    d.out.rebuilds = d.running.rebuilds();
    d.out
}

fn sorted(mut a: Vec<Arrival>) -> Vec<Arrival> {
    a.sort_by_key(|a| a.clock);
    a
}

fn window(width_s: f64, degree: usize, alignment: Alignment) -> WindowSolver {
    WindowSolver {
        width: ClockDuration::from_seconds_f64(width_s).unwrap(),
        degree,
        alignment,
    }
}

fn absolute(sc: Scenario) -> Run {
    let sim = sc.build().unwrap();
    Run {
        frame: sim.frame,
        arrivals: sorted(sim.arrivals),
        true_pulse: None,
        recounts: vec![],
    }
}

/// Every degree 0..=3, trailing and centred; at least `min_fixes` fixes
/// each, and after the first fix the sums were not rebuilt more often than
/// the cases that force it.
fn all_degrees(run: &Run, width_s: f64, min_fixes: usize, max_rebuilds: u64) {
    for alignment in [Alignment::Trailing, Alignment::Centred] {
        for degree in 0..=3 {
            let o = drive(run, window(width_s, degree, alignment));
            assert!(
                o.fixes >= min_fixes,
                "{alignment:?} degree {degree}: {} fixes, {} failures",
                o.fixes,
                o.failures
            );
            for r in &o.rebuilds {
                assert!(
                    (1..=max_rebuilds).contains(r),
                    "{alignment:?} degree {degree}: rebuilds {:?}",
                    o.rebuilds
                );
            }
        }
    }
}

#[test]
fn rest_every_pulse() {
    let run = absolute(Scenario::rest().duration_s(20.0).seed(3));
    all_degrees(&run, 5.0, 12, 1);
}

#[test]
fn parkes_every_pulse() {
    let run = absolute(Scenario::parkes().every_pulse().duration_s(25.0).seed(5));
    all_degrees(&run, 10.0, 12, 1);
}

#[test]
fn leo_with_dropouts() {
    let faults = FaultConfig {
        dropout_prob: 0.3,
        ..FaultConfig::NONE
    };
    let run = absolute(Scenario::leo().duration_s(120.0).faults(faults).seed(7));
    all_degrees(&run, 30.0, 60, 1);
}

/// A pulse delivered 1.5 s late is inserted inside the covered run: the
/// length check sends the sums to a rebuild, and the fixes still agree.
#[test]
fn late_pulse_inside_the_window() {
    let mut run = absolute(Scenario::rest().duration_s(20.0).seed(4));
    let k = run
        .arrivals
        .partition_point(|a| a.clock.seconds_f64() < 12.0);
    let late = run.arrivals.remove(k);
    let to = run
        .arrivals
        .partition_point(|a| a.clock.seconds_f64() < 13.5);
    run.arrivals.insert(to, late);
    let o = drive(&run, window(5.0, 2, Alignment::Trailing));
    assert!(o.fixes >= 12, "{} fixes", o.fixes);
    assert_eq!(o.rebuilds[late.source.0], 2, "{:?}", o.rebuilds);
}

/// Counted pulses (no pulse numbers): re-counts of a source between fixes
/// (by +1000 cycles and back), and a slip (an arrival a second back in
/// time restarts the source, re-anchored one fix later).
#[test]
fn counted_pulses_with_recounts_and_a_slip() {
    let sim = Scenario::rest().duration_s(25.0).seed(9).build().unwrap();
    let mut arrivals = sorted(sim.arrivals);
    let k = arrivals.partition_point(|a| a.clock.seconds_f64() < 15.0);
    let mut bogus = arrivals[k];
    bogus.clock = bogus.clock - ClockDuration::from_seconds_f64(1.0).unwrap();
    arrivals.insert(k + 1, bogus);
    let true_pulse: Vec<i64> = arrivals.iter().map(|a| a.pulse.unwrap()).collect();
    for a in &mut arrivals {
        a.pulse = None;
    }
    let run = Run {
        frame: sim.frame,
        arrivals,
        true_pulse: Some(true_pulse),
        recounts: vec![
            Recount {
                after_s: 9.0,
                source: 1,
                by: 1000,
            },
            Recount {
                after_s: 10.0,
                source: 1,
                by: -1000,
            },
        ],
    };
    for alignment in [Alignment::Trailing, Alignment::Centred] {
        for degree in 0..=3 {
            let o = drive(&run, window(5.0, degree, alignment));
            assert!(o.fixes >= 12, "{alignment:?} {degree}: {} fixes", o.fixes);
            // Source 1: built, and rebuilt after each re-count; the slipped
            // source: built, and rebuilt after its reset.
            assert!(o.rebuilds[1] >= 3, "{:?}", o.rebuilds);
            assert!(o.rebuilds[bogus.source.0] >= 2, "{:?}", o.rebuilds);
        }
    }
}
