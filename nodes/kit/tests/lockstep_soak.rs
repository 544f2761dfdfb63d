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
    soak_with(count, msg, dom, false)
}

/// The same with the client's DDS event loop on its main thread or not.
fn soak_with(count: u32, msg: &str, dom: &str, inline: bool) -> String {
    let args = [
        "soak",
        "--ros-args",
        "-p",
        &format!("count:={count}"),
        "-p",
        &format!("msg:={msg}"),
        "-p",
        &format!("dds_inline_event_loop:={inline}"),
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

/// Threads of process `pid` named as RustDDS names a participant's event
/// loop (`RustDDS Participant N event loop`, cut to 15 bytes by the kernel).
fn event_loop_threads(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/task"))
        .expect("the server's threads")
        .filter(|t| {
            let comm = t.as_ref().map(|t| t.path().join("comm")).ok();
            comm.and_then(|c| std::fs::read_to_string(c).ok())
                .is_some_and(|c| c.starts_with("RustDDS Partici"))
        })
        .count()
}

/// RustDDS patch 6: a node whose event loop runs on its main thread
/// (`dds_inline_event_loop:=true`, the lockstep nodes' default) keeps the
/// lockstep exact against one whose loop has its own thread, either way
/// round, past the seq-8191 mark; and it has no event-loop thread.
#[test]
fn round_trips_with_the_event_loop_on_the_main_thread() {
    for (server_inline, client_inline, index) in [(true, false, 12), (false, true, 13), (true, true, 14)] {
        let dom = domain(index);
        let server = Proc::spawn(
            PEER,
            &[
                "serve",
                "--ros-args",
                "-p",
                "msg:=joints",
                "-p",
                &format!("dds_inline_event_loop:={server_inline}"),
            ],
            &dom,
        );
        eprintln!("{}", soak_with(10_000, "joints", &dom, client_inline));
        let pid = server.0.as_ref().expect("server running").id();
        assert_eq!(
            event_loop_threads(pid),
            usize::from(!server_inline),
            "server inline={server_inline}: RustDDS event-loop threads"
        );
        let s = stdout(&server.terminate());
        assert!(
            s.contains("served computed=10000 "),
            "server inline={server_inline}, client inline={client_inline}: {s}"
        );
    }
}
