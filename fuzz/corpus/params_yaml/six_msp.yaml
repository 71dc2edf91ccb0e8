# The paper's quartet plus J0437-4715 and J1012+5307 (the six pulsars of the
# shared PINT data set): GDOP 1.44, PDOP 1.36. The first four directions are
# ecliptic (ELONG/ELAT), the last two equatorial (RA/Dec in degrees:
# 04:37:15.9 -47:15:09 and 10:12:33.4 +53:07:02).
pulsar_nav:
  ros__parameters:
    sources:
      names: [J1730-2304, J2322+2057, B0021-72N, B1937+21, J0437-4715, J1012+5307]
      period_s: [8.123e-3, 4.808e-3, 3.054e-3, 1.558e-3, 5.757e-3, 5.256e-3]
      direction_frame: [ecliptic, ecliptic, ecliptic, ecliptic, equatorial, equatorial]
      lon_deg: [263.19, 0.14, 311.27, 301.97, 69.31625, 153.13916666666667]
      lat_deg: [0.19, 22.88, -62.35, 42.30, -47.2525, 53.11722222222222]
    solver:
      method: window
      window_s: 20.0
      degree: 2
      alignment: trailing
      fix_interval_s: 1.0
      fault_exclusion: true
