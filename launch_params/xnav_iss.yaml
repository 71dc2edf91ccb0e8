# The X-ray navigation pulsars of the `xnav-iss` simulator scenario
# (src/sim/xnav.rs): J0218+4232, B1821-24, J0030+0451, J0437-4715, B1937+21.
# The first four are SEXTANT's (NICER on the ISS, November 2017);
# `pulsar-nav simulate --scenario xnav-sextant` observes them in turn,
# 78 TOAs in 2.2 days (33, 30, 13, 2), sigma drawn in [1, 5] us.
#
# Source of every value: the ATNF Pulsar Catalogue (Manchester et al. 2005,
# AJ 129, 1993), psrcat.db "#CATALOGUE 1.59" as packaged by
# github.com/kernsuite-debian/psrcat (tag 1.59-1). Constant frequencies
# (F1 left out, as everywhere in the simulator).
#   J0218+4232  RAJ 02:18:06.358569  DECJ +42:32:17.37515  P0 0.00232309053151224 s
#   B1821-24    (J1824-2452A) RAJ 18:24:32.00788 DECJ -24:52:10.834 F0 327.40559048006 Hz
#   J0030+0451  ELONG 8.910354709 ELAT 1.4456968 (ecliptic)  F0 205.530699110769 Hz
#   J0437-4715  RAJ 04:37:15.8961737 DECJ -47:15:09.110714  F0 173.6879458121843 Hz
#   B1937+21    (J1939+2134) RAJ 19:39:38.561224 DECJ +21:34:59.12570 P0 0.00155780656108493 s
# F0 of J0218+4232 and B1937+21 is 1/P0 (computed, 17 digits); RA/Dec are
# converted to degrees (computed with exact decimal arithmetic).
pulsar_nav:
  ros__parameters:
    sources:
      names: [J0218+4232, B1821-24, J0030+0451, J0437-4715, B1937+21]
      f0_hz: ["430.46105454574755", "327.40559048006", "205.530699110769", "173.6879458121843", "641.92822458235945"]
      direction_frame: [equatorial, equatorial, ecliptic, equatorial, equatorial]
      lon_deg: [34.5264940375, 276.133366166666667, 8.910354709, 69.3162340570833333, 294.910671766666667]
      lat_deg: [42.5381597638888889, -24.8696761111111111, 1.4456968, -47.2525307538888889, 21.5830904722222222]
