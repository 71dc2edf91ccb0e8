//! Issue 12: the beacon presets as parameter files
//! (`launch_params/beacons_leo.yaml`, `launch_params/lunar.yaml`): they load
//! into the same beacons as the simulator's presets, and the navigator they
//! configure solves the preset's arrivals.

mod common;

use std::path::PathBuf;

use pulsar_nav::params::{load_params_file, nav_setup, NavSetup, NODE_NAME};
use pulsar_nav::sim::beacons::BeaconScenario;
use pulsar_nav::solver::FixStatus;

fn setup(name: &str) -> NavSetup {
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("launch_params")
        .join(name);
    nav_setup(&load_params_file(f, NODE_NAME).unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn the_files_are_the_presets_and_solve_their_arrivals() {
    for (file, sc) in [
        ("beacons_leo.yaml", BeaconScenario::beacons_leo().unwrap()),
        ("lunar.yaml", BeaconScenario::lunar(false).unwrap()),
    ] {
        let s = setup(file);
        assert_eq!(s.sources.len(), sc.sources.len());
        let mut sc = sc;
        sc.noise_s = 0.0;
        sc.duration_s = 1200.0;
        let sim = sc.build().unwrap();
        // Same beacons: the same phase at every reception, to 1e-12 cycles.
        for (a, b) in s.sources.iter().zip(&sc.sources) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.spin, b.spin);
            let (ba, bb) = (a.as_beacon().unwrap(), b.as_beacon().unwrap());
            for (i, arr) in sim.arrivals.iter().enumerate().step_by(97) {
                let ev = sim
                    .truth
                    .at_t(sim.truth.arrival_t_s(i).unwrap())
                    .unwrap()
                    .event;
                let d =
                    (ba.phase_at(&ev).unwrap().phase - bb.phase_at(&ev).unwrap().phase).to_f64();
                assert!(
                    d.abs() < 1e-12,
                    "{file} {}: {d:e} (arrival of {:?})",
                    a.name,
                    arr.source
                );
            }
        }
        // The file's own navigator (trailing window, as the node runs it).
        let mut sim2 = sim.clone();
        sim2.frame = pulsar_nav::frame::NullFrame::new(s.sources.clone()).unwrap();
        let (outs, pipe) = common::sim::run(&sim2, s.cfg.clone(), &sim2.arrivals);
        assert_eq!(pipe.counters().total(), 0, "{:?}", pipe.counters());
        let fixes: Vec<_> = pulsar_nav::pipeline::fixes(outs)
            .into_iter()
            .filter(|f| !matches!(f.status, FixStatus::Invalid(_)))
            .collect();
        let worst = fixes
            .iter()
            .map(|f| (f.event.pos_m - sim.truth.at_clock(f.epoch).unwrap().event.pos_m).norm())
            .fold(0.0, f64::max);
        eprintln!("{file}: {} valid fixes over {} s, worst position error {worst:.3e} m (trailing window)", fixes.len(), sc.duration_s);
        assert!(fixes.len() >= 20, "{file}: {}", fixes.len());
        assert!(worst < 1e-2, "{file}: {worst:e}");
    }
}
