# The `simulate` preset lunar (src/sim/beacons.rs): four beacons in
# elliptical lunar frozen orbits (a = 6142 km, e = 0.6, i = 57.8 deg,
# apolune over the south pole, nodes 90 deg apart) about the ephemeris'
# Moon, pulsing at 1 kHz of their proper time; t = 0 at TDB MJD 60800.
pulsar_nav:
  ros__parameters:
    sources:
      names: [LUNA-1, LUNA-2, LUNA-3, LUNA-4]
      period_s: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3]
      direction_frame: [beacon]
      beacon_orbit: [moon, moon, moon, moon]
      # a_m, e, i_deg, raan_deg, argp_deg, mean_anomaly_deg at time_origin_mjd
      beacon_elements: [
        6142000.0, 0.6, 57.8, 0.0, 90.0, 180.0,
        6142000.0, 0.6, 57.8, 90.0, 90.0, 210.0,
        6142000.0, 0.6, 57.8, 180.0, 90.0, 240.0,
        6142000.0, 0.6, 57.8, 270.0, 90.0, 270.0]
      beacon_clock: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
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
