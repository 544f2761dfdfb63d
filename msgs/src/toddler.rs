//! The project's own messages and services (`msgs/msg`, `msgs/srv`); the
//! meaning of every field is documented in its `.msg` file.

use crate::message::ros_message;
use crate::ros::{Header, Point, Pose, Time};

ros_message! {
    "toddler_msgs/msg/FootPressure" => pub struct FootPressure {
        pub header: Header,
        pub left_fsr: [f64; 4],
        pub right_fsr: [f64; 4],
        pub left_total: f64,
        pub right_total: f64,
        pub left_contact: bool,
        pub right_contact: bool,
        pub left_cop_x: f64,
        pub left_cop_y: f64,
        pub right_cop_x: f64,
        pub right_cop_y: f64,
    }
}

ros_message! {
    "toddler_msgs/msg/GroundTruth" => pub struct GroundTruth {
        pub header: Header,
        pub torso_pose: Pose,
        pub com: Point,
        pub com_height: f64,
        pub distance: f64,
        pub tilt: f64,
        pub yaw: f64,
        pub slope: f64,
    }
}

ros_message! {
    "toddler_msgs/msg/StepReward" => pub struct StepReward {
        pub header: Header,
        pub episode: u32,
        pub step: u32,
        pub r_height: f64,
        pub r_acc: f64,
        pub r_distance: f64,
        pub r: f64,
        pub acc_x: f64,
        pub acc_y: f64,
        pub fell: bool,
        pub fall_reason: String,
    }
}

ros_message! {
    "toddler_msgs/msg/EpisodeSummary" => pub struct EpisodeSummary {
        pub header: Header,
        pub episode: u32,
        pub attempt: u32,
        pub steps: u32,
        pub ar: f64,
        pub discounted_return: f64,
        pub mean_stability: f64,
        pub mean_r_height: f64,
        pub mean_r_distance: f64,
        pub distance: f64,
        pub fell: bool,
        pub fall_reason: String,
        pub rewards: Vec<f64>,
    }
}

ros_message! {
    "toddler_msgs/msg/CpgState" => pub struct CpgState {
        pub header: Header,
        pub episode: u32,
        pub step: u32,
        pub z: [f64; 4],
        pub s: [f64; 4],
        pub y: [f64; 12],
        pub tau: [f64; 12],
        pub x: [f64; 12],
        pub u: [f64; 12],
        pub u_posture: [f64; 2],
        pub offsets: [f64; 10],
    }
}

ros_message! {
    "toddler_msgs/msg/EpisodeEvent" => pub struct EpisodeEvent {
        pub header: Header,
        pub run_id: String,
        pub episode: u32,
        pub attempt: u32,
        pub seed: u64,
        pub phase: u8,
        pub slope: f64,
        pub friction: f64,
        pub max_steps: u32,
        pub end_reason: String,
        pub steps: u32,
    }
}

impl EpisodeEvent {
    pub const PHASE_START: u8 = 0;
    pub const PHASE_END: u8 = 1;
    pub const PHASE_ABORT: u8 = 2;
}

ros_message! {
    "toddler_msgs/msg/PolicyUpdate" => pub struct PolicyUpdate {
        pub header: Header,
        pub episode: u32,
        pub theta: Vec<f64>,
        pub w: Vec<f64>,
        pub delta: Vec<f64>,
        pub ar: f64,
        pub gar: f64,
        pub accepted: bool,
        pub reason: String,
        pub fisher_rank: u32,
        pub fisher_condition: f64,
        pub updates: u32,
        pub consecutive_failures: u32,
        pub converged: bool,
        pub episode_cap_reached: bool,
    }
}

ros_message! {
    "toddler_msgs/msg/SimStatus" => pub struct SimStatus {
        pub header: Header,
        pub physics_steps: u64,
        pub commands_applied: u64,
        pub rejected_non_finite: u64,
        pub rejected_unknown_joint: u64,
        pub rejected_length_mismatch: u64,
        pub rejected_duplicate_joint: u64,
        pub rejected_out_of_range: u64,
    }
}

ros_message! {
    /// Request half of `toddler_msgs/srv/Reset`.
    "toddler_msgs/srv/Reset_Request" => pub struct ResetRequest {
        pub slope: f64,
        pub friction: f64,
        pub seed: u64,
        pub episode: u32,
        pub attempt: u32,
        pub max_steps: u32,
        pub start: Time,
    }
}

ros_message! {
    /// Response half of `toddler_msgs/srv/Reset`.
    "toddler_msgs/srv/Reset_Response" => pub struct ResetResponse {
        pub success: bool,
        pub message: String,
        pub stamp: Time,
        pub com_height: f64,
    }
}
