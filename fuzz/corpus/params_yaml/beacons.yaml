# An artificial beacon set for a spacecraft: six transmitters with
# well-spread directions (ICRS unit vectors, normalised on use) and pulse
# frequencies from 1 kHz to 2 MHz, given as decimal text (every digit kept).
# GDOP 1.30 (see launch_params/README.md).
pulsar_nav:
  ros__parameters:
    sources:
      names: [beacon_a, beacon_b, beacon_c, beacon_d, beacon_e, beacon_f]
      f0_hz: ["1000", "2500.5", "10000", "125000", "1000000", "2000000"]
      direction_frame: [icrs]
      direction_icrs: [
         0.90,  0.30,  0.10,
        -0.20,  0.95,  0.20,
         0.10, -0.30,  0.95,
        -0.85, -0.40, -0.10,
         0.30, -0.90, -0.25,
        -0.15,  0.20, -0.95]
    solver:
      method: window
      window_s: 1.0
      degree: 2
      alignment: trailing
      fix_interval_s: 0.1
      default_sigma_s: 1.0e-9
      fault_exclusion: true
