//! Two-process lockstep peer: the soak test, the RTT benchmark and the RustDDS
//! defect reproductions all run this binary.
//!
//! ```text
//! lockstep_peer serve        [--ros-args -p msg:=small|joints]
//! lockstep_peer soak         [--ros-args -p count:=100000 -p msg:=... -p timeout_ms:=50]
//! lockstep_peer bench        (spawns its own `serve` child; prints lockstep_rtt_* lines)
//! lockstep_peer burst-send   [--ros-args -p count:=10000 -p keep_all:=true]
//! lockstep_peer burst-recv   [--ros-args -p count:=10000 -p keep_all:=true]
//! ```
//! Requests go on `lockstep/request`, answers on `lockstep/answer`; the key is
//! the request's header stamp (step k has stamp k µs). The answer is a pure
//! function of the request (frame_id `ack`, positions doubled), so the client
//! checks that each answer belongs to its own request.

use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use ros2_client::QosProfile;
use ros2_client::qos::{History, WhenFull};
use toddler_kit::lockstep_dds::{LockstepClient, LockstepServer};
use toddler_kit::params::ParamDecl;
use toddler_kit::{Kit, KitError, qos, run};
use toddler_msgs::ros::{Header, JointState, Time};

const REQUEST: &str = "lockstep/request";
const ANSWER: &str = "lockstep/answer";

fn main() -> ExitCode {
    run(|| {
        let decls = vec![
            ParamDecl::integer("count", 100_000, "Round trips (soak, bench) or samples (burst)")
                .int_range(1, 100_000_000),
            ParamDecl::string(
                "msg",
                "small",
                "Payload: small (std_msgs/Header) or joints (26-joint JointState)",
            ),
            ParamDecl::integer("timeout_ms", 50, "Re-send timeout of the requester (ms)").int_range(1, 60_000),
            ParamDecl::integer("warmup", 500, "Bench: round trips discarded before measuring").int_range(0, 1_000_000),
            ParamDecl::bool(
                "keep_all",
                true,
                "Burst: KeepAll history on both sides (else KeepLast 100)",
            ),
            ParamDecl::integer("idle_ms", 3000, "Burst-recv: stop after this long without a sample")
                .int_range(1, 600_000),
            // serve, soak and bench wait through the kit's Waiter only.
            toddler_kit::inline_event_loop_decl(false),
        ];
        let mut kit = Kit::from_env("lockstep_peer", decls)?;
        let mode = kit.user_args().first().cloned().unwrap_or_default();
        if kit.params().bool(toddler_kit::INLINE_EVENT_LOOP) && mode.starts_with("burst") {
            return Err(KitError::Param(format!(
                "parameter '{}' = true: the burst modes wait by sleeping, which does not run an inline event loop",
                toddler_kit::INLINE_EVENT_LOOP
            )));
        }
        let joints = match kit.params().string("msg") {
            "small" => false,
            "joints" => true,
            other => {
                return Err(KitError::Param(format!(
                    "parameter 'msg' = {other:?}: allowed small, joints"
                )));
            }
        };
        match (mode.as_str(), joints) {
            ("serve", false) => serve::<Header>(&mut kit),
            ("serve", true) => serve::<JointState>(&mut kit),
            ("soak", false) => soak::<Header>(&mut kit, false),
            ("soak", true) => soak::<JointState>(&mut kit, false),
            ("bench", _) => bench(kit.params().bool(toddler_kit::INLINE_EVENT_LOOP)),
            ("bench-client", false) => soak::<Header>(&mut kit, true),
            ("bench-client", true) => soak::<JointState>(&mut kit, true),
            ("burst-send", _) => burst_send(&mut kit),
            ("burst-recv", _) => burst_recv(&mut kit),
            _ => Err(KitError::Args(format!(
                "unknown mode {mode:?}: expected serve, soak, bench, burst-send or burst-recv"
            ))),
        }
    })
}

/// A lockstep payload type: built from a step number, answered by a pure
/// function, keyed by its header stamp.
trait Payload: toddler_msgs::RosMessage + ros2_client::Message + Clone + PartialEq + 'static {
    fn request(step: u64) -> Self;
    fn answer(&self) -> Self;
    fn key(&self) -> u64;
}

fn stamp(step: u64) -> Time {
    Time::from_nanos(step * 1_000)
}

impl Payload for Header {
    fn request(step: u64) -> Self {
        Header {
            stamp: stamp(step),
            frame_id: "step".into(),
        }
    }
    fn answer(&self) -> Self {
        Header {
            stamp: self.stamp,
            frame_id: "ack".into(),
        }
    }
    fn key(&self) -> u64 {
        self.stamp.as_nanos()
    }
}

impl Payload for JointState {
    fn request(step: u64) -> Self {
        let x = step as f64;
        JointState {
            header: Header::request(step),
            name: (0..26).map(|i| format!("joint_{i}")).collect(),
            position: (0..26).map(|i| x + i as f64).collect(),
            velocity: vec![0.5; 26],
            effort: vec![-1.0; 26],
        }
    }
    fn answer(&self) -> Self {
        JointState {
            header: self.header.answer(),
            position: self.position.iter().map(|p| 2.0 * p).collect(),
            ..self.clone()
        }
    }
    fn key(&self) -> u64 {
        self.header.stamp.as_nanos()
    }
}

fn serve<M: Payload>(kit: &mut Kit) -> Result<(), KitError> {
    let sub = kit.subscription::<M>(REQUEST, qos::command())?;
    let publ = kit.publisher::<M>(ANSWER, qos::command())?;
    let mut server = LockstepServer::new(sub, publ, M::key)?;
    println!("serving");
    let shutdown = kit.shutdown().clone();
    server.serve(&shutdown, M::answer)?;
    let s = server.stats();
    println!(
        "served computed={} repeated={} stale={}",
        s.computed, s.repeated, s.stale
    );
    Ok(())
}

/// Soak (checks every step) or bench client (also measures RTT).
fn soak<M: Payload>(kit: &mut Kit, measure: bool) -> Result<(), KitError> {
    let count = kit.params().integer("count") as u64;
    let warmup = if measure {
        kit.params().integer("warmup") as u64
    } else {
        0
    };
    let timeout = Duration::from_millis(kit.params().integer("timeout_ms") as u64);
    let publ = kit.publisher::<M>(REQUEST, qos::command())?;
    let sub = kit.subscription::<M>(ANSWER, qos::command())?;
    let mut client = LockstepClient::new(publ, sub, timeout, M::key)?;
    let shutdown = kit.shutdown().clone();
    let (mut wrong, mut rtts) = (0u64, Vec::with_capacity(count as usize));
    let (mut completed, mut slowest) = (0u64, Duration::ZERO);
    for step in 1..=count + warmup {
        let request = M::request(step);
        let expected = request.answer();
        let t0 = Instant::now();
        let Some(answer) = client.call(request.key(), request, &shutdown)? else {
            break;
        };
        let rtt = t0.elapsed();
        if answer.key() != step * 1_000 || answer != expected {
            wrong += 1;
        }
        if step > warmup {
            completed += 1;
            slowest = slowest.max(rtt);
            if measure {
                rtts.push(rtt);
            }
        }
    }
    let s = client.stats();
    println!(
        "soak steps={completed} of {count} lost={} wrong={wrong} resends={} stale={} duplicates={} slowest_ms={:.1}",
        count - completed,
        s.resends,
        s.stale,
        s.duplicates,
        slowest.as_secs_f64() * 1e3
    );
    if measure {
        let name = if std::any::type_name::<M>().ends_with("JointState") {
            "lockstep_rtt_jointstate_us"
        } else {
            "lockstep_rtt_us"
        };
        rtts.sort();
        let q = |p: f64| rtts[((rtts.len() as f64 - 1.0) * p).round() as usize].as_secs_f64() * 1e6;
        for (label, v) in [("p50", q(0.5)), ("p99", q(0.99)), ("p99.9", q(0.999)), ("max", q(1.0))] {
            println!("{name}_{label}: {v:.1} us");
        }
    }
    if completed != count || wrong != 0 {
        return Err(KitError::Other(format!(
            "lockstep failed: {} of {count} steps, {wrong} wrong answers",
            completed
        )));
    }
    Ok(())
}

/// Runs a `serve` child and a `bench-client` child for each payload, on a
/// private domain, and passes their output through; both children run their
/// event loops inline when this process was told to
/// (`-p dds_inline_event_loop:=true`).
fn bench(inline: bool) -> Result<(), KitError> {
    let exe = std::env::current_exe().map_err(|e| KitError::Other(e.to_string()))?;
    let domain = std::env::var("ROS_DOMAIN_ID").unwrap_or_else(|_| (100 + std::process::id() % 100).to_string());
    for (msg, count) in [("small", 20_000), ("joints", 20_000)] {
        let spawn = |mode: &str| {
            Command::new(&exe)
                .args([
                    mode,
                    "--ros-args",
                    "-p",
                    &format!("msg:={msg}"),
                    "-p",
                    &format!("count:={count}"),
                    "-p",
                    &format!("dds_inline_event_loop:={inline}"),
                ])
                .env("ROS_DOMAIN_ID", &domain)
                .stdout(if mode == "serve" {
                    Stdio::null()
                } else {
                    Stdio::inherit()
                })
                .spawn()
                .map_err(|e| KitError::Other(format!("spawn {mode}: {e}")))
        };
        let mut server = spawn("serve")?;
        let status = spawn("bench-client")?.wait();
        let _ = server.kill();
        let _ = server.wait();
        match status {
            Ok(s) if s.success() => {}
            other => return Err(KitError::Other(format!("bench client ({msg}) failed: {other:?}"))),
        }
    }
    Ok(())
}

/// Burst QoS: reliable, blocking, KeepAll (or KeepLast 100), volatile.
fn burst_qos(keep_all: bool) -> QosProfile {
    let history = if keep_all {
        History::KeepAll
    } else {
        History::KeepLast { depth: 100 }
    };
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Block)
        .history(history)
}

/// One-way burst of `count` JointStates as fast as `publish` returns, after
/// waiting for the receiver to announce itself on `lockstep/ready`.
fn burst_send(kit: &mut Kit) -> Result<(), KitError> {
    let count = kit.params().integer("count") as u64;
    let qos = burst_qos(kit.params().bool("keep_all"));
    let ready = kit.subscription::<Header>("lockstep/ready", qos::latched())?;
    let publ = kit.publisher::<JointState>("lockstep/burst", qos)?;
    let shutdown = kit.shutdown().clone();
    while !matches!(ready.take(), Ok(Some(_))) {
        if shutdown.requested() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // The ready sample proves the reader exists; give matching a moment.
    std::thread::sleep(Duration::from_millis(500));
    for step in 1..=count {
        publ.publish(JointState::request(step))
            .map_err(|e| KitError::Dds(format!("publish: {e}")))?;
    }
    println!("burst sent={count}");
    // Stay alive so the reliable writer can repair losses.
    while !shutdown.requested() {
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(())
}

fn burst_recv(kit: &mut Kit) -> Result<(), KitError> {
    let count = kit.params().integer("count") as u64;
    let idle = Duration::from_millis(kit.params().integer("idle_ms") as u64);
    let sub = kit.subscription::<JointState>("lockstep/burst", burst_qos(kit.params().bool("keep_all")))?;
    let ready = kit.publisher::<Header>("lockstep/ready", qos::latched())?;
    ready
        .publish(Header::request(0))
        .map_err(|e| KitError::Dds(format!("publish: {e}")))?;
    let (mut got, mut last, mut in_order) = (0u64, Instant::now(), true);
    let mut prev = 0;
    // Until the first sample, the sender may still be starting and
    // discovering us: the idle limit counts from the first sample on.
    const START_LIMIT: Duration = Duration::from_secs(60);
    while last.elapsed() < if got == 0 { START_LIMIT } else { idle } && got < count {
        match sub.take() {
            Ok(Some((m, _))) => {
                got += 1;
                in_order &= m.key() > prev;
                prev = m.key();
                last = Instant::now();
            }
            _ => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    println!("burst received={got} of {count} in_order={in_order}");
    Ok(())
}
