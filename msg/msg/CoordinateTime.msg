# A value of the frame's coordinate time t, seconds since the frame's time
# origin (see SourceSet.time_origin_mjd): t = sec + frac, with 0 <= frac < 1.
# The float64 fraction resolves ~1e-16 s, so sub-nanosecond values survive
# at any epoch.

int64 sec
float64 frac
