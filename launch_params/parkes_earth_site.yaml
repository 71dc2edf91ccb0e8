# The paper's Earth case with the earth-site navigation filter: the paper's
# four pulsars received at Parkes, the receiver fixed on the rotating
# Earth. The filter estimates the site and the geocentre's two-body orbit
# about the Sun; the Earth's rotation (filter.earth.*) is known. It starts
# from the first OK fix of a trailing 600-s, degree-2 window (an hour's
# window fails its chi-square test: the rotating site is no parabola over
# it) and from the site's surveyed position. The rotation defaults are the
# simulator's Earth (ERA of J2000 at t = 0, about the ICRS z axis): set
# filter.earth.rotation_angle_rad and filter.earth.pole for real data.
pulsar_nav:
  ros__parameters:
    sources:
      names: [J1730-2304, J2322+2057, B0021-72N, B1937+21]
      period_s: [8.123e-3, 4.808e-3, 3.054e-3, 1.558e-3]
      direction_frame: [ecliptic]
      lon_deg: [263.19, 0.14, 311.27, 301.97]
      lat_deg: [0.19, 22.88, -62.35, 42.30]
    solver:
      method: filter
      window_s: 600.0
      degree: 2
      fix_interval_s: 600.0
      origin: absolute
    filter:
      process_model: earth-site
      step_s: 60.0
      initial:
        from: window_fix
        # Parkes (WGS84 -32.998 deg, 148.263 deg, 415 m), Earth-fixed, m.
        site_m: [-4554227.475, 2816812.658, -3453998.628]
        sigma_site_m: 1000.0
        sigma_clock_rate: 1.0e-10
      noise:
        acceleration_psd: 1.0e-18
        clock_phase_psd: 0.0
        clock_rate_psd: 0.0
      nis:
        # Hundreds of arrivals per fix: a per-arrival false-alarm rate of
        # 1e-6 keeps false rejections rare.
        alpha: 1.0e-6
    frame_id: icrs
    child_frame_id: receiver
