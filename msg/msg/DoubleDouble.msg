# A double-double number: value = hi + lo, with |lo| <= ulp(hi)/2 (lo holds
# the rounding error of hi). About 32 significant digits where one float64
# has 16: a TDB epoch to the attosecond, a position 1e20 m away to the
# micrometre. It is how pulsar-nav keeps such values (pulsar_nav::dd::Dd),
# so they cross the wire bit for bit. A reader that needs only float64
# precision takes hi (or hi + lo).

float64 hi
float64 lo
