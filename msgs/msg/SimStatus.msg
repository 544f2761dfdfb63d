# Counters of the simulator's command filter: a bad command never reaches the physics.
std_msgs/Header header

uint64 physics_steps
uint64 commands_applied
uint64 rejected_non_finite
uint64 rejected_unknown_joint
uint64 rejected_length_mismatch
uint64 rejected_duplicate_joint
uint64 rejected_out_of_range
