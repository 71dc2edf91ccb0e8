# The null frame that the arrivals and fixes of a bag refer to, so that a bag
# is self-describing. Published once (latched / transient local).

std_msgs/Header header

# MJD (decimal text, exact) of the receiver clock's zero, and the clock's time
# scale (e.g. TT, TAI, UTC); empty when unknown (e.g. a simulated clock).
string clock_epoch_mjd
string clock_timescale

# MJD (decimal text) of coordinate time t = 0 and its scale (e.g. TCB);
# empty when the origin is arbitrary.
string time_origin_mjd
string time_scale

# The propagation model under which the pulse numbers were assigned: "flat"
# (no gravitational delay), "sun" (the Sun's Shapiro delay, tempo2/PINT
# convention) or "planets" (the Sun, Jupiter, Saturn, Venus, Uranus and
# Neptune). Solvers apply it unless told otherwise; empty (older bags) means
# "flat".
string propagation_model

SourceDef[] sources
