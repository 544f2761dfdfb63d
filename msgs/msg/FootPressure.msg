# The four force-sensitive resistors under each NAO foot, as NAOqi names them
# (FrontLeft, FrontRight, RearLeft, RearRight), in newtons, plus per-foot totals
# and contact flags. Published by nao_sim every control step.
std_msgs/Header header

# Order: FrontLeft, FrontRight, RearLeft, RearRight (LFoot/FSR/* and RFoot/FSR/*).
float64[4] left_fsr
float64[4] right_fsr

float64 left_total
float64 right_total

# Foot touches the ground: its total normal force exceeds contact_threshold (N).
bool left_contact
bool right_contact

# Centre of pressure of each foot in its sole frame (m); 0 when not in contact.
float64 left_cop_x
float64 left_cop_y
float64 right_cop_x
float64 right_cop_y
