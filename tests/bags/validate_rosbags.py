#!/usr/bin/env python3
"""Validates toddler episode bags with PyPI `rosbags` (its own pure-Python
MCAP reader and CDR codec, independent of the mcap packages).

For every bag:
- opens the bare .mcap file as a rosbag2 (`rosbags.rosbag2.Reader`, no
  metadata.yaml), storage must report every message count of the Statistics;
- typestore `Stores.EMPTY`: message types come **only** from the ros2msg
  schema text in the file (`get_types_from_msg` per connection), never from
  rosbags' built-in ROS distributions;
- every connection: serialization format `cdr` and `offered_qos_profiles`
  that rosbags parses into Qos objects (history keep-last with depth >= 1,
  reliability and durability known values); /robot_description and /tf_static
  must be transient local (latched), so replay re-latches them;
- deserialises every message; then serialises it again with rosbags and
  requires the bytes to equal the recorded payload exactly (catches trailing
  bytes, padding and any field the schema text and the payload disagree on);
- optional: per-topic counts (--expect) and field-by-field comparison with the
  JSON-lines sidecar (--sidecar).
"""

from __future__ import annotations

import dataclasses
import sys
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
from common import Failure  # noqa: E402

import numpy as np  # noqa: E402
from rosbags.interfaces import ConnectionExtRosbag2, MessageDefinitionFormat  # noqa: E402
from rosbags.interfaces import QosDurability, QosHistory, QosReliability  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

# Also under a namespace (/run7/tf_static).
LATCHED_TOPICS = ("/robot_description", "/tf_static")


def make_to_py(typestore: Any):
    def to_py(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, np.generic):
            return v.item()
        if dataclasses.is_dataclass(v):
            # Only the wire fields: rosbags also makes the .msg constants
            # (PHASE_START, ...) dataclass fields.
            _consts, fields = typestore.fielddefs[v.__msgtype__]
            return {name: getattr(v, name) for name, _ in fields}
        return v

    return to_py


def validate(bag: Path, args: Any) -> str:
    typestore = get_typestore(Stores.EMPTY)
    counts: Counter[str] = Counter()
    decoded: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    qos_seen = {}
    with Reader(bag) as reader:
        conns = reader.connections
        if not conns:
            raise Failure("no connections")
        types = {}
        for c in conns:
            if c.msgdef.format != MessageDefinitionFormat.MSG:
                raise Failure(f"{c.topic}: message definition format {c.msgdef.format}, expected MSG (ros2msg)")
            types.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            ext = c.ext
            if not isinstance(ext, ConnectionExtRosbag2) or ext.serialization_format != "cdr":
                raise Failure(f"{c.topic}: not a cdr rosbag2 connection ({ext})")
            if not ext.offered_qos_profiles:
                raise Failure(f"{c.topic}: no offered_qos_profiles parsed")
            for q in ext.offered_qos_profiles:
                if q.history != QosHistory.KEEP_LAST or q.depth < 1:
                    raise Failure(f"{c.topic}: QoS history {q.history} depth {q.depth}")
                if q.reliability not in (QosReliability.RELIABLE, QosReliability.BEST_EFFORT):
                    raise Failure(f"{c.topic}: QoS reliability {q.reliability}")
                if q.durability not in (QosDurability.TRANSIENT_LOCAL, QosDurability.VOLATILE):
                    raise Failure(f"{c.topic}: QoS durability {q.durability}")
                if c.topic.endswith(LATCHED_TOPICS) and q.durability != QosDurability.TRANSIENT_LOCAL:
                    raise Failure(f"{c.topic}: must be transient local (latched), QoS says {q.durability.name}")
            qos_seen[c.topic] = ext.offered_qos_profiles[0]
        typestore.register(types)
        by_id = {c.id: c for c in conns}
        prev = -1
        for conn, t, raw in reader.messages():
            raw = bytes(raw)
            where = f"{conn.topic} message at {t}"
            if t < prev:
                raise Failure(f"{where}: not in time order")
            prev = t
            try:
                msg = typestore.deserialize_cdr(raw, conn.msgtype)
            except Exception as e:
                raise Failure(f"{where}: rosbags cannot deserialise {conn.msgtype}: {e}") from e
            again = bytes(typestore.serialize_cdr(msg, conn.msgtype))
            if again != raw:
                raise Failure(
                    f"{where}: re-serialised {conn.msgtype} differs from the recorded payload "
                    f"({len(again)} vs {len(raw)} bytes, first difference at byte "
                    f"{next((i for i, (a, b) in enumerate(zip(again, raw)) if a != b), min(len(again), len(raw)))})"
                )
            counts[conn.topic] += 1
            decoded[conn.topic].append((t, msg))
        total = sum(counts.values())
        if total != reader.message_count:
            raise Failure(f"read {total} messages, the bag's statistics say {reader.message_count}")
        for c in conns:
            if counts[c.topic] != sum(x.msgcount for x in conns if x.topic == c.topic):
                raise Failure(f"{c.topic}: read {counts[c.topic]}, statistics say {c.msgcount}")
        del by_id

    common.check_counts(dict(counts), common.parse_expect(args.expect), args.expect_subset)
    sidecar = common.sidecar_for(bag, args.sidecar, args.n_bags)
    compared = 0
    if sidecar:
        compared = common.compare_with_sidecar(decoded, common.load_sidecar(sidecar), make_to_py(typestore))
    latched = ",".join(sorted(t for t, q in qos_seen.items() if q.durability == QosDurability.TRANSIENT_LOCAL))
    return (
        f"{total} messages deserialised and re-serialised byte-exact on {len(counts)} topics, "
        f"{len(types)} types from the file only, QoS parsed on {len(qos_seen)} channels (transient local: {latched})"
        + (f", {compared}/{total} equal to the sidecar" if sidecar else "")
    )


def main() -> None:
    args = common.parse_args(__doc__.splitlines()[0])
    args.n_bags = len(common.bag_paths(args.bags))
    common.run(validate, args, "validate_rosbags (rosbags, Stores.EMPTY)")


if __name__ == "__main__":
    main()
