# A reading of the receiver's clock, exact to one attosecond.
#
# The reading is sec + attos * 1e-18 seconds since the receiver clock's zero
# (see SourceSet.clock_epoch_mjd), with 0 <= attos < 1e18: the split is a
# floor division, so a reading before the zero has sec < 0 and attos >= 0.
# It maps one to one onto pulsar_nav::time::ClockTime (i128 attoseconds):
#   attoseconds = sec * 1000000000000000000 + attos

int64 sec
uint64 attos
