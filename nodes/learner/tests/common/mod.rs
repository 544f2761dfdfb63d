//! A toy closed loop for the learner tests: joints follow the commands through a
//! first-order lag, the torso pitch follows the ankles, the feet touch the ground
//! when their hip is behind StandInit, and the reward prefers one posture. Cheap,
//! deterministic and dependent on θ, so eNAC has something to learn.
#![allow(dead_code)]

use toddler_learner::{Command, Learner, PolicyDecision, SensorInput};

pub const STAND: [f64; 12] = [0.0, 0.0, -0.45, 0.70, -0.35, 0.0, 0.0, 0.0, -0.45, 0.70, -0.35, 0.0];

pub struct ToyRobot {
    q: [f64; 12],
    /// Every reward is multiplied by this.
    pub reward_scale: f64,
}

impl ToyRobot {
    pub fn new(reward_scale: f64) -> Self {
        Self { q: STAND, reward_scale }
    }

    pub fn reset(&mut self) {
        self.q = STAND;
    }

    pub fn sensors(&self) -> SensorInput {
        let q = &self.q;
        SensorInput {
            hip_pitch: [q[2], q[8]],
            knee_pitch: [q[3], q[9]],
            ankle_pitch: [q[4], q[10]],
            torso_pitch: 0.8 * ((q[4] + q[10]) / 2.0 - STAND[4]) + 0.1,
            contact: [q[2] >= STAND[2] - 0.02, q[8] >= STAND[8] - 0.02],
        }
    }

    /// Applies one command for 10 ms and returns the reward of that step.
    pub fn step(&mut self, cmd: &Command) -> f64 {
        for (q, c) in self.q.iter_mut().zip(&cmd.positions) {
            *q += 0.3 * (c - *q);
        }
        let s = self.sensors();
        let knee = (s.knee_pitch[0] + s.knee_pitch[1]) / 2.0 - 0.78;
        let ankle = (s.ankle_pitch[0] + s.ankle_pitch[1]) / 2.0 + 0.39;
        self.reward_scale * (5.0 - 30.0 * knee * knee - 30.0 * ankle * ankle - 2.0 * s.torso_pitch * s.torso_pitch)
    }
}

/// One episode of `steps` control steps.
pub fn run_episode(learner: &mut Learner, robot: &mut ToyRobot, index: u32, steps: usize) -> PolicyDecision {
    robot.reset();
    learner.begin_episode(index);
    for _ in 0..steps {
        let (cmd, _) = learner.on_sensors(&robot.sensors());
        learner.on_reward(robot.step(&cmd));
    }
    learner.end_episode()
}

/// `n` episodes starting at index `first`.
pub fn run(learner: &mut Learner, robot: &mut ToyRobot, first: u32, n: u32, steps: usize) -> Vec<PolicyDecision> {
    (first..first + n)
        .map(|i| run_episode(learner, robot, i, steps))
        .collect()
}
