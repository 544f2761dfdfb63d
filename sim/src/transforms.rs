//! The transforms robot_state_publisher would publish: one per URDF joint (fixed ones included),
//! parent link → child link = joint origin ∘ joint motion, plus world → root link.

use crate::frame::Frame;
use crate::model::Model;

/// Name of the fixed world frame the root link is given in.
pub const WORLD_FRAME: &str = "world";

/// Name of the ground's frame: x uphill, z the ground's normal (world's
/// frame tilted by the slope), for a viewer's grid to lie on the ground.
pub const GROUND_FRAME: &str = "ground";

/// `child` frame expressed in `parent`: translation, m, and rotation `[x, y, z, w]`.
/// The names are borrowed from the model: a control step builds these for
/// every link, and owned copies were a third of its message building.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkTransform<'a> {
    pub parent: &'a str,
    pub child: &'a str,
    pub translation: [f64; 3],
    pub rotation: [f64; 4],
}

impl<'a> LinkTransform<'a> {
    pub(crate) fn new(parent: &'a str, child: &'a str, f: Frame) -> Self {
        LinkTransform {
            parent,
            child,
            translation: f.pos.to_array(),
            rotation: [f.rot.x, f.rot.y, f.rot.z, f.rot.w],
        }
    }
}

/// `root_world`: world pose of the root link; `q[j]`: angle of URDF joint `j`.
pub fn link_transforms<'m>(model: &'m Model, root_world: Frame, q: &[f64]) -> Vec<LinkTransform<'m>> {
    let mut out = Vec::with_capacity(model.joints.len() + 1);
    out.push(LinkTransform::new(
        WORLD_FRAME,
        &model.links[model.root].name,
        root_world,
    ));
    for (j, qj) in model.joints.iter().zip(q) {
        out.push(LinkTransform::new(
            &model.links[j.parent].name,
            &model.links[j.child].name,
            j.motion(*qj),
        ));
    }
    out
}
