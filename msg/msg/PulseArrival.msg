# One received pulse, as time-tagged by the receiver.
#
# header.stamp: ROS time at which the receiver produced this message (not the
#   precise reception time, which is `clock`); header.frame_id: the receiver.

std_msgs/Header header

# Which source sent the pulse: a SourceDef.name of the bag's SourceSet.
string source_id

# Reception time as read by the receiver clock, exact to 1 as.
ClockReading clock

# The pulse number counted from the source's spin epoch, when the input knows
# it (tempo2 -pn, a beacon that encodes its count, the simulator).
# has_pulse_number false: unknown (pulse_number is then 0 and is ignored),
# and the tracker counts pulses itself.
bool has_pulse_number
int64 pulse_number

# One-sigma timing uncertainty of `clock`, seconds (> 0).
float64 sigma_s
