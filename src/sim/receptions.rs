//! Exact reception times: the coordinate time at which pulse k of source N
//! reaches the receiver, i.e. the root of X_N(r(t)) = k.
//!
//! In metres, f(t) = c t + nhat·x(t) - k λ = 0, with f'(t) = c + nhat·v > 0
//! for a time-like world-line, so the root is unique and Newton converges
//! quadratically. f is formed in double-double (c t reaches 1e15 m); the
//! Newton step is an f64. A step below 1e-10 s is accepted without another
//! evaluation: the quadratic remainder |nhat·a| step² / 2c is then < 1e-28 s.
//! Successive pulses start from a second-order prediction, so nearly every
//! reception costs one world-line evaluation.
//!
//! With a gravitational delay ([`Propagation`] not flat) pulse k arrives Δ
//! later: f(t) = c t + nhat·x(t) − c Δ(x(t), t) − k λ = 0, the solver's
//! measurement model ([`crate::solver::combine_propagated`]) with Δ from
//! [`SolarSystemDelay`] at the receiver's event (bodies at their positions
//! at TDB = origin + t, as tempo2/PINT). The Newton derivative leaves out
//! c dΔ/dt (≲ 1e-9 of c near the Sun), so the iteration converges linearly
//! at that rate: still to below 1e-13 s in two steps.

use nalgebra::Vector3;

use crate::dd::Dd;
use crate::gravity::{Propagation, SolarSystemDelay};
use crate::source::{Source, C_M_PER_S};

use super::worldline::{State, WorldLine};
use super::SimError;

/// Accept a Newton step this small without re-evaluating, s.
const STEP_TOL_S: f64 = 1e-10;
/// Newton iterations before giving up.
const MAX_ITER: usize = 60;

/// What the solver needs of a source: direction and wavelength.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    /// Unit vector towards the source.
    pub nhat: Vector3<f64>,
    /// λ = c / f0, m.
    pub lambda_m: Dd,
}

impl Beam {
    /// From a source (its f1 is ignored: sources are ideal, constant-rate
    /// emitters in this simulator, as in the paper).
    pub fn of(source: &Source) -> Beam {
        Beam {
            nhat: source.nhat(),
            lambda_m: source.wavelength_m(),
        }
    }

    /// c t + nhat·x, m (double-double).
    pub fn range_m(&self, s: &State) -> Dd {
        s.t_s.mul_f64(C_M_PER_S)
            + s.pos_m[0].mul_f64(self.nhat.x)
            + s.pos_m[1].mul_f64(self.nhat.y)
            + s.pos_m[2].mul_f64(self.nhat.z)
    }

    /// The phase X_N = (c t + nhat·x) / λ at a state, cycles.
    pub fn phase(&self, s: &State) -> Dd {
        self.range_m(s) / self.lambda_m
    }

    /// The gravitational delay of this source at the receiver's event, s
    /// (0 when `prop` is flat).
    pub fn delay_s(&self, prop: &Propagation, s: &State) -> Result<f64, SimError> {
        let (Some(eph), Some(tdb)) = (prop.ephemeris(), prop.tdb_at(s.t_s)) else {
            return Ok(0.0);
        };
        if prop.is_flat() {
            return Ok(0.0);
        }
        let x = nalgebra::Vector3::new(
            s.pos_m[0].to_f64(),
            s.pos_m[1].to_f64(),
            s.pos_m[2].to_f64(),
        );
        Ok(SolarSystemDelay::delay_s(
            eph,
            prop.model(),
            prop.site(),
            &self.nhat,
            &x,
            tdb,
        )?)
    }

    /// c t + nhat·x − c Δ: the flat range less the delay, m.
    fn observed_range_m(&self, prop: &Propagation, s: &State) -> Result<Dd, SimError> {
        let d = self.delay_s(prop, s)?;
        Ok(self.range_m(s).add_f64(-d * C_M_PER_S))
    }

    /// (X_N(r(t)) − Δ/T − k) T in seconds: [`Beam::residual_s`] with the
    /// delay.
    pub fn residual_delayed_s(
        &self,
        wl: &dyn WorldLine,
        prop: &Propagation,
        pulse: i64,
        t_s: Dd,
    ) -> Result<f64, SimError> {
        let s = wl.state(t_s);
        let r = self.observed_range_m(prop, &s)? - Dd::from_i64(pulse) * self.lambda_m;
        Ok(r.to_f64() / C_M_PER_S)
    }

    /// (X_N(r(t)) - k) T in seconds, for checking a reception time.
    pub fn residual_s(&self, wl: &dyn WorldLine, pulse: i64, t_s: Dd) -> f64 {
        let s = wl.state(t_s);
        (self.range_m(&s) - Dd::from_i64(pulse) * self.lambda_m).to_f64() / C_M_PER_S
    }

    /// df/dt = c + nhat·v, m/s; errors if not positive (superluminal input).
    fn rate(&self, s: &State) -> Result<f64, SimError> {
        let fp = C_M_PER_S + self.nhat.dot(&s.vel_m_s);
        if !(fp > 0.0 && fp.is_finite()) {
            return Err(SimError::Superluminal {
                speed_m_s: s.vel_m_s.norm(),
            });
        }
        Ok(fp)
    }

    /// Solves X_N(r(t)) = `pulse` by Newton from `guess`. Returns the root
    /// and the last evaluated state (within 1e-10 s of the root).
    pub fn solve(
        &self,
        wl: &dyn WorldLine,
        pulse: i64,
        guess: Dd,
    ) -> Result<(Dd, State), SimError> {
        self.solve_in(wl, &Propagation::flat(), pulse, guess)
    }

    /// [`Beam::solve`] with the gravitational delay of `prop`.
    pub fn solve_in(
        &self,
        wl: &dyn WorldLine,
        prop: &Propagation,
        pulse: i64,
        guess: Dd,
    ) -> Result<(Dd, State), SimError> {
        let target = Dd::from_i64(pulse) * self.lambda_m;
        let mut t = guess;
        let mut last = f64::NAN;
        for _ in 0..MAX_ITER {
            let s = wl.state(t);
            let f = (self.observed_range_m(prop, &s)? - target).to_f64();
            let step = -f / self.rate(&s)?;
            if !step.is_finite() {
                break;
            }
            t = t.add_f64(step);
            last = step;
            if step.abs() <= STEP_TOL_S {
                return Ok((t, s));
            }
        }
        Err(SimError::NoConvergence {
            what: "pulse reception (Newton on X_N(r(t)) = k)",
            residual_s: last,
        })
    }
}

/// One exact reception.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reception {
    /// Index of the source in the frame.
    pub source: usize,
    /// Absolute pulse number k (X_N = k at reception).
    pub pulse: i64,
    /// Coordinate time of reception, s.
    pub t_s: Dd,
}

/// The smallest integer not below `x`.
fn ceil_pulse(x: Dd) -> Result<i64, SimError> {
    let (n, frac) = x.floor_split();
    let k = if frac > 0.0 { n + 1 } else { n };
    i64::try_from(k).map_err(|_| SimError::BadParameter {
        name: "pulse phase",
        value: x.to_f64(),
        why: "does not fit a 64-bit pulse count; move the receiver closer to the origin",
    })
}

/// The first pulse received at or after `t_s`, and a Newton guess for it.
fn first_after(
    wl: &dyn WorldLine,
    beam: &Beam,
    prop: &Propagation,
    t_s: Dd,
) -> Result<(i64, Dd), SimError> {
    let s = wl.state(t_s);
    let observed = beam.observed_range_m(prop, &s)?;
    let k = ceil_pulse(observed / beam.lambda_m)?;
    let f = (observed - Dd::from_i64(k) * beam.lambda_m).to_f64();
    Ok((k, t_s.add_f64(-f / beam.rate(&s)?)))
}

/// Every pulse of `beam` received in [0, duration), in order, handed to
/// `sink` (which may stop the run by returning an error); `prop` is the
/// gravitational delay the pulses carry.
pub fn every_pulse(
    wl: &dyn WorldLine,
    beam: &Beam,
    prop: &Propagation,
    source: usize,
    duration_s: f64,
    sink: &mut impl FnMut(Reception) -> Result<(), SimError>,
) -> Result<(), SimError> {
    let end = Dd::from_f64(duration_s);
    let lambda = beam.lambda_m.to_f64();
    let (mut k, mut guess) = first_after(wl, beam, prop, Dd::ZERO)?;
    loop {
        let (t, s) = beam.solve_in(wl, prop, k, guess)?;
        if t >= end {
            return Ok(());
        }
        sink(Reception {
            source,
            pulse: k,
            t_s: t,
        })?;
        // f(t + dt) = f' dt + f'' dt²/2 - λ = 0, to second order.
        let fp = beam.rate(&s)?;
        let fpp = beam.nhat.dot(&s.acc_m_s2);
        let dt = lambda / fp;
        guess = t.add_f64(dt - 0.5 * fpp * dt * dt / fp);
        k += 1;
    }
}

/// For each grid instant i·interval in [0, duration), the first pulse of
/// `beam` received at or after it (like tempo2 `fake` / the PINT sample
/// data); a pulse already taken by the previous instant is not repeated.
/// Receptions go to `sink` in order; `prop` is the gravitational delay.
pub fn sampled(
    wl: &dyn WorldLine,
    beam: &Beam,
    prop: &Propagation,
    source: usize,
    duration_s: f64,
    interval_s: f64,
    sink: &mut impl FnMut(Reception) -> Result<(), SimError>,
) -> Result<(), SimError> {
    let mut last_k = None;
    for i in 0u64.. {
        let t_i = Dd::prod(interval_s, i as f64);
        if t_i.to_f64() >= duration_s {
            break;
        }
        let (k, guess) = first_after(wl, beam, prop, t_i)?;
        if last_k == Some(k) {
            continue;
        }
        let (t, _) = beam.solve_in(wl, prop, k, guess)?;
        last_k = Some(k);
        sink(Reception {
            source,
            pulse: k,
            t_s: t,
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::kepler::KeplerElements;
    use crate::sim::kepler::KeplerOrbit;
    use crate::sim::observatory::{EarthOrbiter, Observatory};
    use crate::sim::worldline::AtRest;
    use crate::source::paper_quartet;

    const DAY30: f64 = 30.0 * 86400.0;

    fn worldlines() -> Vec<Box<dyn WorldLine>> {
        vec![
            Box::new(AtRest::new(Vector3::zeros()).unwrap()),
            Box::new(Observatory::parkes()),
            Box::new(KeplerOrbit::new(KeplerElements::helio_spacecraft()).unwrap()),
            Box::new(EarthOrbiter::leo()),
        ]
    }

    #[test]
    fn residual_sub_picosecond_at_start_and_day_30() {
        for wl in worldlines() {
            for src in paper_quartet() {
                let beam = Beam::of(&src);
                let mut worst: f64 = 0.0;
                let mut worst_event: f64 = 0.0;
                for start in [0.0, DAY30] {
                    let (mut k, mut g) =
                        first_after(&*wl, &beam, &Propagation::flat(), Dd::from_f64(start))
                            .unwrap();
                    for _ in 0..200 {
                        let (t, _) = beam.solve(&*wl, k, g).unwrap();
                        worst = worst.max(beam.residual_s(&*wl, k, t).abs());
                        // The same residual on the f64-rounded Event.
                        let e = wl.state(t).event();
                        let x = e.ct_m
                            + Dd::prod(e.pos_m.x, beam.nhat.x)
                            + Dd::prod(e.pos_m.y, beam.nhat.y)
                            + Dd::prod(e.pos_m.z, beam.nhat.z)
                            - Dd::from_i64(k) * beam.lambda_m;
                        worst_event = worst_event.max(x.to_f64().abs() / C_M_PER_S);
                        assert!(t.to_f64() >= start - 1e-9);
                        k += 1;
                        g = t.add_f64(src.period_s());
                    }
                }
                eprintln!(
                    "{} {}: {worst:e} s (f64 event {worst_event:e} s)",
                    wl.describe().split_whitespace().next().unwrap_or(""),
                    src.name
                );
                assert!(worst <= 1e-13, "{}: {worst:e} s", wl.describe());
                assert!(worst_event <= 1e-13, "{}: {worst_event:e} s", wl.describe());
            }
        }
    }

    #[test]
    fn every_pulse_spacing_is_doppler_shifted_period() {
        let wl = Observatory::parkes();
        let src = &paper_quartet()[3];
        let beam = Beam::of(src);
        let mut out = Vec::new();
        every_pulse(&wl, &beam, &Propagation::flat(), 3, 2.0, &mut |r| {
            out.push(r);
            Ok(())
        })
        .unwrap();
        // 2 s / 1.558 ms = 1283.7 pulses, within Doppler 1e-4.
        assert!((1283..=1285).contains(&out.len()), "{}", out.len());
        for w in out.windows(2) {
            assert_eq!(w[1].pulse, w[0].pulse + 1);
            let dt = (w[1].t_s - w[0].t_s).to_f64();
            assert!((dt / src.period_s() - 1.0).abs() < 1.1e-4, "{dt}");
        }
        assert!(out[0].t_s.to_f64() >= 0.0 && out[0].t_s.to_f64() < src.period_s());
        for r in &out {
            assert!(beam.residual_s(&wl, r.pulse, r.t_s).abs() < 1e-13);
        }
    }

    #[test]
    fn sampled_takes_first_pulse_after_each_instant() {
        let wl = EarthOrbiter::leo();
        let src = &paper_quartet()[0];
        let beam = Beam::of(src);
        let mut out = Vec::new();
        sampled(&wl, &beam, &Propagation::flat(), 0, 100.0, 10.0, &mut |r| {
            out.push(r);
            Ok(())
        })
        .unwrap();
        assert_eq!(out.len(), 10);
        for (i, r) in out.iter().enumerate() {
            let lag = r.t_s.to_f64() - 10.0 * i as f64;
            assert!((0.0..src.period_s() * 1.0001).contains(&lag), "{lag}");
            // The previous pulse arrived before the instant.
            let (tp, _) = beam.solve(&wl, r.pulse - 1, r.t_s).unwrap();
            assert!(tp.to_f64() < 10.0 * i as f64);
        }
    }
}
