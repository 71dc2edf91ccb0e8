# One source of the null frame: name, spin model and sky direction.

# Source name, e.g. J0437-4715; PulseArrival.source_id refers to it.
string name

# Pulse frequency at the spin epoch, Hz: as decimal text (all digits of a
# .par F0, up to 25 significant, survive) and as float64 for convenience.
# Readers that need full precision parse f0_hz_text.
string f0_hz_text
float64 f0_hz

# Frequency derivative, Hz/s (0 for an ideal beacon).
float64 f1_hz_per_s

# Unit vector from the frame origin towards the source, ICRS axes.
float64[3] direction_icrs

# Spin epoch (pulse number 0, phase 0) as frame coordinate time, and as the
# MJD text it came from (empty when not from a .par file).
CoordinateTime pepoch
string pepoch_mjd
