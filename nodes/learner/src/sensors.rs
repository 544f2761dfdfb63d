//! From the simulator's messages to the learner's [`SensorInput`].

use crate::SensorInput;
use toddler_msgs::FootPressure;
use toddler_msgs::ros::{Imu, JointState, Quaternion};

/// The pitch joints the sensor neurons read, by URDF/NAOqi name, left then right.
pub const HIP_PITCH: [&str; 2] = ["LHipPitch", "RHipPitch"];
pub const KNEE_PITCH: [&str; 2] = ["LKneePitch", "RKneePitch"];
pub const ANKLE_PITCH: [&str; 2] = ["LAnklePitch", "RAnklePitch"];

/// Torso pitch (rad) from its world orientation (x forward, y left, z up): the
/// Z-Y-X Euler pitch asin(2(w·y − z·x)), i.e. the rotation about +y after the yaw
/// is taken out. + = leaning forward: a positive rotation about +y turns the
/// torso's z axis towards +x (R_y(θ)·ẑ = (sin θ, 0, cos θ)), which is also the
/// sign of NAOqi's AngleY.
pub fn torso_pitch(q: &Quaternion) -> f64 {
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if n.is_nan() || n == 0.0 {
        return 0.0; // no orientation: no lean
    }
    (2.0 * (q.w * q.y - q.z * q.x) / (n * n)).clamp(-1.0, 1.0).asin()
}

fn position(js: &JointState, name: &str) -> Result<f64, String> {
    let i = js
        .name
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| format!("joint_states has no joint {name:?}"))?;
    js.position.get(i).copied().ok_or_else(|| {
        format!(
            "joint_states names {} joints but has {} positions",
            js.name.len(),
            js.position.len()
        )
    })
}

/// The learner's view of one joined sample. An error names what is missing.
pub fn sensor_input(js: &JointState, imu: &Imu, feet: &FootPressure) -> Result<SensorInput, String> {
    let pair =
        |names: [&str; 2]| -> Result<[f64; 2], String> { Ok([position(js, names[0])?, position(js, names[1])?]) };
    Ok(SensorInput {
        hip_pitch: pair(HIP_PITCH)?,
        knee_pitch: pair(KNEE_PITCH)?,
        ankle_pitch: pair(ANKLE_PITCH)?,
        torso_pitch: torso_pitch(&imu.orientation),
        contact: [feet.left_contact, feet.right_contact],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotation by `angle` about the unit `axis`.
    fn quat(axis: [f64; 3], angle: f64) -> Quaternion {
        let (s, c) = (angle / 2.0).sin_cos();
        Quaternion {
            x: axis[0] * s,
            y: axis[1] * s,
            z: axis[2] * s,
            w: c,
        }
    }

    /// Hamilton product a·b (rotate by b, then by a).
    fn mul(a: &Quaternion, b: &Quaternion) -> Quaternion {
        Quaternion {
            w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        }
    }

    /// The torso's z axis in the world for orientation q.
    fn z_axis(q: &Quaternion) -> [f64; 3] {
        [
            2.0 * (q.x * q.z + q.w * q.y),
            2.0 * (q.y * q.z - q.w * q.x),
            1.0 - 2.0 * (q.x * q.x + q.y * q.y),
        ]
    }

    #[test]
    fn forward_lean_is_positive_pitch() {
        let q = quat([0.0, 1.0, 0.0], 0.2);
        assert!(z_axis(&q)[0] > 0.0, "+y rotation tips the torso's z axis forward (+x)");
        assert!((torso_pitch(&q) - 0.2).abs() < 1e-12);
        assert!((torso_pitch(&quat([0.0, 1.0, 0.0], -0.3)) + 0.3).abs() < 1e-12);
        assert_eq!(torso_pitch(&Quaternion::identity()), 0.0);
    }

    #[test]
    fn pitch_ignores_yaw_and_scale() {
        // Heading 1 rad to the left, then leaning forward by 0.15 rad about the
        // torso's own y axis: still a forward lean of 0.15.
        let q = mul(&quat([0.0, 0.0, 1.0], 1.0), &quat([0.0, 1.0, 0.0], 0.15));
        assert!((torso_pitch(&q) - 0.15).abs() < 1e-12);
        let scaled = Quaternion {
            x: 2.0 * q.x,
            y: 2.0 * q.y,
            z: 2.0 * q.z,
            w: 2.0 * q.w,
        };
        assert!((torso_pitch(&scaled) - 0.15).abs() < 1e-12);
        // A pure roll is no pitch.
        assert!(torso_pitch(&quat([1.0, 0.0, 0.0], 0.4)).abs() < 1e-12);
    }

    fn joints() -> JointState {
        // 26 URDF joints in an order unlike the learner's.
        let names = [
            "HeadYaw",
            "HeadPitch",
            "RHipYawPitch",
            "RHipRoll",
            "RHipPitch",
            "RKneePitch",
            "RAnklePitch",
            "RAnkleRoll",
            "LHipYawPitch",
            "LHipRoll",
            "LHipPitch",
            "LKneePitch",
            "LAnklePitch",
            "LAnkleRoll",
            "LShoulderPitch",
            "LShoulderRoll",
            "LElbowYaw",
            "LElbowRoll",
            "LWristYaw",
            "LHand",
            "RShoulderPitch",
            "RShoulderRoll",
            "RElbowYaw",
            "RElbowRoll",
            "RWristYaw",
            "RHand",
        ];
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: (0..names.len()).map(|i| i as f64 / 10.0).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn joints_are_found_by_name_and_contacts_copied() {
        let imu = Imu {
            orientation: quat([0.0, 1.0, 0.0], 0.1),
            ..Default::default()
        };
        let feet = FootPressure {
            left_contact: true,
            right_contact: false,
            ..Default::default()
        };
        let s = sensor_input(&joints(), &imu, &feet).unwrap();
        assert_eq!(s.hip_pitch, [1.0, 0.4]);
        assert_eq!(s.knee_pitch, [1.1, 0.5]);
        assert_eq!(s.ankle_pitch, [1.2, 0.6]);
        assert!((s.torso_pitch - 0.1).abs() < 1e-12);
        assert_eq!(s.contact, [true, false]);
    }

    #[test]
    fn missing_joint_or_position_is_an_error() {
        let mut js = joints();
        js.name.retain(|n| n != "RKneePitch");
        js.position.pop();
        let e = sensor_input(&js, &Imu::default(), &FootPressure::default()).unwrap_err();
        assert!(e.contains("RKneePitch"), "{e}");
        let mut js = joints();
        js.position.truncate(5);
        let e = sensor_input(&js, &Imu::default(), &FootPressure::default()).unwrap_err();
        assert!(e.contains("positions"), "{e}");
    }
}
