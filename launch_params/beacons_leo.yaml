# The `simulate` preset beacons-leo (src/sim/beacons.rs): six beacons in
# medium Earth orbits (a = 26 560 km, e = 0.01, i = 55 deg, Walker 6/6/1)
# about the ephemeris' Earth, pulsing at 1 kHz of their proper time;
# t = 0 at TDB MJD 60800. The receiver (a LEO spacecraft) is not a
# parameter: it is what the navigator finds.
pulsar_nav:
  ros__parameters:
    sources:
      names: [MEO-1, MEO-2, MEO-3, MEO-4, MEO-5, MEO-6]
      period_s: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3]
      direction_frame: [beacon]
      beacon_orbit: [earth, earth, earth, earth, earth, earth]
      # a_m, e, i_deg, raan_deg, argp_deg, mean_anomaly_deg at time_origin_mjd
      beacon_elements: [
        26560000.0, 0.01, 55.0, 0.0, 0.0, 0.0,
        26560000.0, 0.01, 55.0, 60.0, 0.0, 60.0,
        26560000.0, 0.01, 55.0, 120.0, 0.0, 120.0,
        26560000.0, 0.01, 55.0, 180.0, 0.0, 180.0,
        26560000.0, 0.01, 55.0, 240.0, 0.0, 240.0,
        26560000.0, 0.01, 55.0, 300.0, 0.0, 300.0]
      beacon_clock: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      time_origin_mjd: "60800"
    solver:
      method: window
      window_s: 10.0
      degree: 4
      alignment: trailing
      fix_interval_s: 10.0
      default_sigma_s: 1.0e-9
      origin: absolute
      fault_exclusion: true
    input:
      # Arrivals after a gap in which every beacon was occulted are far
      # ahead of the last one: allow a day.
      max_lead_s: 86400.0
