# Simulator ground truth that a real NAO cannot measure (the paper used the
# Webots supervisor for it). Frame "world"; the slope plane passes through the
# origin and rises along +x for a positive slope.
std_msgs/Header header

# Torso (base_link) pose in the world frame.
geometry_msgs/Pose torso_pose

# Whole-body centre of mass in the world frame (m).
geometry_msgs/Point com

# Centre-of-mass height measured along the slope normal (m): H of Eq. 30.
float64 com_height

# Distance walked along the slope direction since the episode started (m): S of Eq. 30.
float64 distance

# Torso tilt from the slope normal (rad) and torso yaw about the slope normal (rad).
float64 tilt
float64 yaw

# Ground slope of this episode (rad, positive = uphill along +x).
float64 slope
