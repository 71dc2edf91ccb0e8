# The paper's four pulsars (Ruggiero, Capolongo & Tartaglia, Table 1):
# periods and ecliptic coordinates as printed. GDOP 189.2, PDOP 162.5: the
# four directions lie near one great circle (see launch_params/README.md).
pulsar_nav:
  ros__parameters:
    sources:
      names: [J1730-2304, J2322+2057, B0021-72N, B1937+21]
      period_s: [8.123e-3, 4.808e-3, 3.054e-3, 1.558e-3]
      direction_frame: [ecliptic]
      lon_deg: [263.19, 0.14, 311.27, 301.97]
      lat_deg: [0.19, 22.88, -62.35, 42.30]
    solver:
      method: window
      window_s: 10.0
      degree: 2
      alignment: trailing
      fix_interval_s: 1.0
      origin: auto
      fault_exclusion: true
    frame_id: icrs
    child_frame_id: receiver
