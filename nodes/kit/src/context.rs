//! DDS context creation from the ROS 2 environment variables.
//!
//! ros2-client's `Context::new()` always joins domain 0 and uses every network
//! interface. ROS 2 users expect `ROS_DOMAIN_ID` and
//! `ROS_AUTOMATIC_DISCOVERY_RANGE` (or the older `ROS_LOCALHOST_ONLY`) to be
//! honoured, so every toddler node creates its participant here.
//!
//! **Our default is loopback only** (what ROS 2 calls `LOCALHOST`): the
//! participant is built with `with_only_networks([127.0.0.1])`. In RustDDS
//! 0.15.1 that filter decides (a) which interfaces get a multicast sender and a
//! multicast group join — only interfaces that carry 127.0.0.1 *and* the
//! MULTICAST flag, so on a default Linux `lo` (no MULTICAST flag) no multicast
//! socket exists at all — and (b) which unicast locators are advertised in
//! discovery (only `127.0.0.1:<port>`). Peers on the same host find each other
//! through RustDDS's `same_host_loopback` SPDP probes to 127.0.0.1 on the
//! well-known ports. Verified on the wire by `tests/loopback.rs`, which runs a
//! participant in a fresh network namespace with a dummy multicast-capable
//! interface and checks that nothing is ever sent on it.
//!
//! What RustDDS still does: its unicast sockets *bind* 0.0.0.0, so a remote
//! host that already knows our address and port could reach us. Nothing is
//! sent off-host unless such a remote peer announces itself first.
//!
//! `SUBNET` is opt-in for multi-host runs: no interface filter, multicast
//! discovery on every multicast-capable interface (RustDDS default).

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::Context;
use ros2_client::dds::rustdds::DomainParticipantBuilder;

use crate::KitError;

/// Highest domain id whose RTPS ports (7400 + 250·d + offsets) fit in a u16
/// with room for participants; the same limit ROS 2 documents.
pub const MAX_DOMAIN_ID: u16 = 232;

/// Which peers this participant may discover (ROS 2 `ROS_AUTOMATIC_DISCOVERY_RANGE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Same host only, over 127.0.0.1. Our default (and `SYSTEM_DEFAULT`).
    Localhost,
    /// Every multicast-capable interface: multi-host runs. Opt-in.
    Subnet,
}

/// Domain and discovery range of one participant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ContextConfig {
    pub domain_id: u16,
    pub range: DiscoveryRange,
}

impl ContextConfig {
    /// Reads `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` and
    /// `ROS_LOCALHOST_ONLY` from the process environment.
    pub fn from_env() -> Result<Self, KitError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// Same as [`from_env`](Self::from_env) with an injectable lookup (tests).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<Self, KitError> {
        let domain_id = match var("ROS_DOMAIN_ID").map(|s| s.trim().to_owned()) {
            None => 0,
            Some(s) if s.is_empty() => 0,
            Some(s) => match s.parse::<u16>() {
                Ok(d) if d <= MAX_DOMAIN_ID => d,
                _ => {
                    return Err(KitError::Env(format!(
                        "ROS_DOMAIN_ID={s:?} is not a domain id (allowed: integer 0..={MAX_DOMAIN_ID})"
                    )));
                }
            },
        };
        let range = match var("ROS_AUTOMATIC_DISCOVERY_RANGE").map(|s| s.trim().to_ascii_uppercase()) {
            Some(r) if r == "SUBNET" => DiscoveryRange::Subnet,
            Some(r) if r == "LOCALHOST" || r == "SYSTEM_DEFAULT" || r.is_empty() => DiscoveryRange::Localhost,
            Some(r) if r == "OFF" => {
                return Err(KitError::Env(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF turns discovery off, and a node that discovers no one \
                     cannot take part in a run (its peers are found only by discovery); use LOCALHOST"
                        .into(),
                ));
            }
            Some(r) => {
                return Err(KitError::Env(format!(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE={r:?} is not supported (allowed: LOCALHOST, SYSTEM_DEFAULT, SUBNET)"
                )));
            }
            // ROS_LOCALHOST_ONLY (deprecated since Iron) only ever narrows the
            // range, and our default is already narrow, so it needs no branch.
            None => DiscoveryRange::Localhost,
        };
        // rcl runs a node with security on, or (Enforce) refuses to; RustDDS
        // here has no DDS Security, so running would silently be insecure.
        if var("ROS_SECURITY_ENABLE").is_some_and(|v| v.trim() == "true") {
            return Err(KitError::Env(
                "ROS_SECURITY_ENABLE=true: ROS 2 security (SROS 2 enclaves) is not supported, the nodes' RustDDS \
                 has no DDS Security; unset it"
                    .into(),
            ));
        }
        Ok(ContextConfig { domain_id, range })
    }

    /// The RustDDS participant builder for this configuration.
    pub fn participant_builder(&self) -> DomainParticipantBuilder {
        let builder = DomainParticipantBuilder::new(self.domain_id);
        match self.range {
            DiscoveryRange::Localhost => builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]),
            DiscoveryRange::Subnet => builder,
        }
    }

    /// Creates the ros2-client context (one DDS participant). With
    /// `inline_event_loop` its RustDDS event loop runs on this thread, in
    /// [`Waiter::wait`](crate::waiter::Waiter::wait), instead of a thread of
    /// its own (the `dds_inline_event_loop` parameter).
    pub fn create_context(&self, inline_event_loop: bool) -> Result<Context, KitError> {
        let builder = self.participant_builder().inline_event_loop(inline_event_loop);
        let participant = builder.build().map_err(|e| {
            KitError::Dds(format!(
                "cannot create DDS participant on domain {}: {e}",
                self.domain_id
            ))
        })?;
        // Every endpoint carries its REP-2011 type hash, as the rmw of Iron and
        // later does (Humble's has none).
        if crate::ROS_DISTRO != "humble" {
            participant.set_endpoint_user_data(|dds_type| {
                toddler_msgs::type_hash::user_data_for_dds_type(dds_type)
                    .map(String::into_bytes)
                    .unwrap_or_default()
            });
        }
        Context::from_domain_participant(participant)
            .map_err(|e| KitError::Dds(format!("cannot create ROS 2 context: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(vars: &[(&str, &str)]) -> Result<ContextConfig, KitError> {
        let vars: Vec<(String, String)> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        ContextConfig::from_vars(|k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn defaults_are_domain_0_loopback() {
        assert_eq!(
            cfg(&[]).unwrap(),
            ContextConfig {
                domain_id: 0,
                range: DiscoveryRange::Localhost
            }
        );
    }

    #[test]
    fn reads_domain_and_range() {
        let c = cfg(&[("ROS_DOMAIN_ID", "42"), ("ROS_AUTOMATIC_DISCOVERY_RANGE", "subnet")]).unwrap();
        assert_eq!(
            c,
            ContextConfig {
                domain_id: 42,
                range: DiscoveryRange::Subnet
            }
        );
        let c = cfg(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!(c.range, DiscoveryRange::Localhost);
    }

    #[test]
    fn rejects_bad_values_naming_the_variable() {
        let e = cfg(&[("ROS_DOMAIN_ID", "300")]).unwrap_err().to_string();
        assert!(
            e.contains("ROS_DOMAIN_ID") && e.contains("300") && e.contains("0..=232"),
            "{e}"
        );
        let e = cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("ROS_AUTOMATIC_DISCOVERY_RANGE=OFF turns discovery off") && e.contains("use LOCALHOST"),
            "{e}"
        );
        let e = cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "WIDE")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"WIDE\" is not supported"), "{e}");
        let e = cfg(&[("ROS_SECURITY_ENABLE", "true")]).unwrap_err().to_string();
        assert!(
            e.contains("ROS_SECURITY_ENABLE=true") && e.contains("not supported"),
            "{e}"
        );
        assert!(cfg(&[("ROS_SECURITY_ENABLE", "false")]).is_ok());
    }
}
