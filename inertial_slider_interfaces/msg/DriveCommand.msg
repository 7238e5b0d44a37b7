# A parametric drive command: the waveform is described by its shape and times, and the
# receiver generates the samples itself, so that a driver sends tens of messages per second
# instead of the full sample stream.

# stamp: when the command takes effect (zero: at once); frame_id: the axis it drives.
std_msgs/Header header

# Waveform of one period: linear | quadratic | cubic | exponential.
string shape

# Peak voltage of the period, in V (>= 0).
float64 amplitude

# Duration of the slow (stick) ramp from 0 to amplitude, in s (> 0).
float64 rise_time

# Duration of the fast (slip) drop from amplitude back to 0, in s (> 0).
float64 drop_time

# Pause at 0 V after the drop before the next period, in s (>= 0).
float64 delay_time

# Number of periods to run; the sign gives the direction (+ moves towards positive x,
# - towards negative x); 0 stops the drive at the end of the running period.
int64 periods

# True: repeat periods without end, in the direction of the sign of periods (its magnitude
# is then ignored), until the next command; false: run |periods| periods, then hold 0 V.
# periods = 0 stops in both cases.
bool continuous
