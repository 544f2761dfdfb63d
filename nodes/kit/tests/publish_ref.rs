//! The RustDDS and ros2-client patches' `Publisher::publish_ref`, with which
//! nao_sim publishes the samples it keeps for a re-send: a message published
//! by reference arrives as the same message published by value does, and
//! both kinds share one writer's sequence, in write order.

mod common;

use std::time::{Duration, Instant};

use common::{client_kit, domain};
use toddler_kit::qos;
use toddler_kit::waiter::take;
use toddler_msgs::ros::{Header, JointState, Time};

fn joints(i: u32) -> JointState {
    JointState {
        header: Header::new(Time::from_nanos(u64::from(i) * 10_000_000), "torso"),
        name: (0..26).map(|j| format!("joint_{i}_{j}")).collect(),
        position: (0..26).map(|j| f64::from(i) + f64::from(j) / 100.0).collect(),
        velocity: vec![f64::from(i); 26],
        effort: vec![],
    }
}

#[test]
fn publish_ref_delivers_what_publish_does_in_write_order() {
    let dom = domain(21);
    let mut tx = client_kit("publish_ref_tx", &dom);
    let mut rx = client_kit("publish_ref_rx", &dom);
    // Reliable and transient local, depth 10: what is written before the
    // reader matches still reaches it.
    let publisher = tx.publisher::<JointState>("publish_ref_test", qos::event()).unwrap();
    let sub = rx.subscription::<JointState>("publish_ref_test", qos::event()).unwrap();

    let sent: Vec<JointState> = (0..6).map(joints).collect();
    for (i, m) in sent.iter().enumerate() {
        if i % 2 == 0 {
            publisher.publish(m.clone()).expect("publish by value");
        } else {
            publisher.publish_ref(m).expect("publish by reference");
        }
    }

    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while got.len() < sent.len() && Instant::now() < deadline {
        match take(&sub, "publish_ref_test").expect("take") {
            Some(m) => got.push(m),
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    assert_eq!(got.len(), sent.len(), "samples received within 30 s");
    assert_eq!(got, sent, "by value and by reference, the same messages in write order");
}
