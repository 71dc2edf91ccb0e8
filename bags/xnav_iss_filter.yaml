# The orbit filter on bags/xnav_iss.mcap (one TOA per 60-s dwell, five
# X-ray navigation pulsars, 6 h): its initial state is the bag's first
# truth sample (clock 30.0014 s) offset by (+6, -8, 0) km and
# (0, +0.6, -0.8) m/s, one sigma 10 km / sqrt(3) and 1 m/s / sqrt(3) per
# axis; tests/filter_bag.rs checks these numbers against the bag.
pulsar_nav:
  ros__parameters:
    solver:
      method: filter
      fix_interval_s: 60.0
    filter:
      process_model: orbit
      initial:
        clock_s: 30.001402611373337
        time_s: 30.001402706235503
        position_m: [-108487173848.42612, -97596542262.51239, -42280629905.31971]
        velocity_mps: [17775.921931513298, -15627.554604331135, -2496.955164449654]
        sigma_time_s: 1.0e-6
        sigma_position_m: 5773.5
        sigma_velocity_mps: 0.57735
        sigma_clock_rate: 1.0e-10
