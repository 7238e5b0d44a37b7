# A chunk of the drive amplifier's sample stream, played in order at sample_rate.
# Consecutive chunks form one contiguous stream: the first sample of a chunk follows the
# last sample of the previous one by 1/sample_rate.

# stamp: the time of the first sample; frame_id: the axis' piezo plate (e.g. "piezo").
std_msgs/Header header

# Rate at which the samples are played, in Hz (> 0); the same for every chunk of a stream.
float64 sample_rate

# Voltages applied to the piezo plate, in V, one per 1/sample_rate.
float64[] samples

# True on the last chunk of a burst: after its last sample the amplifier holds that value
# until the next chunk arrives (no underrun is counted meanwhile).
bool end_of_burst
