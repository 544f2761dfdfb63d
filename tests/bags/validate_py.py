#!/usr/bin/env python3
"""Validates toddler episode bags with PyPI `mcap` + `mcap-ros2-support`.

For every bag:
- structure, read sequentially with CRCs on: magic, every record framed,
  chunk CRCs, data-section CRC (DataEnd), summary CRC (Footer, computed here);
  every chunk zstd-compressed; each chunk's start/end time equal to the min/max
  log time of the messages inside it; no empty chunk;
- header profile `ros2`; a summary section with Statistics whose message,
  channel, schema, chunk and metadata counts, start/end times and per-channel
  counts equal what the file holds;
- every schema `ros2msg` named pkg/msg/Type, every channel `cdr` with
  `offered_qos_profiles` metadata and a `topic_type_hash` equal to the
  REP-2011 hash that rosbags (`Typestore.hash_rihs01`) computes from the
  schema text in the file;
- **no chunk index starts before the first message** (an empty first chunk
  makes Lichtblick/Foxglove play from 1970 and leave plots empty), nor ends
  after the last;
- metadata records `episode` (first) and `episode_end` (last), read back through
  the metadata indexes;
- every message decoded through the summary (SeekingReader) with the decoder
  mcap-ros2-support builds from the ros2msg text in the file, then encoded
  again with mcap-ros2-support's encoder: the bytes must equal the payload
  (no trailing bytes, schema text and payload agree); log_time ==
  publish_time; CDR encapsulation header 00 01 00 00; every `header.stamp` in
  the message (nested ones too, e.g. TFMessage transforms) == log_time; Clock's
  `clock` == log_time;
- optional: per-topic counts (--expect) and a field-by-field comparison with
  the JSON-lines sidecar (--sidecar).
"""

from __future__ import annotations

import sys
import zlib
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
from common import Failure  # noqa: E402

from mcap.reader import SeekingReader  # noqa: E402
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, Metadata, MetadataIndex, Schema, Statistics  # noqa: E402
from mcap.stream_reader import StreamReader, breakup_chunk  # noqa: E402
from mcap_ros2._dynamic import serialize_dynamic  # noqa: E402  (the encoder mcap_ros2.writer uses)
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402  (the REP-2011 hash peer)

CDR_LE = b"\x00\x01\x00\x00"
MAGIC_LEN = 8


def to_py(v: Any) -> Any:
    """mcap-ros2-support messages are dynamic classes with __slots__."""
    if hasattr(v, "__slots__") and not isinstance(v, (str, bytes)):
        return {k: getattr(v, k) for k in v.__slots__}
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    return v


def stamps(v: Any, path: str = ""):
    """Yields (path, ns) for every std_msgs/Header found in a decoded message."""
    if isinstance(v, (list, tuple)):
        for i, x in enumerate(v):
            yield from stamps(x, f"{path}[{i}]")
        return
    if not hasattr(v, "__slots__") or isinstance(v, (str, bytes)):
        return
    for k in v.__slots__:
        x = getattr(v, k)
        if k == "header" and hasattr(x, "__slots__") and "stamp" in x.__slots__:
            yield f"{path}.header.stamp", x.stamp.sec * 1_000_000_000 + x.stamp.nanosec
        elif hasattr(x, "__slots__") or isinstance(x, (list, tuple)):
            yield from stamps(x, f"{path}.{k}")


def type_hash(schema: Any) -> str:
    """rosbags' REP-2011 hash of a schema's type, from the schema text only."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(schema.data.decode(), schema.name))
    return store.hash_rihs01(schema.name)


def structure(bag: Path) -> dict[str, Any]:
    """Sequential pass over every record, CRCs validated."""
    data = bag.read_bytes()
    info: dict[str, Any] = {
        "chunks": [], "chunk_indexes": [], "metadata": [], "metadata_indexes": [], "statistics": None,
        "schemas": {}, "channels": {}, "messages": 0, "header": None, "footer": None,
    }
    reader = StreamReader(str(bag), emit_chunks=True, validate_crcs=True, record_size_limit=1 << 30)
    chunk_offsets_seen = 0
    for rec in reader.records:
        if isinstance(rec, Header):
            info["header"] = rec
        elif isinstance(rec, Chunk):
            chunk_offsets_seen += 1
            if rec.compression != "zstd":
                raise Failure(f"chunk {len(info['chunks'])}: compression {rec.compression!r}, expected zstd")
            inner = breakup_chunk(rec, validate_crc=True)
            times = [r.log_time for r in inner if isinstance(r, Message)]
            for r in inner:
                if isinstance(r, Message):
                    info["messages"] += 1
                elif isinstance(r, Schema):
                    info["schemas"][r.id] = r
                elif isinstance(r, Channel):
                    info["channels"][r.id] = r
            if not times:
                raise Failure(f"chunk {len(info['chunks'])} holds no messages (start/end time {rec.message_start_time}/{rec.message_end_time})")
            if (rec.message_start_time, rec.message_end_time) != (min(times), max(times)):
                raise Failure(
                    f"chunk {len(info['chunks'])}: start/end {rec.message_start_time}/{rec.message_end_time} "
                    f"!= its messages' {min(times)}/{max(times)}"
                )
            info["chunks"].append(rec)
        elif isinstance(rec, Message):
            raise Failure("message record outside a chunk (expected every message in a zstd chunk)")
        elif isinstance(rec, Schema):
            info["schemas"][rec.id] = rec
        elif isinstance(rec, Channel):
            info["channels"][rec.id] = rec
        elif isinstance(rec, ChunkIndex):
            info["chunk_indexes"].append(rec)
        elif isinstance(rec, Metadata):
            info["metadata"].append(rec)
        elif isinstance(rec, MetadataIndex):
            info["metadata_indexes"].append(rec)
        elif isinstance(rec, Statistics):
            info["statistics"] = rec
        elif isinstance(rec, Footer):
            info["footer"] = rec
    footer = info["footer"]
    if footer is None:
        raise Failure("no Footer record")
    if footer.summary_start == 0:
        raise Failure("no summary section (Footer.summary_start = 0)")
    if footer.summary_crc != 0:
        crc = zlib.crc32(data[footer.summary_start : len(data) - MAGIC_LEN - 4])
        if crc != footer.summary_crc:
            raise Failure(f"summary CRC mismatch: footer {footer.summary_crc:08x}, computed {crc:08x}")
    return info


def validate(bag: Path, args: Any) -> str:
    info = structure(bag)
    header = info["header"]
    if header.profile != "ros2":
        raise Failure(f"header profile {header.profile!r}, expected 'ros2'")

    with open(bag, "rb") as f:
        reader = SeekingReader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None:
            raise Failure("no summary section")
        stats = summary.statistics
        if stats is None:
            raise Failure("no Statistics record in the summary")
        for sid, s in summary.schemas.items():
            if s.encoding != "ros2msg":
                raise Failure(f"schema {s.name}: encoding {s.encoding!r}, expected ros2msg")
            if s.name.count("/") != 2 or "/msg/" not in s.name:
                raise Failure(f"schema name {s.name!r} is not pkg/msg/Type")
        for cid, ch in summary.channels.items():
            if ch.message_encoding != "cdr":
                raise Failure(f"{ch.topic}: message_encoding {ch.message_encoding!r}, expected cdr")
            if ch.schema_id not in summary.schemas:
                raise Failure(f"{ch.topic}: schema id {ch.schema_id} not in the summary")
            if "offered_qos_profiles" not in ch.metadata:
                raise Failure(f"{ch.topic}: no offered_qos_profiles channel metadata")
            schema = summary.schemas[ch.schema_id]
            want = type_hash(schema)
            if ch.metadata.get("topic_type_hash") != want:
                raise Failure(f"{ch.topic}: topic_type_hash {ch.metadata.get('topic_type_hash')!r}, rosbags says {want}")
        if set(summary.channels) != set(info["channels"]) or set(summary.schemas) != set(info["schemas"]):
            raise Failure("summary channels/schemas differ from those in the data section")

        # Statistics vs the file.
        if stats.message_count != info["messages"]:
            raise Failure(f"Statistics.message_count {stats.message_count}, file holds {info['messages']}")
        for name, got, want in [
            ("chunk_count", stats.chunk_count, len(info["chunks"])),
            ("metadata_count", stats.metadata_count, len(info["metadata"])),
            ("channel_count", stats.channel_count, len(summary.channels)),
            ("schema_count", stats.schema_count, len(summary.schemas)),
        ]:
            if got != want:
                raise Failure(f"Statistics.{name} {got}, file holds {want}")
        if len(summary.chunk_indexes) != len(info["chunks"]):
            raise Failure(f"{len(summary.chunk_indexes)} chunk indexes for {len(info['chunks'])} chunks")

        # No chunk index before the first message (or after the last).
        for i, ci in enumerate(summary.chunk_indexes):
            if ci.compression != "zstd":
                raise Failure(f"chunk index {i}: compression {ci.compression!r}")
            if ci.message_start_time < stats.message_start_time or ci.message_end_time > stats.message_end_time:
                raise Failure(
                    f"chunk index {i} spans {ci.message_start_time}..{ci.message_end_time}, outside the messages' "
                    f"{stats.message_start_time}..{stats.message_end_time} (an empty or misdated chunk: viewers start the timeline there)"
                )
            if ci.message_start_time > ci.message_end_time:
                raise Failure(f"chunk index {i}: start {ci.message_start_time} after end {ci.message_end_time}")
            c = info["chunks"][i]
            if (c.message_start_time, c.message_end_time, c.uncompressed_size) != (
                ci.message_start_time, ci.message_end_time, ci.uncompressed_size
            ):
                raise Failure(f"chunk index {i} does not match chunk {i}")

        # Metadata, through the indexes.
        meta = list(reader.iter_metadata())
        names = [m.name for m in meta]
        if len(summary.metadata_indexes) != len(info["metadata"]) or len(meta) != len(info["metadata"]):
            raise Failure(f"{len(summary.metadata_indexes)} metadata indexes for {len(info['metadata'])} metadata records")
        if not names or names[0] != "episode" or names[-1] != "episode_end":
            raise Failure(f"metadata records {names}, expected 'episode' first and 'episode_end' last")

        # Decode every message.
        counts: Counter[str] = Counter()
        per_channel: Counter[int] = Counter()
        decoded: dict[str, list[tuple[int, Any]]] = defaultdict(list)
        first = last = None
        prev = -1
        encoders: dict[int, Any] = {}
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            where = f"{channel.topic} message at log_time {message.log_time}"
            if message.log_time < prev:
                raise Failure(f"{where}: not in log-time order")
            prev = message.log_time
            if message.log_time != message.publish_time:
                raise Failure(f"{where}: publish_time {message.publish_time} != log_time")
            if message.data[:4] != CDR_LE:
                raise Failure(f"{where}: CDR header {message.data[:4].hex(' ')}, expected 00 01 00 00")
            # Static transforms are timeless (stamp 0, published once by
            # nao_sim); each file carries a copy at its episode's start.
            for path, ns in ([] if channel.topic.endswith("/tf_static") else stamps(msg)):
                if ns != message.log_time:
                    raise Failure(f"{where}: {path} = {ns} != log_time")
            if schema.id not in encoders:
                encoders[schema.id] = serialize_dynamic(schema.name, schema.data.decode())[schema.name]
            again = bytes(encoders[schema.id](msg))
            if again != message.data:
                raise Failure(
                    f"{where}: re-encoding the decoded {schema.name} gives {len(again)} bytes, the payload has "
                    f"{len(message.data)} (trailing bytes, or payload and schema text disagree)"
                )
            if schema.name == "rosgraph_msgs/msg/Clock":
                ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
                if ns != message.log_time:
                    raise Failure(f"{where}: clock = {ns} != log_time")
            counts[channel.topic] += 1
            per_channel[channel.id] += 1
            decoded[channel.topic].append((message.log_time, msg))
            first = message.log_time if first is None else first
            last = message.log_time
        total = sum(counts.values())
        if total != stats.message_count:
            raise Failure(f"decoded {total} messages, Statistics says {stats.message_count}")
        if dict(per_channel) != {k: v for k, v in stats.channel_message_counts.items() if v}:
            raise Failure(f"per-channel counts {dict(per_channel)} != Statistics {stats.channel_message_counts}")
        if (first, last) != (stats.message_start_time, stats.message_end_time):
            raise Failure(f"messages span {first}..{last}, Statistics says {stats.message_start_time}..{stats.message_end_time}")
        if summary.chunk_indexes and min(ci.message_start_time for ci in summary.chunk_indexes) != first:
            raise Failure("earliest chunk index start differs from the first message's log time")

    common.check_counts(dict(counts), common.parse_expect(args.expect), args.expect_subset)
    compared = 0
    sidecar = common.sidecar_for(bag, args.sidecar, args.n_bags)
    if sidecar:
        compared = common.compare_with_sidecar(decoded, common.load_sidecar(sidecar), to_py)
    secs = (last - first) / 1e9 if total else 0.0
    return (
        f"{total} messages decoded on {len(counts)} topics, {len(summary.schemas)} ros2msg schemas, "
        f"{len(info['chunks'])} zstd chunks, {secs:.2f} s, metadata {names}"
        + (f", {compared}/{total} equal to the sidecar" if sidecar else "")
        + f" [{header.library}]"
    )


def main() -> None:
    args = common.parse_args(__doc__.splitlines()[0])
    args.n_bags = len(common.bag_paths(args.bags))
    common.run(validate, args, "validate_py (mcap + mcap-ros2-support)")


if __name__ == "__main__":
    main()
