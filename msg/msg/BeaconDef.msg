# An artificial beacon: its world-line, its clock and the delays its signal
# carries. It is SourceDef.beacon when SourceDef.kind is KIND_BEACON.
#
# Coordinate time t: TDB seconds since SourceSet.time_origin_mjd (a set with
# beacons must give it, with time_scale TDB). Positions and velocities: ICRS
# axes, metres and metres per second.
#
# ROS 2 messages have no unions: `worldline` says which group of fields
# below describes the world-line, and the fields of the other groups are
# zero (a reader ignores them).

uint8 WORLDLINE_KEPLER = 0
uint8 WORLDLINE_EARTH_SITE = 1
uint8 WORLDLINE_INERTIAL = 2
uint8 WORLDLINE_SPK = 3
uint8 worldline

# -- WORLDLINE_KEPLER: mean Keplerian elements about a central body,
# two-body motion plus the secular J2 drift, and a clock on that orbit.
# The central body: its NAIF id in the ephemeris (399 Earth, 301 Moon,
# 4 Mars system barycentre, 10 Sun) and the constants the orbit is
# propagated with (GM, m^3/s^2; J2, unnormalised; equatorial radius, m).
int32 central_naif_id
float64 central_gm_m3_s2
float64 central_j2
float64 central_radius_m
# Semi-major axis, m; eccentricity in [0, 1); angles, rad (inclination to
# the ICRS equator, right ascension of the ascending node, argument of
# periapsis, mean anomaly at the epoch).
float64 a_m
float64 e
float64 i_rad
float64 raan_rad
float64 argp_rad
float64 mean_anomaly_rad
# Epoch of the elements: TDB seconds since J2000 (2000-01-01 12:00:00 TDB).
DoubleDouble elements_epoch_tdb_s

# -- WORLDLINE_EARTH_SITE: a point fixed on the rotating Earth (a ground
# station), Earth-fixed (ITRF) position, m.
float64[3] site_ecef_m

# -- WORLDLINE_INERTIAL: uniform motion relative to the solar-system
# barycentre (a distant test beacon): position at t = 0, m, and velocity.
DoubleDouble[3] position_m
float64[3] velocity_m_s

# -- WORLDLINE_SPK: a segment of an SPK kernel, by its target's NAIF id. The
# kernel itself is not in the message: a reader loads it (pulsar-nav:
# through the sources.* parameters).
int32 spk_naif_id

# -- The clock: pulse k leaves when the beacon's clock reads k * period_s.
# The clock reads clock_offset_s (s) at coordinate time clock_epoch_s and
# runs at (1 + clock_rate) times the beacon's proper time.
float64 period_s
DoubleDouble clock_epoch_s
DoubleDouble clock_offset_s
float64 clock_rate

# -- The delays in the light time from the beacon to the receiver: none
# (flat spacetime) or the Shapiro delays of the Sun, the Earth and the Moon.
uint8 DELAYS_NONE = 0
uint8 DELAYS_CISLUNAR = 1
uint8 delays
