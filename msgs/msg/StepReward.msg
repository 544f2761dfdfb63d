# Immediate reward of the stability indicator (paper Eq. 30) for one control
# step; header.stamp equals the stamp of the sensor sample it was computed from.
std_msgs/Header header

uint32 episode
uint32 step

float64 r_height
float64 r_acc
float64 r_distance
# r = r_height + r_acc + r_distance
float64 r

# Torso accelerometer X (forward) and Y (left) in NAO units (70 = 9.8 m/s^2),
# after the fall-rule low-pass filter.
float64 acc_x
float64 acc_y

# The robot is falling: the episode ends at this step.
bool fell
# "", "acc_x", "acc_y", "height" or "tilt".
string fall_reason
