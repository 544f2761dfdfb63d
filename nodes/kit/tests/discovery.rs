//! A node that is killed (no goodbye on the wire) leaves the other
//! participants' discovery once its lease ends: 10 s, announced by the
//! patched RustDDS (third_party patch 6), as Eclipse Cyclone DDS's default,
//! so that `ros2 node list` does not show it beside its restarted self for
//! long. Upstream announced 50 s.

mod common;

use std::time::{Duration, Instant};

use common::{Proc, client_kit, domain};

const KIT_DEMO: &str = env!("CARGO_BIN_EXE_kit_demo");

/// Writers of `chatter` that discovery knows, other than the watcher's.
fn chatter_writers(kit: &toddler_kit::Kit) -> usize {
    kit.context()
        .domain_participant()
        .discovered_writers()
        .iter()
        .filter(|w| w.publication_topic_data.topic_name == "rt/chatter")
        .count()
}

#[test]
fn a_killed_nodes_participant_leaves_discovery_when_its_10_s_lease_ends() {
    let d = domain(94);
    let mut node = Proc::spawn(KIT_DEMO, &["--ros-args", "-p", "linger_ms:=120000"], &d);
    let watcher = client_kit("watcher", &d);
    let seen = Instant::now();
    while chatter_writers(&watcher) == 0 {
        assert!(
            seen.elapsed() < Duration::from_secs(60),
            "kit_demo's writer never discovered"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    node.0.as_mut().expect("running").kill().expect("SIGKILL");
    let killed = Instant::now();
    while chatter_writers(&watcher) > 0 {
        assert!(
            killed.elapsed() < Duration::from_secs(60),
            "the killed node never left discovery"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let gone = killed.elapsed();
    // The lease (10 s) plus RustDDS's cleanup check (every 2 s) and the
    // watcher's polling; a 50 s lease cannot pass.
    assert!(
        gone >= Duration::from_secs(5) && gone < Duration::from_secs(16),
        "the killed node's writer left after {gone:?}"
    );
}
