//! Rigid transforms in f64.
//!
//! The URDF numbers, the forward kinematics and everything the API returns stay in f64; only the
//! Rapier world (f32, glam) sees single precision. Rapier's own `Pose` is f32 and glamx's f64
//! pose needs a feature Rapier does not enable, hence this small type.

use rapier3d::glamx::{DQuat, DVec3};
use rapier3d::math::Pose;

/// A rigid transform `p ↦ rot·p + pos` (child frame expressed in the parent frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub rot: DQuat,
    pub pos: DVec3,
}

impl Frame {
    pub const IDENTITY: Frame = Frame {
        rot: DQuat::IDENTITY,
        pos: DVec3::ZERO,
    };

    pub fn new(pos: DVec3, rot: DQuat) -> Self {
        Frame { rot, pos }
    }

    pub fn from_rotation(rot: DQuat) -> Self {
        Frame { rot, pos: DVec3::ZERO }
    }

    pub fn from_translation(pos: DVec3) -> Self {
        Frame {
            rot: DQuat::IDENTITY,
            pos,
        }
    }

    /// URDF `<origin xyz rpy>`: fixed-axis roll, pitch, yaw, i.e. R = Rz(yaw)·Ry(pitch)·Rx(roll).
    pub fn from_urdf(pose: &urdf_rs::Pose) -> Self {
        let [r, p, y] = pose.rpy.0;
        let rot = DQuat::from_rotation_z(y) * DQuat::from_rotation_y(p) * DQuat::from_rotation_x(r);
        Frame {
            rot,
            pos: DVec3::from_array(pose.xyz.0),
        }
    }

    pub fn inverse(&self) -> Self {
        let rot = self.rot.inverse();
        Frame {
            rot,
            pos: -(rot * self.pos),
        }
    }

    pub fn point(&self, p: DVec3) -> DVec3 {
        self.rot * p + self.pos
    }

    pub fn to_rapier(self) -> Pose {
        Pose::from_parts(self.pos.as_vec3(), self.rot.as_quat())
    }

    pub fn from_rapier(p: &Pose) -> Self {
        Frame {
            rot: p.rotation.as_dquat().normalize(),
            pos: p.translation.as_dvec3(),
        }
    }
}

impl std::ops::Mul for Frame {
    type Output = Frame;
    fn mul(self, rhs: Frame) -> Frame {
        Frame {
            rot: self.rot * rhs.rot,
            pos: self.rot * rhs.pos + self.pos,
        }
    }
}
