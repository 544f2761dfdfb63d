//! The robot as read from the URDF: links with inertia and collision primitives, joints with
//! origin, axis, limits and effort, and the tree between them. Everything the simulator knows
//! about the robot's body comes from here, so the URDF is the only place the numbers live.

use crate::error::SimError;
use crate::frame::Frame;
use rapier3d::glamx::{DMat3, DQuat, DVec3};

/// Mass properties of one link, in the link frame (inertia about the CoM, link axes).
#[derive(Clone, Copy, Debug)]
pub struct Inertial {
    pub mass: f64,
    pub com: DVec3,
    pub inertia: DMat3,
}

/// A collision primitive (`<collision>` in the URDF). URDF cylinders are along their local z.
#[derive(Clone, Copy, Debug)]
pub enum Primitive {
    Box { half_extents: DVec3 },
    Cylinder { radius: f64, half_length: f64 },
    Sphere { radius: f64 },
}

#[derive(Clone, Debug)]
pub struct Link {
    pub name: String,
    /// `None` for massless frames (base_link, sole, IMU and FSR frames).
    pub inertial: Option<Inertial>,
    /// Primitive and its pose in the link frame.
    pub collisions: Vec<(Primitive, Frame)>,
}

/// A revolute joint's actuation data from `<axis>` and `<limit>`.
#[derive(Clone, Copy, Debug)]
pub struct Revolute {
    /// Unit axis in the joint (child) frame.
    pub axis: DVec3,
    pub lower: f64,
    pub upper: f64,
    /// Torque limit, N·m (`<limit velocity>` is not used: the servos are not speed-limited).
    pub effort: f64,
}

#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    /// Child frame in the parent frame at zero angle.
    pub origin: Frame,
    /// `None` for fixed joints.
    pub revolute: Option<Revolute>,
    /// `<mimic joint=...>`: index of the joint this one copies (multiplier 1, offset 0 only).
    pub mimic: Option<usize>,
}

impl Joint {
    /// Child frame in the parent frame at angle `q` (`q` ignored for fixed joints).
    pub fn motion(&self, q: f64) -> Frame {
        match &self.revolute {
            Some(r) => self.origin * Frame::from_rotation(DQuat::from_axis_angle(r.axis, q)),
            None => self.origin,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Model {
    pub links: Vec<Link>,
    /// In URDF file order.
    pub joints: Vec<Joint>,
    pub root: usize,
    /// Joint indices ordered so that every joint comes after the joint moving its parent link.
    pub topological: Vec<usize>,
}

impl Model {
    pub fn parse(urdf: &str) -> Result<Model, SimError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| SimError::Urdf(e.to_string()))?;
        let links: Vec<Link> = robot.links.iter().map(link_from_urdf).collect::<Result<_, _>>()?;
        let link_index = |name: &str| {
            links
                .iter()
                .position(|l| l.name == name)
                .ok_or_else(|| SimError::MissingLink(name.to_string()))
        };
        let mut joints = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            let revolute = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute => Some(Revolute {
                    axis: DVec3::from_array(j.axis.xyz.0).normalize(),
                    lower: j.limit.lower,
                    upper: j.limit.upper,
                    effort: j.limit.effort,
                }),
                ref other => {
                    return Err(SimError::Unsupported(format!("joint {} has type {other:?}", j.name)));
                }
            };
            joints.push(Joint {
                name: j.name.clone(),
                parent: link_index(&j.parent.link)?,
                child: link_index(&j.child.link)?,
                origin: Frame::from_urdf(&j.origin),
                revolute,
                mimic: None,
            });
        }
        for (i, j) in robot.joints.iter().enumerate() {
            if let Some(m) = &j.mimic {
                if m.multiplier.unwrap_or(1.0) != 1.0 || m.offset.unwrap_or(0.0) != 0.0 {
                    return Err(SimError::Unsupported(format!(
                        "mimic with multiplier/offset on {}",
                        j.name
                    )));
                }
                let leader = joints
                    .iter()
                    .position(|l| l.name == m.joint)
                    .ok_or_else(|| SimError::Unsupported(format!("{} mimics unknown {}", j.name, m.joint)))?;
                joints[i].mimic = Some(leader);
            }
        }
        let mut is_child = vec![false; links.len()];
        for j in &joints {
            if std::mem::replace(&mut is_child[j.child], true) {
                return Err(SimError::Unsupported(format!(
                    "link {} has two parents",
                    links[j.child].name
                )));
            }
        }
        let roots: Vec<usize> = (0..links.len()).filter(|&l| !is_child[l]).collect();
        let [root] = roots[..] else {
            return Err(SimError::Unsupported(format!("{} root links", roots.len())));
        };
        // Breadth-first from the root, children in file order: deterministic and parents first.
        let mut topological = Vec::with_capacity(joints.len());
        let mut frontier = vec![root];
        while !frontier.is_empty() {
            let mut next = Vec::new();
            for (ji, j) in joints.iter().enumerate() {
                if frontier.contains(&j.parent) {
                    topological.push(ji);
                    next.push(j.child);
                }
            }
            frontier = next;
        }
        Ok(Model {
            links,
            joints,
            root,
            topological,
        })
    }

    pub fn link(&self, name: &str) -> Result<usize, SimError> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| SimError::MissingLink(name.to_string()))
    }

    /// Pose of every link in the root frame, with joint `j` at angle `q[j]`.
    pub fn forward_kinematics(&self, q: &[f64]) -> Vec<Frame> {
        let mut frames = vec![Frame::IDENTITY; self.links.len()];
        for &ji in &self.topological {
            let j = &self.joints[ji];
            frames[j.child] = frames[j.parent] * j.motion(q[ji]);
        }
        frames
    }
}

fn link_from_urdf(l: &urdf_rs::Link) -> Result<Link, SimError> {
    let i = &l.inertial;
    let inertial = (i.mass.value > 0.0).then(|| {
        let o = Frame::from_urdf(&i.origin);
        let t = &i.inertia;
        let local = DMat3::from_cols_array(&[t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz]);
        let r = DMat3::from_quat(o.rot);
        Inertial {
            mass: i.mass.value,
            com: o.pos,
            inertia: r * local * r.transpose(),
        }
    });
    let collisions = l
        .collision
        .iter()
        .map(|c| {
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => Primitive::Box {
                    half_extents: DVec3::from_array(size.0) / 2.0,
                },
                urdf_rs::Geometry::Cylinder { radius, length } => Primitive::Cylinder {
                    radius: *radius,
                    half_length: length / 2.0,
                },
                urdf_rs::Geometry::Sphere { radius } => Primitive::Sphere { radius: *radius },
                other => {
                    return Err(SimError::Unsupported(format!(
                        "collision geometry {other:?} on {}",
                        l.name
                    )));
                }
            };
            Ok((shape, Frame::from_urdf(&c.origin)))
        })
        .collect::<Result<_, _>>()?;
    Ok(Link {
        name: l.name.clone(),
        inertial,
        collisions,
    })
}
