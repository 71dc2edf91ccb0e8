//! Writes a bag with known values on every topic type, for the independent
//! peer checks (tests/peers/check_bags.py): `OUT.mcap` and, beside it,
//! `OUT.expected.json` with every message as JSON (field names = .msg names)
//! and every topic's type and RIHS01 hash.
//!
//! Usage: cargo run --release --example write_sample_bag -- OUT.mcap

use std::collections::BTreeMap;

use pulsar_nav::bag::{BagWriter, Qos};
use pulsar_nav::msg::*;
use serde_json::{json, Value};

struct Recorder {
    topics: BTreeMap<String, Value>,
}

impl Recorder {
    fn record<T: RosMessage>(&mut self, topic: &str, log_time: u64, msg: &T) {
        let e = self.topics.entry(topic.to_string()).or_insert_with(|| {
            json!({"type": T::TYPE_NAME, "hash": type_hash(T::TYPE_NAME).unwrap(), "messages": []})
        });
        e["messages"]
            .as_array_mut()
            .unwrap()
            .push(json!({"log_time": log_time, "msg": serde_json::to_value(msg).unwrap()}));
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .ok_or("usage: write_sample_bag OUT.mcap")?;
    let mut w = BagWriter::create(&out)?;
    let mut rec = Recorder {
        topics: BTreeMap::new(),
    };
    let t0: u64 = 1_750_000_000_000_000_000;
    let hdr = |ns: u64, frame: &str| Header {
        stamp: Time::from_nanos(ns as i64),
        frame_id: frame.into(),
    };

    let ts = w.add_topic::<SourceSet>("/pulsar_nav/sources", Qos::LATCHED)?;
    let set = SourceSet {
        header: hdr(t0, "icrs"),
        clock_epoch_mjd: "60800.00000000000000000001".into(),
        clock_timescale: "TT".into(),
        time_origin_mjd: "60800".into(),
        time_scale: "TCB".into(),
        propagation_model: "flat".into(),
        sources: vec![
            SourceDef {
                name: "J0437-4715".into(),
                kind: SourceDef::KIND_PULSAR,
                f0_hz_text: "173.6879458121843067861936".into(),
                f0_hz: 173.687_945_812_184_3,
                f1_hz_per_s: -1.728e-15,
                direction_icrs: [0.195_936, -0.712_394, -0.673_788],
                pepoch: CoordinateTime {
                    sec: -86_400,
                    frac: 0.125,
                },
                pepoch_mjd: "60799.0".into(),
                beacon: Vec::new(),
            },
            SourceDef {
                name: "beacon-β".into(),
                kind: SourceDef::KIND_BEACON,
                f0_hz: 1000.0,
                direction_icrs: [0.0, -0.6, 0.8],
                beacon: vec![BeaconDef {
                    worldline: BeaconDef::WORLDLINE_INERTIAL,
                    position_m: [
                        DoubleDouble {
                            hi: 1.0e20,
                            lo: 1234.5,
                        },
                        DoubleDouble {
                            hi: -3.0e19,
                            lo: -0.001,
                        },
                        DoubleDouble::default(),
                    ],
                    velocity_m_s: [1.0e-300, -29_780.5, 0.0],
                    period_s: 1e-3,
                    clock_epoch_s: DoubleDouble {
                        hi: 86_400.5,
                        lo: 3.1e-13,
                    },
                    clock_offset_s: DoubleDouble {
                        hi: -1.0e11,
                        lo: -7.450_580_596_923_828e-9,
                    },
                    clock_rate: -2.5e-11,
                    delays: BeaconDef::DELAYS_CISLUNAR,
                    ..Default::default()
                }],
                ..Default::default()
            },
            SourceDef {
                name: "LUNA-1".into(),
                kind: SourceDef::KIND_BEACON,
                f0_hz: 1000.0,
                beacon: vec![BeaconDef {
                    worldline: BeaconDef::WORLDLINE_KEPLER,
                    central_naif_id: 301,
                    central_gm_m3_s2: 4.902_800_1e12,
                    central_j2: 2.033e-4,
                    central_radius_m: 1_738_000.0,
                    a_m: 6_142_400.000_000_001,
                    e: 0.6,
                    i_rad: 1.0088,
                    raan_rad: -0.0,
                    argp_rad: std::f64::consts::FRAC_PI_2,
                    mean_anomaly_rad: 5e-324,
                    elements_epoch_tdb_s: DoubleDouble {
                        hi: 799_675_200.25,
                        lo: 1.0e-12,
                    },
                    spk_naif_id: -85,
                    period_s: 1e-3,
                    ..Default::default()
                }],
                ..Default::default()
            },
        ],
    };
    w.write(&ts, t0, t0, &set)?;
    rec.record("/pulsar_nav/sources", t0, &set);

    let ta = w.add_topic::<PulseArrival>("/pulsar_nav/arrivals", Qos::DEFAULT)?;
    for i in 0..20u64 {
        let lt = t0 + 1_000 + i * 5_000_000;
        let m = PulseArrival {
            header: hdr(lt, "receiver"),
            source_id: if i % 2 == 0 {
                "J0437-4715"
            } else {
                "beacon-β"
            }
            .into(),
            clock: ClockReading {
                sec: if i == 3 { -2 } else { 2_592_000 + i as i64 },
                attos: 999_999_999_999_999_999 - i * 1_234_567_890_123,
            },
            has_pulse_number: i % 3 != 0,
            pulse_number: if i % 3 != 0 {
                -(i as i64) * 1_000_003
            } else {
                0
            },
            sigma_s: 1.5e-7 + i as f64 * 1e-9,
        };
        w.write(&ta, lt, lt - 10, &m)?;
        rec.record("/pulsar_nav/arrivals", lt, &m);
    }

    let lt = t0 + 200_000_000;
    let tf = w.add_topic::<NavFix>("/pulsar_nav/fix", Qos::DEFAULT)?;
    let fix = NavFix {
        header: hdr(lt, "icrs"),
        epoch: ClockReading {
            sec: 2_592_010,
            attos: 5,
        },
        origin: NavFix::ORIGIN_ABSOLUTE,
        origin_clock: ClockReading::default(),
        t: CoordinateTime {
            sec: 2_592_009,
            frac: 0.999_999_999_876_543_2,
        },
        x: 1.495_978_707e11,
        y: -2.5e6,
        z: 3.25,
        vx: 29_780.5,
        vy: -0.001,
        vz: 1e-300,
        covariance: std::array::from_fn(|i| (i as f64 + 1.0) * 0.1),
        gdop: 3.5,
        pdop: 3.1,
        tdop: 1.2,
        chi2: 4.75,
        dof: 3,
        clock_rate: -1.5e-8,
        status: NavFix::DEGRADED,
        status_reason: "2 of 6 sources masked".into(),
        sources: vec![
            SourceResidual {
                source_id: "J0437-4715".into(),
                used: true,
                prefit_residual_m: 12.5,
                postfit_residual_m: -0.25,
                normalized_residual: -0.5,
                pulses_in_window: 1200,
                delay_us: 4.54,
                visibility: SourceResidual::VISIBLE,
            },
            SourceResidual {
                source_id: "beacon-β".into(),
                used: false,
                prefit_residual_m: 1e6,
                postfit_residual_m: 9e5,
                normalized_residual: 77.0,
                pulses_in_window: 0,
                delay_us: 0.0,
                visibility: SourceResidual::OCCULTED,
            },
        ],
    };
    w.write(&tf, lt, lt, &fix)?;
    rec.record("/pulsar_nav/fix", lt, &fix);

    let tt = w.add_topic::<Truth>("/pulsar_nav/truth", Qos::DEFAULT)?;
    let truth = Truth {
        header: hdr(lt, "icrs"),
        epoch: fix.epoch,
        t: fix.t,
        x: 1.495_978_707e11 + 0.5,
        y: -2.5e6,
        z: 3.0,
        vx: 29_780.0,
        vy: 0.0,
        vz: -0.0,
    };
    w.write(&tt, lt + 1, lt + 1, &truth)?;
    rec.record("/pulsar_nav/truth", lt + 1, &truth);

    let to = w.add_topic::<Odometry>("/pulsar_nav/odom", Qos::DEFAULT)?;
    let mut odom = Odometry {
        header: hdr(lt, "icrs"),
        child_frame_id: "receiver".into(),
        ..Default::default()
    };
    odom.pose.pose.position = Point {
        x: fix.x,
        y: fix.y,
        z: fix.z,
    };
    odom.pose.covariance = std::array::from_fn(|i| i as f64);
    odom.twist.twist.linear = Vector3 {
        x: fix.vx,
        y: fix.vy,
        z: fix.vz,
    };
    odom.twist.covariance = std::array::from_fn(|i| -(i as f64));
    w.write(&to, lt + 2, lt + 2, &odom)?;
    rec.record("/pulsar_nav/odom", lt + 2, &odom);

    let tp = w.add_topic::<PoseWithCovarianceStamped>("/pulsar_nav/pose", Qos::DEFAULT)?;
    let pose = PoseWithCovarianceStamped {
        header: odom.header.clone(),
        pose: odom.pose,
    };
    w.write(&tp, lt + 3, lt + 3, &pose)?;
    rec.record("/pulsar_nav/pose", lt + 3, &pose);

    let td = w.add_topic::<DiagnosticArray>("/diagnostics", Qos::DEFAULT)?;
    let diag = DiagnosticArray {
        header: hdr(lt, ""),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::LEVEL_WARN,
            name: "pulsar_nav: solver".into(),
            message: "degraded".into(),
            hardware_id: "rx0".into(),
            values: vec![
                KeyValue {
                    key: "gdop".into(),
                    value: "3.5".into(),
                },
                KeyValue {
                    key: "sources".into(),
                    value: "4/6".into(),
                },
            ],
        }],
    };
    w.write(&td, lt + 4, lt + 4, &diag)?;
    rec.record("/diagnostics", lt + 4, &diag);

    let summary = w.finish()?;
    let hashes: BTreeMap<&str, String> = DEFINITIONS
        .iter()
        .map(|(n, _)| (*n, type_hash(n).unwrap()))
        .collect();
    let expected = format!("{}.expected.json", out.trim_end_matches(".mcap"));
    std::fs::write(
        &expected,
        serde_json::to_string_pretty(&json!({"topics": rec.topics, "hashes": hashes}))?,
    )?;
    eprintln!(
        "wrote {out}: {} messages on {} topics; expected values in {expected}",
        summary.message_count,
        summary.topics.len()
    );
    Ok(())
}
