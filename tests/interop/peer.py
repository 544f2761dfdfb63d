"""Cyclone DDS peer that checks the Rust interop node (nodes/kit/src/bin/interop_node.rs).

(a) receives every standard and project message the node publishes and
    compares it field by field with the canonical value from the .msg files;
(b) publishes a JointState to the Rust subscriber, which reports its verdict;
(c) calls the Rust Reset service over rq/.../resetRequest, rr/.../resetReply
    with the rmw_cyclonedds framing (u64 client guid, i64 sequence number);
(d) decodes ros_discovery_info and finds the node's name;
(e) reads every endpoint's USER_DATA from Cyclone's built-in discovery topics
    and compares it with the REP-2011 type hash rosbags computes for its type
    (standard types from rosbags' own Jazzy definitions, toddler_msgs from the
    .msg files): `typehash=RIHS01_<sha256>;`, as rmw_dds_common writes it.
(f) with INTEROP_RECORDER_NODE set (the supervisor, run beside the interop
    node): every topic reader of that node's participant, the recorder's raw
    readers included, is listed under the node in ros_discovery_info, as
    `ros2 node info` and `ros2 topic info -v` need (an unlisted one shows as
    `_NODE_NAME_UNKNOWN_`).
(g) with INTEROP_RUN_DOMAIN set: an observer that is on that domain before
    `launch-scripts/learn.sh` starts a short run there is told of all four
    nodes in ros_discovery_info.
(h) there too: a run whose episode gets another writer's `episode` event
    (what a second supervisor on the domain would send) aborts that episode
    (the learner discards it) and stops before it becomes a row, keeps its
    bag as interrupted and names the domain.
(i) with INTEROP_FAULT_DOMAIN set, a run there: undecodable samples from a foreign writer on `joint_commands`
    and `imu` are skipped by nao_sim, the learner and the indicator, each
    warning once per topic, and the run completes.
(j) run first: a late `rt/rosout` reader with rcl's QoS profile gets the node's
    start-up record; with (e), the writer offers rcl's profile.
Prints one PASS/FAIL line per check, then "N passed, M failed".
"""

import dataclasses
import os
import signal
import subprocess
import sys
import tempfile
import time

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import Qos, Policy
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from rosidl import ROOT, Registry, diff

NS = os.environ.get("INTEROP_NS", "/interop")
NODE = os.environ.get("INTEROP_NODE", "interop_node")
TIMEOUT = float(os.environ.get("INTEROP_TIMEOUT", "20"))

RELIABLE = Qos(Policy.Reliability.Reliable(max_blocking_time=1_000_000_000), Policy.Durability.Volatile, Policy.History.KeepLast(10))
EVENT = Qos(Policy.Reliability.Reliable(max_blocking_time=1_000_000_000), Policy.Durability.TransientLocal, Policy.History.KeepLast(10))
LATCHED = Qos(Policy.Reliability.Reliable(max_blocking_time=1_000_000_000), Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
# rcl's rcl_qos_profile_rosout_default, what rclcpp nodes offer on /rosout.
ROSOUT = Qos(Policy.Reliability.Reliable(max_blocking_time=1_000_000_000), Policy.Durability.TransientLocal,
             Policy.History.KeepLast(1000), Policy.Lifespan(10_000_000_000))
# ros_discovery_info is keyless, so a KeepLast(N) reader keeps the last N
# samples of all participants together, and a node publishes one per endpoint
# it creates (20-30 at start-up): such a reader that has not read yet loses
# whole nodes. rmw_cyclonedds reads this topic with KEEP_ALL; so does this.
DISCOVERY = Qos(Policy.Reliability.Reliable(max_blocking_time=1_000_000_000), Policy.Durability.TransientLocal, Policy.History.KeepAll)

results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(f"{'PASS' if ok else 'FAIL'} {name}{': ' + detail if detail else ''}", flush=True)


def first_sample(reader, accept=lambda s: True, timeout=TIMEOUT):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for s in reader.take(N=16):
            if accept(s):
                return s
        time.sleep(0.02)
    return None


def message_types():
    out = [f"toddler_msgs/{p.stem}" for p in sorted((ROOT / "msg").glob("*.msg"))]
    out += [f"{p.parent.parent.name}/{p.stem}" for p in sorted((ROOT / "ros").glob("*/msg/*.msg"))]
    return out


def topic(ns, rel):
    return "rt" + (ns if ns != "/" else "") + "/" + rel


def learn_run(domain, bags, episodes, each, limit, log=subprocess.DEVNULL):
    """Runs launch-scripts/learn.sh (30 s episodes unless `episodes` is a
    pair (episodes, seconds)) on `domain` with its bags under `bags`, calling
    `each()` every 10 ms until it exits or `limit` seconds pass; then stops
    its process group if it still runs. Returns its exit status."""
    n, secs = episodes if isinstance(episodes, tuple) else (episodes, 30)
    run = subprocess.Popen(
        [str(ROOT.parent / "launch-scripts" / "learn.sh"), "--episodes", str(n), "--episode-secs", str(secs),
         "--no-idle-poll", "--bags", bags, "--domain", str(domain)],
        stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    end = time.monotonic() + limit
    try:
        while run.poll() is None and time.monotonic() < end:
            each()
            time.sleep(0.01)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGTERM)
        run.wait()
    return run.returncode


def main():
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    reg = Registry()

    # (j) first, within the records' 10 s lifespan: a /rosout reader with
    # rcl's profile (what an rclcpp reader with RosoutQoS asks for) that
    # joins once the node publishes, after its start-up record, gets that
    # record from the writer's history.
    @dataclasses.dataclass
    class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
        stamp: reg.get("builtin_interfaces/Time")
        level: t.uint8
        name: str
        msg: str
        file: str
        function: str
        line: t.uint32

    logger = (NS.strip("/").replace("/", ".") + "." if NS != "/" else "") + NODE
    published = DataReader(dp, Topic(dp, topic(NS, "interop/std_msgs_String"), reg.get("std_msgs/String")), qos=RELIABLE)
    check("the node publishes before /rosout is read", first_sample(published) is not None, "interop/std_msgs_String")
    rosout_r = DataReader(dp, Topic(dp, "rt/rosout", Log), qos=ROSOUT)
    up = first_sample(rosout_r, accept=lambda r: r.name == logger and " up on ROS_DOMAIN_ID" in r.msg)
    check("a late rt/rosout reader with rcl's QoS gets the node's start-up record", up is not None,
          up.msg if up else f"no record from {logger}")

    # (a) Rust -> Cyclone, every message type
    readers = {}
    for full in message_types():
        pkg, name = full.split("/")
        cls = reg.get(full)
        readers[full] = DataReader(dp, Topic(dp, topic(NS, f"interop/{pkg}_{name}"), cls), qos=RELIABLE)
    for full, reader in readers.items():
        got = first_sample(reader)
        want = reg.canonical(full)
        if got is None:
            check(f"receive {full}", False, "no sample")
        else:
            d = diff(got, want)
            check(f"receive {full}", d is None, d or "all fields equal")

    # (b) Cyclone -> Rust: the node compares with its own canonical JointState
    js = reg.get("sensor_msgs/JointState")
    string = reg.get("std_msgs/String")
    cmd_w = DataWriter(dp, Topic(dp, topic(NS, "interop/py_cmd"), js), qos=RELIABLE)
    verdict_r = DataReader(dp, Topic(dp, topic(NS, "interop/py_verdict"), string), qos=RELIABLE)
    verdict, end = None, time.monotonic() + TIMEOUT
    while verdict is None and time.monotonic() < end:
        cmd_w.write(reg.canonical("sensor_msgs/JointState"))
        verdict = first_sample(verdict_r, timeout=0.2)
    check("publish sensor_msgs/JointState to Rust", verdict is not None and verdict.data == "py_cmd ok",
          verdict.data if verdict else "no verdict")

    # (c) service call, Cyclone service mapping
    guid, seq = 0x1122334455667788, 7
    req_t = reg.get("toddler_msgs/srv/Reset_Request", (("guid", t.uint64), ("seq", t.int64)))
    resp_t = reg.get("toddler_msgs/srv/Reset_Response", (("guid", t.uint64), ("seq", t.int64)))
    service = (NS if NS != "/" else "") + f"/{NODE}/reset"
    req_w = DataWriter(dp, Topic(dp, f"rq{service}Request", req_t), qos=RELIABLE)
    resp_r = DataReader(dp, Topic(dp, f"rr{service}Reply", resp_t), qos=RELIABLE)
    request = reg.canonical("toddler_msgs/srv/Reset_Request", {"guid": guid, "seq": seq})
    reply, end = None, time.monotonic() + TIMEOUT
    while reply is None and time.monotonic() < end:
        req_w.write(request)  # re-sent until answered: the request may precede matching
        reply = first_sample(resp_r, accept=lambda r: r.guid == guid, timeout=0.3)
    if reply is None:
        check(f"call {service} (toddler_msgs/srv/Reset)", False, "no reply")
    else:
        want = reg.canonical("toddler_msgs/srv/Reset_Response", {"guid": guid, "seq": seq})
        d = diff(reply, want)
        check(f"call {service} (toddler_msgs/srv/Reset)", d is None, d or "reply equals the canonical response")

    # (d) ros_discovery_info (Jazzy layout: 16-byte Gid)
    @dataclasses.dataclass
    class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
        data: t.array[t.uint8, 16]

    @dataclasses.dataclass
    class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
        node_namespace: str
        node_name: str
        reader_gid_seq: t.sequence[Gid]
        writer_gid_seq: t.sequence[Gid]

    @dataclasses.dataclass
    class ParticipantEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
        gid: Gid
        node_entities_info_seq: t.sequence[NodeEntitiesInfo]

    info_r = DataReader(dp, Topic(dp, "ros_discovery_info", ParticipantEntitiesInfo), qos=DISCOVERY)
    latest = {}  # participant gid -> its newest ParticipantEntitiesInfo

    def node_info(ns, name, good):
        """The node's entry in its participant's newest info, once `good`
        holds for it (or the last one seen at the timeout): (info, node)."""
        found, end = None, time.monotonic() + TIMEOUT
        while time.monotonic() < end:
            for s in info_r.take(N=64):
                if isinstance(s, ParticipantEntitiesInfo):  # not a writer-gone notice
                    latest[bytes(s.gid.data)] = s
            for s in latest.values():
                for n in s.node_entities_info_seq:
                    if (n.node_namespace, n.node_name) == (ns, name):
                        found = (s, n)
                        if good(n):
                            return found
            time.sleep(0.05)
        return found

    got = node_info(NS, NODE, lambda n: len(n.writer_gid_seq) >= len(readers))
    if got is None:
        check("ros_discovery_info lists our node", False, f"{NS} {NODE} not found")
    else:
        n = got[1]
        check("ros_discovery_info lists our node", len(n.writer_gid_seq) >= len(readers),
              f"ns={n.node_namespace} name={n.node_name} readers={len(n.reader_gid_seq)} writers={len(n.writer_gid_seq)}")

    # (e) type hashes in USER_DATA
    store = get_typestore(Stores.ROS2_JAZZY)
    for p in sorted((ROOT / "msg").glob("*.msg")):
        store.register(get_types_from_msg(p.read_text(), f"toddler_msgs/msg/{p.stem}"))

    def endpoints(kind, wanted):
        found, end = {}, time.monotonic() + TIMEOUT
        reader = BuiltinDataReader(dp, kind)
        while len(found) < len(wanted) and time.monotonic() < end:
            for e in reader.take(N=256):
                if e.topic_name in wanted:
                    found[e.topic_name] = e
            time.sleep(0.05)
        return found

    def check_hash(what, endpoint, ros_type):
        want = f"typehash={store.hash_rihs01(ros_type)};".encode()
        if endpoint is None:
            check(f"type hash of {what}", False, "endpoint not discovered")
            return
        got = endpoint.qos[Policy.Userdata].data if Policy.Userdata in endpoint.qos else None
        check(f"type hash of {what}", got == want, got.decode(errors="replace") if got else "no USER_DATA")

    pub_topics = {topic(NS, f"interop/{f.replace('/', '_')}"): f for f in message_types()}
    # the writers ros2-client creates for every node
    pub_topics.update({"rt/rosout": "rcl_interfaces/Log", "rt/parameter_events": "rcl_interfaces/ParameterEvent"})
    pubs = endpoints(BuiltinTopicDcpsPublication, pub_topics)
    for name, full in pub_topics.items():
        pkg, ty = full.split("/")
        check_hash(f"writer {name} ({pkg}/msg/{ty})", pubs.get(name), f"{pkg}/msg/{ty}")
    # rt/rosout's offered QoS is rcl's (the history depth is not announced).
    rosout_w = pubs.get("rt/rosout")
    offered = {p: rosout_w.qos[p] if rosout_w and p in rosout_w.qos else None
               for p in (Policy.Reliability, Policy.Durability, Policy.Lifespan)}
    check("rt/rosout offers rcl's reliability, durability and lifespan",
          isinstance(offered[Policy.Reliability], Policy.Reliability.Reliable)
          and offered[Policy.Durability] == Policy.Durability.TransientLocal
          and offered[Policy.Lifespan] == Policy.Lifespan(10_000_000_000), str(offered))
    cmd = topic(NS, "interop/py_cmd")
    subs = endpoints(BuiltinTopicDcpsSubscription, {cmd})
    check_hash(f"reader {cmd} (sensor_msgs/msg/JointState)", subs.get(cmd), "sensor_msgs/msg/JointState")

    # (f) the recorder's readers in ros_discovery_info
    recorder = os.environ.get("INTEROP_RECORDER_NODE")
    if recorder:
        # Its participant, then its topic readers as discovery shows them,
        # until all the recorder makes are there (14: every recorded topic
        # but its own `episode`).
        got = node_info("/", recorder, lambda n: True)
        subs = {}
        if got is not None:
            participant = bytes(got[0].gid.data)
            reader, end = BuiltinDataReader(dp, BuiltinTopicDcpsSubscription), time.monotonic() + TIMEOUT
            while len(subs) < 14 and time.monotonic() < end:
                for e in reader.take(N=256):
                    if e.participant_key.bytes == participant and e.topic_name.startswith("rt/"):
                        subs[e.key.bytes] = e.topic_name
                time.sleep(0.05)
            got = node_info("/", recorder, lambda n: set(subs) <= {bytes(g.data) for g in n.reader_gid_seq})
        if got is None:
            check(f"ros_discovery_info lists /{recorder}", False, "not found")
        else:
            listed = {bytes(g.data) for g in got[1].reader_gid_seq}
            missing = sorted(name for key, name in subs.items() if key not in listed)
            check(f"every topic reader of /{recorder} is listed under it in ros_discovery_info",
                  len(subs) >= 14 and not missing,
                  f"{len(subs)} readers, unlisted: {', '.join(missing) or 'none'}")

    # (g) an observer on the domain before a run starts (a `ros2 daemon`
    # left running) gets every node's ros_discovery_info through the burst
    # of start-up samples: a short run of the real launch script on a domain
    # of its own.
    run_domain = os.environ.get("INTEROP_RUN_DOMAIN")
    if run_domain:
        dp_run = DomainParticipant(int(run_domain))
        run_r = DataReader(dp_run, Topic(dp_run, "ros_discovery_info", ParticipantEntitiesInfo), qos=DISCOVERY)
        want = {"nao_sim", "learner", "stability_indicator", "supervisor"}
        listed = set()

        def note_listed():
            for s in run_r.take(N=64):
                if isinstance(s, ParticipantEntitiesInfo):  # not a writer-gone notice
                    listed.update(n.node_name for n in s.node_entities_info_seq)

        with tempfile.TemporaryDirectory() as bags:
            rc = learn_run(run_domain, bags, (1, 1), note_listed, 4 * TIMEOUT)
        check("an observer there before a run starts gets every node's ros_discovery_info",
              want <= listed and rc == 0, f"run exit {rc}, listed {sorted(listed)}")

    # (h) another run's supervisor taking part in an episode: a Cyclone
    # writer of `episode` that appears while episode 1 runs (a writer there
    # from the start would stop the run before its first episode instead)
    # and sends an END of an episode no node of the run knows.
    if run_domain:
        with tempfile.TemporaryDirectory() as bags, tempfile.TemporaryFile("w+") as log:
            run_dir = os.path.join(bags, "seed1")
            writers = []

            def send_other_end():
                if not writers and os.path.exists(os.path.join(run_dir, "episode_0001.mcap.part")):
                    ev_cls = reg.get("toddler_msgs/EpisodeEvent")
                    other = dataclasses.replace(reg.canonical("toddler_msgs/EpisodeEvent"), run_id="other",
                                                episode=999, attempt=7, phase=1)
                    writers.append(DataWriter(dp_run, Topic(dp_run, "rt/episode", ev_cls), qos=EVENT))
                    writers[0].write(other)

            rc = learn_run(run_domain, bags, 4, send_other_end, 6 * TIMEOUT, log)
            sent = bool(writers)
            log.seek(0)
            text = log.read()
            rows = open(os.path.join(run_dir, "summary.jsonl")).read().splitlines() if sent else []
            files = sorted(os.listdir(run_dir)) if sent else []
            n = len(rows)
            stopped = f"another run is on ROS_DOMAIN_ID {run_domain}" in text and \
                f"its supervisor took part in episode {n}" in text
            kept = f"episode_{n:04d}.interrupted.mcap" in files and f"episode_{n:04d}.mcap" not in files
            # Aborted before its END: the learner learned nothing of it.
            discarded = f"episode {n} aborted (another run took part in episode {n}): discarded" in text
            check("a run another supervisor takes part in aborts that episode and stops, its bag kept as interrupted",
                  sent and rc != 0 and n >= 1 and stopped and kept and discarded,
                  f"event sent {sent}, run exit {rc}, {n} rows, files {files}, "
                  f"log tail {text[-600:]!r}")

    # (i) a foreign writer's undecodable samples (a JointState and an Imu
    # type name with another layout) on the lockstep's topics mid-episode:
    # every node skips them with a warning and the run completes. A domain of
    # its own: (h)'s `episode` writer stays on run_domain.
    fault_domain = os.environ.get("INTEROP_FAULT_DOMAIN")
    if fault_domain:
        @dataclasses.dataclass
        class BadJointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
            sec: t.int32

        @dataclasses.dataclass
        class BadImu(IdlStruct, typename="sensor_msgs::msg::dds_::Imu_"):
            sec: t.int32

        dp_bad = DomainParticipant(int(fault_domain))
        with tempfile.TemporaryDirectory() as bags, tempfile.TemporaryFile("w+") as log:
            part = os.path.join(bags, "seed1", "episode_0000.mcap.part")
            writers = []

            def send_bad():
                if not writers and os.path.exists(part):
                    writers.extend(DataWriter(dp_bad, Topic(dp_bad, f"rt/{name}", cls), qos=RELIABLE)
                                   for name, cls in (("joint_commands", BadJointState), ("imu", BadImu)))
                if writers:
                    writers[0].write(BadJointState(sec=1))
                    writers[1].write(BadImu(sec=1))

            rc = learn_run(fault_domain, bags, 1, send_bad, 6 * TIMEOUT, log)
            log.seek(0)
            text = log.read()
            lines = text.splitlines()
            wanted = (("nao_sim", "joint_commands"), ("learner", "imu"), ("stability_indicator", "imu"))
            # One warning per node and topic, however many come (the rest at
            # debug level).
            counts = {f"{node} {name}": sum(f"[{node}]" in line and f"{name}: an undecodable sample skipped" in line
                                            for line in lines)
                      for node, name in wanted}
            check("undecodable samples of a foreign writer are skipped by every node, warned once, and the run completes",
                  bool(writers) and rc == 0 and set(counts.values()) == {1},
                  f"writers {bool(writers)}, run exit {rc}, warnings {counts}, "
                  f"log tail {text[-600:]!r}")

    passed = sum(results)
    print(f"{passed} passed, {len(results) - passed} failed")
    return 0 if passed == len(results) and results else 1


if __name__ == "__main__":
    sys.exit(main())
