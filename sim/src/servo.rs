//! NAO's position servos and joint encoders.
//!
//! Each simulated joint has a Rapier force-based PD motor, `τ = clamp(kp·(q* − q) − kd·q̇, ±effort)`
//! with the URDF effort as the clamp (as NAO's DCM stiffness control: a target plus a torque
//! limit). Targets outside the URDF limits never arrive here: `CommandFilter` rejects them.
//! A joint with `<mimic>` (RHipYawPitch) is driven with its leader's target, as NAOqi drives the
//! single HipYawPitch motor from LHipYawPitch; its own commanded value is stored but unused.
//! With `SimConfig::mimic_constraint` the follower has no motor at all (a DoF coupling moves it)
//! and reports 0 effort.

use crate::config::SimConfig;
use crate::frame::Frame;
use crate::layout::Layout;
use crate::model::Model;
use crate::sensors::{JointSensors, link_pose};
use crate::world::World;
use rapier3d::glamx::DVec3;

pub struct Servos {
    /// URDF indices of the revolute joints, in file order (the API's joint order).
    pub actuated: Vec<usize>,
    /// Per actuated joint: index (into `actuated`) of the joint whose target drives it.
    leader: Vec<usize>,
    /// Per actuated joint, rad.
    pub targets: Vec<f64>,
}

impl Servos {
    pub fn new(model: &Model, pose: &[f64]) -> Servos {
        let actuated: Vec<usize> = (0..model.joints.len())
            .filter(|&j| model.joints[j].revolute.is_some())
            .collect();
        let pos = |j: usize| actuated.iter().position(|&a| a == j).expect("mimic leader is revolute");
        let leader = actuated
            .iter()
            .enumerate()
            .map(|(i, &j)| model.joints[j].mimic.map_or(i, pos))
            .collect();
        let targets = actuated.iter().map(|&j| pose[j]).collect();
        Servos {
            actuated,
            leader,
            targets,
        }
    }

    pub fn target(&self, i: usize) -> f64 {
        self.targets[self.leader[i]]
    }

    /// Hands the current targets to the motors, and arms the URDF limit of each joint only while
    /// its angle (`last`, the latest sample) is within `cfg.limit_margin` of it: Rapier adds a
    /// constraint row per armed limit every step, active or not, and a far limit cannot be
    /// reached within one control period.
    pub fn apply(&self, world: &mut World, model: &Model, cfg: &SimConfig, last: &JointSensors) {
        for (i, &j) in self.actuated.iter().enumerate() {
            world.set_target(j, self.target(i), cfg);
            let rev = model.joints[j].revolute.expect("actuated joints are revolute");
            let q = last.position[i];
            world.arm_limit(j, q - rev.lower < cfg.limit_margin || rev.upper - q < cfg.limit_margin);
        }
    }

    /// Encoder angles, velocities and servo torques of the actuated joints, plus the angle of
    /// every URDF joint (fixed ones 0) for the transforms.
    pub fn read(
        &self,
        world: &World,
        model: &Model,
        layout: &Layout,
        pose: &[f64],
        cfg: &SimConfig,
    ) -> (JointSensors, Vec<f64>) {
        let mut all = pose.to_vec();
        let n = self.actuated.len();
        let mut s = JointSensors {
            position: vec![0.0; n],
            velocity: vec![0.0; n],
            effort: vec![0.0; n],
        };
        for (i, &ji) in self.actuated.iter().enumerate() {
            if !layout.is_active[ji] {
                s.position[i] = pose[ji];
                continue;
            }
            let j = &model.joints[ji];
            let rev = j.revolute.expect("actuated joints are revolute");
            let joint_frame: Frame = link_pose(world, layout, j.parent) * j.origin;
            let child = link_pose(world, layout, j.child);
            let rel = joint_frame.rot.inverse() * child.rot;
            let q = 2.0 * DVec3::new(rel.x, rel.y, rel.z).dot(rev.axis).atan2(rel.w);
            let q = if q > std::f64::consts::PI {
                q - std::f64::consts::TAU
            } else {
                q
            };
            let bodies = &world.physics.bodies;
            let w = |link: usize| bodies[world.bodies[layout.link_body[link].0]].angvel().as_dvec3();
            let qd = (w(j.child) - w(j.parent)).dot(joint_frame.rot * rev.axis);
            s.position[i] = q;
            s.velocity[i] = qd;
            if !world.motorless[ji] {
                s.effort[i] = (cfg.kp * (self.target(i) - q) - cfg.kd * qd).clamp(-rev.effort, rev.effort);
            }
            all[ji] = q;
        }
        (s, all)
    }
}
