# The true state of a simulated receiver, for checking fixes.

std_msgs/Header header

# The receiver clock reading at which the state holds.
ClockReading epoch

# Coordinate time t of the event.
CoordinateTime t

# Position, m, ICRS axes, frame origin.
float64 x
float64 y
float64 z

# Velocity, m/s, ICRS axes.
float64 vx
float64 vy
float64 vz
