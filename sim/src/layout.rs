//! How URDF links become Rapier rigid bodies.
//!
//! Links joined by fixed joints or by welded joints (held at StandInit) form one rigid body whose
//! frame is the frame of its topmost link; its mass properties are the links' summed about that
//! frame. Every other revolute joint becomes one multibody joint between two bodies. The layout
//! depends only on the URDF and the configuration, so it is computed once and reused by every
//! reset.

use crate::frame::Frame;
use crate::model::{Inertial, Model};
use rapier3d::glamx::{DMat3, DVec3};

#[derive(Clone, Debug)]
pub struct BodyLayout {
    /// The link whose frame is the body frame.
    pub root_link: usize,
    /// Mass properties in the body frame (`None` if no link of the body has mass).
    pub inertial: Option<Inertial>,
}

#[derive(Clone, Debug)]
pub struct Layout {
    pub bodies: Vec<BodyLayout>,
    /// For every link: its body and its pose in the body frame.
    pub link_body: Vec<(usize, Frame)>,
    /// Joints simulated as multibody joints, parents before children.
    pub active_joints: Vec<usize>,
    /// For every joint: simulated (true) or rigid (fixed or welded).
    pub is_active: Vec<bool>,
}

impl Layout {
    /// `welded[j]`: revolute joint `j` is held at `pose[j]`.
    pub fn new(model: &Model, welded: &[bool], pose: &[f64]) -> Layout {
        let n = model.links.len();
        let is_active: Vec<bool> = model
            .joints
            .iter()
            .enumerate()
            .map(|(j, jt)| jt.revolute.is_some() && !welded[j])
            .collect();
        let mut link_body = vec![(usize::MAX, Frame::IDENTITY); n];
        let mut bodies = vec![BodyLayout {
            root_link: model.root,
            inertial: None,
        }];
        link_body[model.root] = (0, Frame::IDENTITY);
        let mut active_joints = Vec::new();
        for &ji in &model.topological {
            let j = &model.joints[ji];
            if is_active[ji] {
                link_body[j.child] = (bodies.len(), Frame::IDENTITY);
                bodies.push(BodyLayout {
                    root_link: j.child,
                    inertial: None,
                });
                active_joints.push(ji);
            } else {
                let (b, f) = link_body[j.parent];
                link_body[j.child] = (b, f * j.motion(pose[ji]));
            }
        }
        for (b, body) in bodies.iter_mut().enumerate() {
            body.inertial = combine(
                model
                    .links
                    .iter()
                    .zip(&link_body)
                    .filter(|(_, (lb, _))| *lb == b)
                    .filter_map(|(l, (_, f))| l.inertial.map(|i| (i, *f))),
            );
        }
        Layout {
            bodies,
            link_body,
            active_joints,
            is_active,
        }
    }
}

/// Sum of link mass properties, each given in its link frame at pose `f` in the body frame
/// (parallel-axis theorem about the combined CoM).
fn combine(parts: impl Iterator<Item = (Inertial, Frame)> + Clone) -> Option<Inertial> {
    let mass: f64 = parts.clone().map(|(i, _)| i.mass).sum();
    if mass <= 0.0 {
        return None;
    }
    let com = parts.clone().map(|(i, f)| i.mass * f.point(i.com)).sum::<DVec3>() / mass;
    let inertia = parts
        .map(|(i, f)| {
            let r = DMat3::from_quat(f.rot);
            let d = f.point(i.com) - com;
            r * i.inertia * r.transpose() + i.mass * (DMat3::from_diagonal(DVec3::splat(d.dot(d))) - outer(d, d))
        })
        .fold(DMat3::ZERO, |a, b| a + b);
    Some(Inertial { mass, com, inertia })
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}
