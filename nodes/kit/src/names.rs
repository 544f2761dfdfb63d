//! Topic and service name resolution, as rcl does it.
//!
//! Nodes write relative names (`joint_states`, `~/reset`) so that
//! `-r __ns:=/run7` moves a whole group. ros2-client only expands a relative
//! name by plain concatenation (and produces `rt//x` in the root namespace),
//! so the kit resolves every name to an absolute one first:
//! `x` → `<ns>/x`, `~/x` → `<ns>/<node>/x`, `/x` stays; then `-r from:=to`
//! remaps apply, with both sides resolved the same way.

use ros2_client::Name;

use crate::KitError;
use crate::args::{Remap, RemapKind};

/// Namespace, node name and remap rules of one node.
#[derive(Clone, Debug, PartialEq)]
pub struct NameResolver {
    namespace: String,
    node: String,
    /// Expanded rules, in command-line order: the first that matches wins.
    remaps: Vec<(RemapKind, String, String)>,
}

impl NameResolver {
    /// `remaps`: the node's rules ([`crate::args::RosArgs::remaps_for`]).
    pub fn new(namespace: &str, node: &str, remaps: &[Remap]) -> Result<Self, KitError> {
        let namespace = normalize_namespace(namespace)?;
        check_node_name(node).map_err(|why| KitError::Name(format!("invalid node name {node:?}: {why}")))?;
        let mut r = NameResolver {
            namespace,
            node: node.to_owned(),
            remaps: Vec::new(),
        };
        for Remap { kind, from, to, .. } in remaps {
            let rule = (*kind, r.expand(from)?, r.expand(to)?);
            r.remaps.push(rule);
        }
        Ok(r)
    }

    /// `/` or `/a/b` (never a trailing slash).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    pub fn node(&self) -> &str {
        &self.node
    }

    /// `/a/b/node`.
    pub fn fully_qualified_node_name(&self) -> String {
        join(&self.namespace, &self.node)
    }

    /// The absolute, remapped name of topic `name`.
    pub fn resolve(&self, name: &str) -> Result<String, KitError> {
        self.resolve_as(RemapKind::Topic, name)
    }

    /// [`resolve`](Self::resolve), as a ros2-client [`Name`].
    pub fn ros_name(&self, name: &str) -> Result<Name, KitError> {
        to_ros_name(name, self.resolve(name)?)
    }

    /// The absolute, remapped name of service `name`, as a ros2-client [`Name`].
    pub fn ros_service_name(&self, name: &str) -> Result<Name, KitError> {
        to_ros_name(name, self.resolve_as(RemapKind::Service, name)?)
    }

    fn resolve_as(&self, kind: RemapKind, name: &str) -> Result<String, KitError> {
        let abs = self.expand(name)?;
        Ok(self
            .remaps
            .iter()
            .find(|(k, from, _)| (*k == RemapKind::Any || *k == kind) && *from == abs)
            .map(|(_, _, to)| to.clone())
            .unwrap_or(abs))
    }

    fn expand(&self, name: &str) -> Result<String, KitError> {
        let abs = if name.starts_with('/') {
            name.to_owned()
        } else if name == "~" {
            self.fully_qualified_node_name()
        } else if let Some(rest) = name.strip_prefix("~/") {
            join(&self.fully_qualified_node_name(), rest)
        } else {
            join(&self.namespace, name)
        };
        check_tokens(&abs).map_err(|why| KitError::Name(format!("invalid name {name:?}: {why}")))?;
        Ok(abs)
    }
}

fn to_ros_name(name: &str, abs: String) -> Result<Name, KitError> {
    Name::parse(&abs).map_err(|e| KitError::Name(format!("invalid name {abs:?} (from {name:?}): {e:?}")))
}

fn join(ns: &str, rest: &str) -> String {
    if ns == "/" {
        format!("/{rest}")
    } else {
        format!("{ns}/{rest}")
    }
}

fn normalize_namespace(ns: &str) -> Result<String, KitError> {
    let ns = if ns.starts_with('/') {
        ns.to_owned()
    } else {
        format!("/{ns}")
    };
    let ns = if ns.len() > 1 {
        ns.trim_end_matches('/').to_owned()
    } else {
        ns
    };
    if ns != "/" {
        check_tokens(&ns).map_err(|why| KitError::Name(format!("invalid namespace {ns:?}: {why}")))?;
    }
    Ok(ns)
}

/// rmw's node name rules (`rmw_validate_node_name`).
fn check_node_name(node: &str) -> Result<(), &'static str> {
    if node.is_empty() {
        return Err("node name must not be empty");
    }
    if !node.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err("node name must not contain characters other than alphanumerics or '_'");
    }
    if node.starts_with(|c: char| c.is_ascii_digit()) {
        return Err("node name must not start with a number");
    }
    if node.len() > 255 {
        return Err("node name must not be longer than 255 characters");
    }
    Ok(())
}

/// ROS 2 name rules: tokens of `[A-Za-z0-9_]`, not starting with a digit, no
/// `__`, no empty token.
fn check_tokens(abs: &str) -> Result<(), &'static str> {
    for tok in abs.trim_start_matches('/').split('/') {
        if tok.is_empty() {
            return Err("empty token (double or trailing slash)");
        }
        if !tok.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err("characters other than [A-Za-z0-9_]");
        }
        if tok.starts_with(|c: char| c.is_ascii_digit()) {
            return Err("a token starts with a digit");
        }
        if tok.contains("__") {
            return Err("contains \"__\"");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolves_relative_private_absolute_and_remapped() {
        let args = crate::args::RosArgs::parse([
            "--ros-args",
            "-r",
            "imu:=/shared/imu",
            "-r",
            "other:imu:=/not/this",
            "-r",
            "sim:rosservice://~/reset:=/run7/reset_sim",
            "-r",
            "rostopic://odom:=/run7/odom_topic",
            "-r",
            "imu:=/second/rule",
        ])
        .unwrap();
        let r = NameResolver::new("/run7", "sim", &args.remaps_for("sim")).unwrap();
        assert_eq!(r.fully_qualified_node_name(), "/run7/sim");
        assert_eq!(r.resolve("joint_states").unwrap(), "/run7/joint_states");
        assert_eq!(r.resolve("~/reset").unwrap(), "/run7/sim/reset");
        assert_eq!(r.resolve("/clock").unwrap(), "/clock");
        assert_eq!(r.resolve("imu").unwrap(), "/shared/imu");
        assert_eq!(r.ros_service_name("~/reset").unwrap().to_string(), "/run7/reset_sim");
        assert_eq!(r.resolve("odom").unwrap(), "/run7/odom_topic");
        assert_eq!(r.ros_service_name("odom").unwrap().to_string(), "/run7/odom");
        assert_eq!(
            r.ros_service_name("imu").unwrap().to_string(),
            "/shared/imu",
            "a rule without a scheme renames services too"
        );
        let root = NameResolver::new("/", "sim", &[]).unwrap();
        assert_eq!(root.resolve("joint_states").unwrap(), "/joint_states");
        assert_eq!(root.ros_name("joint_states").unwrap().to_string(), "/joint_states");
    }

    #[test]
    fn rejects_bad_names() {
        let r = NameResolver::new("/", "sim", &[]).unwrap();
        for bad in ["a//b", "a/", "9a", "a__b", "a-b"] {
            assert!(r.resolve(bad).is_err(), "{bad}");
        }
        assert!(NameResolver::new("/a b", "sim", &[]).is_err());
        for (bad, why) in [
            ("", "must not be empty"),
            ("9abc", "must not start with a number"),
            ("a-b", "other than alphanumerics"),
        ] {
            let e = NameResolver::new("/", bad, &[]).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains(&format!("{bad:?}")), "{bad}: {e}");
        }
        assert!(NameResolver::new("/", "_a__b9", &[]).is_ok());
    }
}
