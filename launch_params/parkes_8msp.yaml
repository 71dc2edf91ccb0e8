# The paper's remark (section 3.2) made concrete: Parkes over 24 h with eight
# millisecond pulsars, a 20° elevation mask, a fix every minute whenever four
# or more are up. The six of six_msp.yaml plus J1017-7156 and J0711-6830,
# far-southern pulsars that stay up over Parkes for most of the day; their
# J2000 RA/Dec (degrees: 10:17:51.32 -71:56:41.6 and 07:11:54.19 -68:30:47.4)
# and periods are from the ATNF Pulsar Catalogue (Manchester et al. 2005).
# The simulator's preset is Scenario::parkes8 (`simulate --scenario
# parkes-8msp`); the site's rotation angle is the simulator's (clock zero at
# J2000).
pulsar_nav:
  ros__parameters:
    sources:
      names: [J1730-2304, J2322+2057, B0021-72N, B1937+21, J0437-4715, J1012+5307, J1017-7156, J0711-6830]
      period_s: [8.123e-3, 4.808e-3, 3.054e-3, 1.558e-3, 5.757e-3, 5.256e-3, 2.338514e-3, 5.490969e-3]
      direction_frame: [ecliptic, ecliptic, ecliptic, ecliptic, equatorial, equatorial, equatorial, equatorial]
      lon_deg: [263.19, 0.14, 311.27, 301.97, 69.31625, 153.13916666666667, 154.46383333333333, 107.97579166666667]
      lat_deg: [0.19, 22.88, -62.35, 42.30, -47.2525, 53.11722222222222, -71.94488888888889, -68.51316666666666]
    solver:
      method: window
      window_s: 120.0
      degree: 2
      alignment: trailing
      fix_interval_s: 60.0
      origin: absolute
      fault_exclusion: true
    visibility:
      elevation_mask_deg: 20.0
      site_lat_deg: -32.998
      site_lon_deg: 148.263
