//! NAOqi's StandInit posture (ALRobotPosture), the pose every episode starts from.
//!
//! Values as used by softbankrobotics-research/qibullet (`robot_posture.py`, NaoPosture), see
//! `shared/nao_model.md`. Joints not listed are at 0 rad. This is a posture, not robot geometry,
//! so it lives here rather than in the URDF.

pub const STAND_INIT: &[(&str, f64)] = &[
    ("LShoulderPitch", 1.40),
    ("RShoulderPitch", 1.40),
    ("LShoulderRoll", 0.30),
    ("RShoulderRoll", -0.30),
    ("LElbowYaw", -1.39),
    ("RElbowYaw", 1.39),
    ("LElbowRoll", -1.01),
    ("RElbowRoll", 1.01),
    ("LHand", 0.25),
    ("RHand", 0.25),
    ("LHipPitch", -0.45),
    ("RHipPitch", -0.45),
    ("LKneePitch", 0.70),
    ("RKneePitch", 0.70),
    ("LAnklePitch", -0.35),
    ("RAnklePitch", -0.35),
];

/// StandInit angle of a joint by name (0 for joints the table does not list).
pub fn stand_init(joint: &str) -> f64 {
    STAND_INIT.iter().find(|(n, _)| *n == joint).map_or(0.0, |(_, q)| *q)
}
