//! `toddler_sim` sensors → ROS 2 messages. Every message of one control step
//! carries the same stamp (simulated time), as Foxglove's 3D panel and the
//! learner's exact-time join need.

use std::collections::HashSet;

use toddler_msgs::ros::{
    Header, Imu, JointState, Point, Pose, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3,
};
use toddler_msgs::{FootPressure, GroundTruth};
use toddler_sim::{LinkTransform, Sensors};

fn quat(q: [f64; 4]) -> Quaternion {
    Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}

fn vec3(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

pub fn joint_states(names: &[String], s: &Sensors, stamp: Time) -> JointState {
    JointState {
        header: Header::new(stamp, ""),
        name: names.to_vec(),
        position: s.joints.position.clone(),
        velocity: s.joints.velocity.clone(),
        effort: s.joints.effort.clone(),
    }
}

/// The torso IMU in frame `torso`; covariances unknown (all zero, as
/// sensor_msgs/Imu documents for "unknown").
pub fn imu(s: &Sensors, stamp: Time) -> Imu {
    Imu {
        header: Header::new(stamp, "torso"),
        orientation: quat(s.imu.orientation),
        orientation_covariance: [0.0; 9],
        angular_velocity: vec3(s.imu.angular_velocity),
        angular_velocity_covariance: [0.0; 9],
        linear_acceleration: vec3(s.imu.linear_acceleration),
        linear_acceleration_covariance: [0.0; 9],
    }
}

pub fn foot_pressure(s: &Sensors, stamp: Time) -> FootPressure {
    let [l, r] = &s.feet;
    FootPressure {
        header: Header::new(stamp, ""),
        left_fsr: l.fsr,
        right_fsr: r.fsr,
        left_total: l.total,
        right_total: r.total,
        left_contact: l.contact,
        right_contact: r.contact,
        left_cop_x: l.cop[0],
        left_cop_y: l.cop[1],
        right_cop_x: r.cop[0],
        right_cop_y: r.cop[1],
    }
}

pub fn ground_truth(s: &Sensors, slope: f64, stamp: Time) -> GroundTruth {
    let t = &s.truth;
    GroundTruth {
        header: Header::new(stamp, toddler_sim::WORLD_FRAME),
        torso_pose: Pose {
            position: Point {
                x: t.torso_position[0],
                y: t.torso_position[1],
                z: t.torso_position[2],
            },
            orientation: quat(t.torso_orientation),
        },
        com: Point {
            x: t.com[0],
            y: t.com[1],
            z: t.com[2],
        },
        com_height: t.com_height,
        distance: t.distance,
        tilt: t.tilt,
        yaw: t.yaw,
        slope,
    }
}

fn stamped(t: &LinkTransform, stamp: Time) -> TransformStamped {
    TransformStamped {
        header: Header::new(stamp, t.parent),
        child_frame_id: t.child.to_string(),
        transform: Transform {
            translation: vec3(t.translation),
            rotation: quat(t.rotation),
        },
    }
}

/// Splits the simulator's transforms as robot_state_publisher does: the
/// URDF's fixed joints on `tf_static`, the moving ones (and
/// world → base_link) on `tf` every step. `tf_static` also carries
/// world → ground, which changes only with the slope at a reset.
#[derive(Debug, Clone)]
pub struct TfSplit {
    fixed_children: HashSet<String>,
}

impl TfSplit {
    pub fn from_urdf(urdf: &str) -> Result<Self, String> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| format!("URDF: {e}"))?;
        let fixed_children = robot
            .joints
            .iter()
            .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Fixed))
            .map(|j| j.child.link.clone())
            .collect();
        Ok(TfSplit { fixed_children })
    }

    pub fn dynamic(&self, all: &[LinkTransform], stamp: Time) -> TFMessage {
        TFMessage {
            transforms: all
                .iter()
                .filter(|t| !self.fixed_children.contains(t.child))
                .map(|t| stamped(t, stamp))
                .collect(),
        }
    }

    /// The fixed joints of `all`, then `ground`.
    pub fn fixed(&self, all: &[LinkTransform], ground: &LinkTransform, stamp: Time) -> TFMessage {
        TFMessage {
            transforms: all
                .iter()
                .filter(|t| self.fixed_children.contains(t.child))
                .chain([ground])
                .map(|t| stamped(t, stamp))
                .collect(),
        }
    }
}
