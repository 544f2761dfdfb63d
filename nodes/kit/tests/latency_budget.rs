//! RustDDS patch 9: a reader that asks for a latency budget gets a writer's
//! fresh samples held and sent a batch at a time, and gets them on its own
//! once the budget runs out; a reader without one, on another participant,
//! gets each sample at once. Best effort, so that the writer sends nothing
//! else (no heartbeat) that would take the held samples along early.

mod common;

use std::net::{IpAddr, Ipv4Addr};
use std::time::{Duration, Instant};

use common::domain;
use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{History, LatencyBudget, Reliability};
use rustdds::{
    CDRDeserializerAdapter, CDRSerializerAdapter, DomainParticipant, DomainParticipantBuilder, QosPolicies,
    QosPolicyBuilder, TopicKind,
};
use serde::{Deserialize, Serialize};

const BUDGET: Duration = Duration::from_secs(1);

#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
struct Sample {
    seq: u32,
}

type Reader = DataReader<Sample, CDRDeserializerAdapter<Sample>>;
type Writer = DataWriter<Sample, CDRSerializerAdapter<Sample>>;

fn participant(dom: &str) -> DomainParticipant {
    DomainParticipantBuilder::new(dom.parse().expect("domain id"))
        .with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)])
        .build()
        .expect("participant")
}

fn qos(budget: Duration) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 100 })
        .latency_budget(LatencyBudget {
            duration: budget.into(),
        })
        .build()
}

fn reader(p: &DomainParticipant, budget: Duration) -> Reader {
    let topic = p
        .create_topic("lazy".into(), "Sample".into(), &qos(budget), TopicKind::NoKey)
        .expect("topic");
    p.create_subscriber(&qos(budget))
        .expect("subscriber")
        .create_datareader_no_key_cdr::<Sample>(&topic, Some(qos(budget)))
        .expect("reader")
}

fn take_all(r: &mut Reader) -> Vec<u32> {
    let mut got = vec![];
    while let Some(s) = r.take_next_sample().expect("take") {
        got.push(s.into_value().seq);
    }
    got
}

#[test]
fn samples_for_a_reader_with_a_latency_budget_are_held_until_it_runs_out() {
    let dom = domain(30);
    let (pw, pe, pl) = (participant(&dom), participant(&dom), participant(&dom));
    let topic = pw
        .create_topic("lazy".into(), "Sample".into(), &qos(Duration::ZERO), TopicKind::NoKey)
        .expect("topic");
    let writer: Writer = pw
        .create_publisher(&qos(Duration::ZERO))
        .expect("publisher")
        .create_datawriter_no_key_cdr::<Sample>(&topic, Some(qos(Duration::ZERO)))
        .expect("writer");
    let mut eager = reader(&pe, Duration::ZERO);
    let mut lazy = reader(&pl, BUDGET);

    // Until all three have matched: warm-up samples until both readers have
    // one (best effort: the ones written before they matched are lost).
    let start = Instant::now();
    let (mut eager_warm, mut lazy_warm) = (false, false);
    let mut seq = 1000;
    while !(eager_warm && lazy_warm) {
        assert!(start.elapsed() < Duration::from_secs(30), "the readers never matched");
        writer.write(Sample { seq }, None).expect("write");
        seq += 1;
        std::thread::sleep(Duration::from_millis(100));
        eager_warm |= !take_all(&mut eager).is_empty();
        lazy_warm |= !take_all(&mut lazy).is_empty();
    }
    // What is still held of the warm-up leaves within one budget.
    std::thread::sleep(BUDGET + Duration::from_millis(500));
    take_all(&mut eager);
    take_all(&mut lazy);

    let first_write = Instant::now();
    for seq in 1..=5 {
        writer.write(Sample { seq }, None).expect("write");
        std::thread::sleep(Duration::from_millis(2));
    }
    let mut got_eager = vec![];
    while got_eager.len() < 5 {
        assert!(
            first_write.elapsed() < BUDGET / 2,
            "the eager reader has only {got_eager:?}"
        );
        got_eager.extend(take_all(&mut eager));
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(got_eager, [1, 2, 3, 4, 5]);
    assert_eq!(take_all(&mut lazy), Vec::<u32>::new(), "held samples were sent early");

    let mut got_lazy = vec![];
    while got_lazy.len() < 5 {
        assert!(
            first_write.elapsed() < Duration::from_secs(10),
            "the held samples never came: {got_lazy:?}"
        );
        got_lazy.extend(take_all(&mut lazy));
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        first_write.elapsed() >= BUDGET - Duration::from_millis(100),
        "they came before the budget ran out: {:?}",
        first_write.elapsed()
    );
    assert_eq!(got_lazy, [1, 2, 3, 4, 5], "in order, once each");
}
