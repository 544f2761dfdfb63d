# Internal state of the layered CPG and actor for one control step
# (learner -> bag). Leg order everywhere: left, then right.
std_msgs/Header header

uint32 episode
uint32 step

# Hopf cells (Eq. 1-3), order: left flexor, left extensor, right flexor, right extensor.
float64[4] z
float64[4] s

# Motorneuron states y and outputs tau = G(y) (Eq. 5-8), order per leg:
# hip E, hip F, knee E, knee F, ankle E, ankle F; left leg then right leg.
float64[12] y
float64[12] tau

# Sensor-neuron inputs X (Appendix A), same order as y.
float64[12] x
# Actor outputs U = theta * X + exploration, same order as y.
float64[12] u
# Posture terms U_p1 (knee), U_p2 (ankle), drawn once per episode.
float64[2] u_posture

# Joint position offsets added to StandInit (rad), order per leg:
# hip pitch, knee pitch, ankle pitch, hip roll, ankle roll; left then right.
float64[10] offsets
