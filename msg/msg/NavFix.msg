# One navigation fix: the receiver's event in the frame's coordinates, with
# its covariance, dilutions of precision, fit quality and per-source residuals.

uint8 OK = 0
uint8 DEGRADED = 1
uint8 INVALID = 2

# Where (t, x, y, z) have their origin.
# ORIGIN_ABSOLUTE: the timing model's (absolute pulse numbers): the solar-system
#   barycentre, t counted from the SourceSet's time origin; header.frame_id is
#   the frame_id parameter (default "icrs").
# ORIGIN_FIRST_RECEPTION: the receiver's own first reception event, at receiver
#   clock reading origin_clock (counted pulses: the paper's self-positioning);
#   header.frame_id is the relative_frame_id parameter, never "icrs".
uint8 ORIGIN_ABSOLUTE = 0
uint8 ORIGIN_FIRST_RECEPTION = 1

std_msgs/Header header

# The receiver clock reading at which the fix holds (exact to 1 as).
ClockReading epoch

# ORIGIN_ABSOLUTE or ORIGIN_FIRST_RECEPTION, and for the latter the clock
# reading of the first reception (zero for absolute fixes).
uint8 origin
ClockReading origin_clock

# Coordinate time t of the event, seconds (sub-ns survives).
CoordinateTime t

# Position of the event, m, ICRS axes, frame origin.
float64 x
float64 y
float64 z

# Velocity, m/s, ICRS axes.
float64 vx
float64 vy
float64 vz

# Covariance of (ct, x, y, z), 4x4 row-major, m^2.
float64[16] covariance

# Dilutions of precision (geometric, position, time).
float64 gdop
float64 pdop
float64 tdop

# Chi-square of the fit and its degrees of freedom.
float64 chi2
uint32 dof

# Receiver clock rate offset |u|/c - 1 (dimensionless).
float64 clock_rate

# OK, DEGRADED or INVALID; status_reason says why when not OK.
uint8 status
string status_reason

# One entry per source of the frame.
SourceResidual[] sources
