# One source of the null frame: a pulsar (spin model and sky direction) or
# an artificial beacon (world-line and clock, in `beacon`).

uint8 KIND_PULSAR = 0
uint8 KIND_BEACON = 1

# Source name, e.g. J0437-4715; PulseArrival.source_id refers to it.
string name

# KIND_PULSAR or KIND_BEACON.
uint8 kind

# Pulse frequency at the spin epoch, Hz: as decimal text (all digits of a
# .par F0, up to 25 significant, survive) and as float64 for convenience.
# Readers that need full precision parse f0_hz_text. For a beacon,
# f0_hz_text is empty and f0_hz is 1 / beacon[0].period_s.
string f0_hz_text
float64 f0_hz

# Frequency derivative, Hz/s (0 for a beacon).
float64 f1_hz_per_s

# Unit vector from the frame origin towards the source, ICRS axes (for a
# beacon: its nominal direction, towards its position at t = 0).
float64[3] direction_icrs

# Spin epoch (pulse number 0, phase 0) as frame coordinate time, and as the
# MJD text it came from (empty when not from a .par file, and for a beacon).
CoordinateTime pepoch
string pepoch_mjd

# The beacon: exactly one element when kind is KIND_BEACON, none for a
# pulsar. A bounded sequence is how a ROS 2 message says "optional": a
# fixed BeaconDef field would give every pulsar a meaningless zero
# world-line (and ~200 bytes of zeros on the wire).
BeaconDef[<=1] beacon
