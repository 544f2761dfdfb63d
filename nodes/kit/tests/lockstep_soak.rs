//! Lockstep between two processes: 100,000 request/answer round trips with
//! zero lost, wrong or out-of-order steps; and the "second client against a
//! long-lived responder" scenario from notes/dds.md.

mod common;

use std::time::Duration;

use common::{Proc, domain, stdout};

const PEER: &str = env!("CARGO_BIN_EXE_lockstep_peer");
const LIMIT: Duration = Duration::from_secs(600);

/// Runs one `soak` client against the running server and checks its summary
/// line: every step answered by its own answer. (`call` only returns the
/// answer whose key equals the request's, and `soak` compares it with the
/// expected value, so "wrong=0" also means "in order".)
fn soak(count: u32, msg: &str, dom: &str) -> String {
    let args = [
        "soak",
        "--ros-args",
        "-p",
        &format!("count:={count}"),
        "-p",
        &format!("msg:={msg}"),
    ];
    let out = Proc::spawn(PEER, &args, dom).finish(LIMIT);
    let s = stdout(&out);
    assert!(out.status.success(), "soak failed: {s} {}", common::stderr(&out));
    assert!(
        s.contains(&format!("soak steps={count} of {count} lost=0 wrong=0")),
        "{s}"
    );
    s
}

#[test]
fn hundred_thousand_round_trips_between_two_processes() {
    let dom = domain(1);
    let server = Proc::spawn(PEER, &["serve"], &dom);
    let line = soak(100_000, "small", &dom);
    eprintln!("{line}");
    let out = server.terminate();
    let s = stdout(&out);
    assert!(
        s.contains("served computed=100000 "),
        "every step computed exactly once: {s}"
    );
}

/// notes/dds.md saw replies stop when a second ping process talked to a pong
/// that had already served one. Here three clients in a row (20,000 steps
/// each, past the seq-8191 mark) talk to one long-lived server.
#[test]
fn successive_clients_against_a_long_lived_responder() {
    let dom = domain(2);
    let server = Proc::spawn(PEER, &["serve", "--ros-args", "-p", "msg:=joints"], &dom);
    for _ in 0..3 {
        eprintln!("{}", soak(20_000, "joints", &dom));
    }
    let s = stdout(&server.terminate());
    assert!(s.contains("served computed=60000 "), "{s}");
}
