//! notes/dds.md: a one-way burst of 10,000 JointStates over a reliable
//! KeepAll + Block writer and reader loses samples. This test measures that
//! loss (it is printed, and documented in the README; how much is lost
//! depends on the machine, so none is asserted) and proves the kit's
//! workaround: the same 10,000 JointStates sent in lockstep, with re-send on
//! timeout, all arrive, once each, in order.

mod common;

use std::time::Duration;

use common::{Proc, domain, stdout};

const PEER: &str = env!("CARGO_BIN_EXE_lockstep_peer");

#[test]
fn a_burst_may_lose_samples_but_lockstep_delivers_all() {
    let dom = domain(3);
    let recv = Proc::spawn(
        PEER,
        &["burst-recv", "--ros-args", "-p", "count:=10000", "-p", "idle_ms:=4000"],
        &dom,
    );
    let send = Proc::spawn(PEER, &["burst-send", "--ros-args", "-p", "count:=10000"], &dom);
    let r = stdout(&recv.finish(Duration::from_secs(300)));
    drop(send);
    let got: u64 = r
        .split("received=")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {r:?}"));
    eprintln!("burst (reliable, KeepAll, Block): {r}");
    assert!(got > 0 && got <= 10_000, "the burst ran: {r}");
    assert!(r.contains("in_order=true"), "what arrives arrives in order: {r}");

    let server = Proc::spawn(PEER, &["serve", "--ros-args", "-p", "msg:=joints"], &dom);
    let args = ["soak", "--ros-args", "-p", "count:=10000", "-p", "msg:=joints"];
    let s = stdout(&Proc::spawn(PEER, &args, &dom).finish(Duration::from_secs(300)));
    assert!(
        s.contains("soak steps=10000 of 10000 lost=0 wrong=0"),
        "lockstep delivers every sample: {s}"
    );
    drop(server);
}
