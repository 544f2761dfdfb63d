//! The default discovery range really is loopback only: two nodes run in a
//! fresh network namespace that also has a multicast-capable interface `v0`
//! (with the multicast route on it, as on a real host), and not one packet
//! leaves through `v0`. The SUBNET control run proves the probe can see
//! traffic. Needs `unshare -n` (root or CAP_SYS_ADMIN); skipped otherwise.

use std::process::Command;

const DEMO: &str = env!("CARGO_BIN_EXE_kit_demo");

const PROBE: &str = r#"
set -e
ip link set lo up
sysctl -qw net.ipv6.conf.default.disable_ipv6=1 net.ipv6.conf.all.disable_ipv6=1
ip link add v0 type veth peer name v1
ip addr add 10.200.0.1/24 dev v0
ip link set v0 up; ip link set v1 up
ip route add 224.0.0.0/4 dev v0
sleep 0.3
tx() { awk '$1=="v0:" {print $11}' /proc/net/dev; }
before=$(tx)
ROS_DOMAIN_ID=7 "$DEMO" --ros-args -p linger_ms:=2500 >/dev/null 2>&1 &
ROS_DOMAIN_ID=7 "$DEMO" --ros-args -r __node:=b -p linger_ms:=2500 >/dev/null 2>&1
wait
echo "v0_tx_packets=$(( $(tx) - before ))"
"#;

fn tx_packets(range: Option<&str>) -> u64 {
    let mut probe = Command::new("unshare");
    probe.args(["-n", "sh", "-c", PROBE]).env("DEMO", DEMO);
    match range {
        Some(r) => probe.env("ROS_AUTOMATIC_DISCOVERY_RANGE", r),
        None => probe.env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE"),
    };
    let out = probe.output().expect("unshare");
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "probe failed: {s} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    s.trim()
        .strip_prefix("v0_tx_packets=")
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{s}"))
}

#[test]
fn default_range_sends_nothing_off_loopback() {
    let can_netns = Command::new("unshare")
        .args(["-n", "true"])
        .status()
        .is_ok_and(|s| s.success())
        && Command::new("ip").arg("-V").output().is_ok();
    if !can_netns {
        eprintln!("SKIPPED: cannot create a network namespace (needs root / CAP_SYS_ADMIN and iproute2)");
        return;
    }
    for (range, what) in [
        (Some("LOCALHOST"), "LOCALHOST"),
        (None, "the default (unset) range"),
        (Some(""), "an empty range"),
    ] {
        assert_eq!(tx_packets(range), 0, "{what} sent packets on a non-loopback interface");
    }
    assert!(
        tx_packets(Some("SUBNET")) > 0,
        "control: SUBNET must use v0, else the probe is blind"
    );
}
