#!/usr/bin/env python3
"""Checks Foxglove/Lichtblick layout JSON files against a recorded bag.

    check_layout.py --bag BAG LAYOUT.json...

For every layout (either format: Foxglove's `{"version", "content"}` or the
older `configById`/`layout`):
- it parses as JSON, and has at least one 3D panel and one Plot panel;
- every Plot series path (`/topic.field[idx].sub`) names a topic recorded in
  the bag, and a field chain that exists in that topic's ros2msg definition
  (taken from the bag's schema), with in-range indexes on fixed-size arrays
  and a numeric leaf;
- every 3D panel shows /robot_description (visible: true; Lichtblick hides
  it by default) and its frames (followTf, fixedFrame, each layer's frameId)
  are TF frames of the bag.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

NUMERIC = {"bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32", "float64"}
PRIMITIVE = NUMERIC | {"string", "wstring"}
SEP = "=" * 80


def parse_schema(name: str, text: str) -> dict[str, dict[str, tuple[str, str | None]]]:
    """{ 'pkg/Type': {field: (base type, array suffix or None)} } for a ros2msg text."""
    pkg, _, typ = name.partition("/msg/")
    sections = text.split("\n" + SEP + "\n") if not text.startswith(SEP) else text.split(SEP + "\n")
    out: dict[str, dict[str, tuple[str, str | None]]] = {}
    for i, sec in enumerate(sections):
        lines = sec.splitlines()
        if i == 0:
            cur = f"{pkg}/{typ}"
        else:
            head = lines.pop(0).strip()
            if not head.startswith("MSG: "):
                raise SystemExit(f"schema {name}: section without 'MSG:' line: {head!r}")
            cur = head[5:].replace("/msg/", "/")
        cur_pkg = cur.split("/")[0]
        fields = {}
        for line in lines:
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            if len(parts) < 2 or "=" in parts[1] or (len(parts) > 2 and parts[2].startswith("=")):
                continue  # constant
            ftype, fname = parts[0], parts[1]
            m = re.fullmatch(r"([A-Za-z0-9_/]+)(\[[^\]]*\])?", ftype)
            if not m:
                raise SystemExit(f"schema {name}: cannot parse field {line!r}")
            base, arr = m.group(1), m.group(2)
            if base not in PRIMITIVE:
                base = base.replace("/msg/", "/")
                if "/" not in base:
                    base = f"{cur_pkg}/{base}"
            fields[fname] = (base, arr)
        out[cur] = fields
    return out


def resolve(path: str, topics: dict[str, tuple[str, dict]]) -> str:
    """Returns the leaf type of a message path or raises ValueError."""
    m = re.fullmatch(r"(/[A-Za-z0-9_/]+?)((?:\.[A-Za-z_][A-Za-z0-9_]*(?:\[-?\d+\])?)+)", path)
    if not m:
        raise ValueError("not a /topic.field[idx] path")
    topic, rest = m.group(1), m.group(2)
    if topic not in topics:
        raise ValueError(f"topic {topic} is not in the bag")
    typ, defs = topics[topic]
    cur = typ
    for part in re.findall(r"\.([A-Za-z_][A-Za-z0-9_]*)((?:\[-?\d+\])?)", rest):
        fname, idx = part
        if cur in PRIMITIVE:
            raise ValueError(f"{cur} has no field {fname}")
        fields = defs.get(cur)
        if fields is None:
            raise ValueError(f"no definition for {cur}")
        if fname not in fields:
            raise ValueError(f"{cur} has no field {fname!r} (fields: {', '.join(fields)})")
        base, arr = fields[fname]
        if idx:
            if not arr:
                raise ValueError(f"{cur}.{fname} is not an array")
            n = int(idx[1:-1])
            size = arr[1:-1]
            if size and not size.startswith("<=") and not (-int(size) <= n < int(size)):
                raise ValueError(f"index {n} out of range for {cur}.{fname}{arr}")
        elif arr:
            raise ValueError(f"{cur}.{fname} is an array; plot an element")
        cur = base
    if cur not in NUMERIC:
        raise ValueError(f"leaf type {cur} is not numeric")
    return cur


def panels(layout: dict):
    """Yields (kind, config) with kind '3D' or 'Plot' for either layout format."""
    if "configById" in layout:
        for pid, cfg in layout["configById"].items():
            kind = pid.split("!", 1)[0]
            yield ("3D" if kind == "3D" else kind), cfg
        return
    if layout.get("version") != 1 or "content" not in layout:
        raise SystemExit("unknown layout format (neither configById/layout nor version/content)")

    def walk(node):
        t = node.get("type")
        if t == "panel":
            kind = node["panelType"]
            yield ("3D" if kind == "ThreeDee" else kind), node.get("config", {})
        elif t == "split":
            for it in node["items"]:
                yield from walk(it["content"])
        elif t == "tabs":
            for tab in node["tabs"]:
                yield from walk(tab["content"])
        elif t == "stack":
            for it in node["items"]:
                yield from walk(it["content"])
        else:
            raise SystemExit(f"unknown layout node type {t!r}")

    yield from walk(layout["content"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", required=True)
    ap.add_argument("layouts", nargs="+")
    args = ap.parse_args()

    topics: dict[str, tuple[str, dict]] = {}
    frames: set[str] = set()
    with open(args.bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for ch in summary.channels.values():
            s = summary.schemas[ch.schema_id]
            topics[ch.topic] = (s.name.replace("/msg/", "/"), parse_schema(s.name, s.data.decode()))
        for _s, _c, _m, msg in reader.iter_decoded_messages(topics=["/tf", "/tf_static"]):
            for t in msg.transforms:
                frames.update((t.header.frame_id, t.child_frame_id))

    failed = 0
    for lp in args.layouts:
        problems = []
        try:
            layout = json.loads(Path(lp).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as e:
            print(f"FAIL check_layout {lp}: {e}", file=sys.stderr)
            failed += 1
            continue
        n3d = nplot = nseries = 0
        for kind, cfg in panels(layout):
            if kind == "3D":
                n3d += 1
                rd = cfg.get("topics", {}).get("/robot_description", {})
                if rd.get("visible") is not True:
                    problems.append("3D panel: /robot_description is not visible: true")
                for key in ("followTf", "fixedFrame"):
                    if key in cfg and cfg[key] not in frames:
                        problems.append(f"3D panel: {key} {cfg[key]!r} is not a TF frame of the bag")
                for name, layer in cfg.get("layers", {}).items():
                    if "frameId" in layer and layer["frameId"] not in frames:
                        problems.append(f"3D panel: layer {name} frameId {layer['frameId']!r} is not a TF frame of the bag")
            elif kind == "Plot":
                nplot += 1
                for s in cfg.get("paths", []):
                    nseries += 1
                    try:
                        resolve(s["value"], topics)
                    except ValueError as e:
                        problems.append(f"plot path {s['value']}: {e}")
        if n3d == 0 or nplot == 0:
            problems.append(f"{n3d} 3D panels and {nplot} Plot panels (want at least one of each)")
        if problems:
            failed += 1
            for p in problems:
                print(f"FAIL check_layout {lp}: {p}", file=sys.stderr)
        else:
            print(f"OK check_layout {lp}: {n3d} 3D panel(s) with /robot_description visible, {nplot} plots, {nseries} series, all paths resolve in {Path(args.bag).name}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
