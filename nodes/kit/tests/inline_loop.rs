//! RustDDS patch 6 through the kit: a node that declares
//! `dds_inline_event_loop` and sets it true runs its participant's event loop
//! on the thread that made it; one thread runs one such participant, and
//! dropping it frees the thread for the next.

mod common;

use common::domain;
use toddler_kit::args::RosArgs;
use toddler_kit::context::{ContextConfig, DiscoveryRange};
use toddler_kit::shutdown::Shutdown;
use toddler_kit::{Kit, KitError, inline_event_loop_decl};

fn inline_kit(name: &str, dom: &str) -> Result<Kit, KitError> {
    let cfg = ContextConfig {
        domain_id: dom.parse().expect("domain id"),
        range: DiscoveryRange::Localhost,
    };
    let args = RosArgs::parse(Vec::<String>::new()).expect("no arguments");
    Kit::new(name, vec![inline_event_loop_decl(true)], args, cfg, Shutdown::manual())
}

#[test]
fn one_inline_participant_per_thread_and_its_drop_frees_the_thread() {
    let dom = domain(20);
    let first = inline_kit("first", &dom).expect("first inline node");
    assert!(
        ros2_client::dds::rustdds::runs_inline_here(),
        "the first node's loop is not this thread's"
    );
    let err = inline_kit("second", &dom)
        .err()
        .expect("a second inline node on this thread was accepted");
    assert!(err.to_string().contains("already runs"), "{err}");
    drop(first);
    assert!(
        !ros2_client::dds::rustdds::runs_inline_here(),
        "the loop outlived its node"
    );
    let again = inline_kit("again", &dom).expect("an inline node after the first was dropped");
    // Another thread has no loop of its own: the node's loop is not there.
    assert!(
        !std::thread::spawn(ros2_client::dds::rustdds::runs_inline_here)
            .join()
            .unwrap()
    );
    drop(again);
}
