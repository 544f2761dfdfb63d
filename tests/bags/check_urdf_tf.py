#!/usr/bin/env python3
"""Checks that a toddler episode bag carries a robot model Foxglove/Lichtblick
can draw and animate: the URDF on /robot_description and the transforms on
/tf and /tf_static (read with PyPI `mcap` + `mcap-ros2-support`).

For every bag:
- /robot_description exists (std_msgs/msg/String) and its URDF parses with
  Python's xml.etree; links unique; every joint's parent and child are links;
  the joints form one tree (single root, no link with two parents);
- only primitive geometry (box, cylinder, sphere) in every visual and
  collision: **no mesh** (a mesh would need files the viewer cannot fetch);
- every URDF joint (parent -> child) appears as a transform on /tf or
  /tf_static, and no TF child frame has two different parents;
- the URDF root link is connected to the fixed frame (--fixed-frame, default
  `world`) through /tf or /tf_static;
- every transform of a URDF joint is consistent with the joint: translation ==
  origin xyz; fixed joints: rotation == origin rpy; revolute/continuous:
  rotation == origin rpy * rotation about the joint axis;
- with --joint-states-tol TOL: that rotation angle equals the /joint_states
  position of the joint at the same stamp, within TOL rad.
With --namespace /run7 the four topics are /run7/robot_description, ....
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
from common import Failure  # noqa: E402

from mcap.reader import SeekingReader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

PRIMITIVES = {"box", "cylinder", "sphere"}
TOL = 1e-9


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def axis_angle(axis, angle):
    n = math.sqrt(sum(c * c for c in axis))
    s = math.sin(angle / 2) / n
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2))


def rpy_quat(r, p, y):
    return qmul(axis_angle((0, 0, 1), y), qmul(axis_angle((0, 1, 0), p), axis_angle((1, 0, 0), r)))


def same_rotation(a, b, tol=1e-9):
    dot = abs(sum(x * y for x, y in zip(a, b)))
    return abs(dot - 1.0) < tol


def floats(text: str | None, n: int, default: float = 0.0) -> list[float]:
    if text is None:
        return [default] * n
    v = [float(x) for x in text.split()]
    if len(v) != n:
        raise Failure(f"URDF: expected {n} numbers, got {text!r}")
    return v


def parse_urdf(text: str) -> dict[str, Any]:
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as e:
        raise Failure(f"URDF does not parse as XML: {e}") from e
    if robot.tag != "robot":
        raise Failure(f"URDF root element <{robot.tag}>, expected <robot>")
    links = [l.get("name") for l in robot.findall("link")]
    if len(set(links)) != len(links):
        raise Failure("URDF: duplicate link names")
    geometry: dict[str, int] = defaultdict(int)
    for link in robot.findall("link"):
        for part in link.findall("visual") + link.findall("collision"):
            g = part.find("geometry")
            if g is None or len(g) != 1:
                raise Failure(f"URDF link {link.get('name')}: <{part.tag}> without exactly one geometry")
            kind = g[0].tag
            geometry[kind] += 1
            if kind not in PRIMITIVES:
                raise Failure(f"URDF link {link.get('name')}: <{kind}> geometry; only {sorted(PRIMITIVES)} render without files")
            if kind == "box" and not all(x > 0 for x in floats(g[0].get("size"), 3)):
                raise Failure(f"URDF link {link.get('name')}: bad box size")
            if kind in ("cylinder", "sphere") and not float(g[0].get("radius", "0")) > 0:
                raise Failure(f"URDF link {link.get('name')}: bad {kind} radius")
    joints = []
    parent_of: dict[str, str] = {}
    for j in robot.findall("joint"):
        name, jtype = j.get("name"), j.get("type")
        parent = j.find("parent").get("link")
        child = j.find("child").get("link")
        for l in (parent, child):
            if l not in links:
                raise Failure(f"URDF joint {name}: link {l!r} is not defined")
        if child in parent_of:
            raise Failure(f"URDF: link {child} has two parent joints")
        parent_of[child] = parent
        origin = j.find("origin")
        axis = j.find("axis")
        joints.append(
            {
                "name": name,
                "type": jtype,
                "parent": parent,
                "child": child,
                "xyz": floats(origin.get("xyz") if origin is not None else None, 3),
                "rpy": floats(origin.get("rpy") if origin is not None else None, 3),
                "axis": floats(axis.get("xyz") if axis is not None else None, 3, 0.0) if axis is not None else [1.0, 0.0, 0.0],
            }
        )
    roots = [l for l in links if l not in parent_of]
    if len(roots) != 1:
        raise Failure(f"URDF: {len(roots)} root links {roots}, expected one tree")
    for l in links:  # no cycles: every link reaches the root
        seen = set()
        while l in parent_of:
            if l in seen:
                raise Failure(f"URDF: joint cycle through {l}")
            seen.add(l)
            l = parent_of[l]
    return {"name": robot.get("name"), "links": links, "joints": joints, "root": roots[0], "geometry": dict(geometry)}


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def validate(bag: Path, args: Any) -> str:
    urdf_texts = []
    tf_edges: dict[tuple[str, str], int] = defaultdict(int)
    parents: dict[str, set[str]] = defaultdict(set)
    transforms = []  # (topic, stamp ns, parent, child, translation, rotation)
    joint_states: dict[int, dict[str, float]] = {}
    # A run under --namespace /run7 records /run7/tf and so on.
    ns_topic = {args.namespace.rstrip("/") + t: t for t in ("/robot_description", "/tf", "/tf_static", "/joint_states")}
    with open(bag, "rb") as f:
        reader = SeekingReader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(topics=list(ns_topic)):
            topic = ns_topic[channel.topic]
            if topic == "/robot_description":
                if schema.name not in ("std_msgs/msg/String", "std_msgs/String"):
                    raise Failure(f"/robot_description has type {schema.name}; Foxglove loads URDF only from std_msgs/String")
                urdf_texts.append(msg.data)
            elif topic in ("/tf", "/tf_static"):
                if schema.name != "tf2_msgs/msg/TFMessage":
                    raise Failure(f"{channel.topic} has type {schema.name}, expected tf2_msgs/msg/TFMessage")
                for t in msg.transforms:
                    p, c = t.header.frame_id, t.child_frame_id
                    tf_edges[(p, c)] += 1
                    parents[c].add(p)
                    tr, q = t.transform.translation, t.transform.rotation
                    transforms.append((topic, ns(t.header.stamp), p, c, (tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w)))
            elif topic == "/joint_states":
                joint_states[ns(msg.header.stamp)] = dict(zip(msg.name, msg.position))
    if not urdf_texts:
        raise Failure("no /robot_description message")
    if len(set(urdf_texts)) != 1:
        raise Failure(f"{len(urdf_texts)} different /robot_description texts")
    urdf = parse_urdf(urdf_texts[0])
    if not tf_edges:
        raise Failure("no transforms on /tf or /tf_static")
    for child, ps in parents.items():
        if len(ps) > 1:
            raise Failure(f"TF frame {child} has several parents {sorted(ps)} (not a tree)")

    missing = [f"{j['name']} ({j['parent']} -> {j['child']})" for j in urdf["joints"] if (j["parent"], j["child"]) not in tf_edges]
    if missing:
        raise Failure(f"{len(missing)} URDF joints have no transform on /tf or /tf_static: {', '.join(missing)}")
    # The root link must hang below the fixed frame.
    frame, chain = urdf["root"], [urdf["root"]]
    while frame != args.fixed_frame:
        if frame not in parents:
            raise Failure(f"URDF root {urdf['root']} is not connected to the fixed frame {args.fixed_frame!r} (chain {' <- '.join(chain)})")
        frame = next(iter(parents[frame]))
        chain.append(frame)
        if len(chain) > 100:
            raise Failure("TF chain from the root does not end")

    by_edge = {(j["parent"], j["child"]): j for j in urdf["joints"]}
    max_js_err = 0.0
    js_checked = 0
    for topic, stamp, p, c, t, q in transforms:
        j = by_edge.get((p, c))
        if j is None:
            continue
        where = f"{topic} {p} -> {c} (joint {j['name']}) at {stamp}"
        if any(abs(a - b) > TOL for a, b in zip(t, j["xyz"])):
            raise Failure(f"{where}: translation {t} != URDF origin xyz {j['xyz']}")
        q0 = rpy_quat(*j["rpy"])
        if j["type"] in ("revolute", "continuous"):
            # r = q0^-1 * q must be a rotation about the joint axis.
            r = qmul((-q0[0], -q0[1], -q0[2], q0[3]), q)
            n = math.sqrt(sum(a * a for a in j["axis"]))
            ax = [a / n for a in j["axis"]]
            v = r[:3]
            cross = (v[1] * ax[2] - v[2] * ax[1], v[2] * ax[0] - v[0] * ax[2], v[0] * ax[1] - v[1] * ax[0])
            if max(abs(x) for x in cross) > 1e-9:
                raise Failure(f"{where}: rotation {q} is not a rotation about the joint axis {j['axis']}")
            angle = 2 * math.atan2(sum(a * b for a, b in zip(v, ax)), r[3])
            angle = math.atan2(math.sin(angle), math.cos(angle))
            if args.joint_states_tol is not None:
                pos = joint_states.get(stamp, {}).get(j["name"])
                if pos is None:
                    raise Failure(f"{where}: no /joint_states position for {j['name']} at the same stamp")
                err = abs(math.atan2(math.sin(angle - pos), math.cos(angle - pos)))
                max_js_err = max(max_js_err, err)
                js_checked += 1
                if err > args.joint_states_tol:
                    raise Failure(f"{where}: angle {angle} != /joint_states position {pos}")
        elif j["type"] == "fixed":
            if not same_rotation(q, q0):
                raise Failure(f"{where}: rotation {q} != URDF origin rpy {j['rpy']}")

    extra = sorted(f"{p}->{c}" for (p, c) in tf_edges if (p, c) not in by_edge)
    geo = ", ".join(f"{k} {v}" for k, v in sorted(urdf["geometry"].items()))
    return (
        f"URDF {urdf['name']!r}: {len(urdf['links'])} links, {len(urdf['joints'])} joints, geometry {{{geo}}}, 0 meshes; "
        f"all {len(urdf['joints'])} joints on /tf or /tf_static and consistent with the URDF; root {urdf['root']} under "
        f"{args.fixed_frame!r}; extra TF edges {extra}"
        + (f"; {js_checked} angles match /joint_states (max err {max_js_err:.1e} rad)" if args.joint_states_tol is not None else "")
    )


def main() -> None:
    def extra(p):
        p.add_argument("--fixed-frame", default="world", help="frame the URDF root must hang below (default world)")
        p.add_argument("--joint-states-tol", type=float, help="also require TF joint angles == /joint_states positions within TOL rad")
        p.add_argument("--namespace", default="", help="the run's ROS namespace (learn.sh --namespace): /run7 reads /run7/tf, ...")

    args = common.parse_args(__doc__.splitlines()[0], extra)
    args.n_bags = len(common.bag_paths(args.bags))
    common.run(validate, args, "check_urdf_tf")


if __name__ == "__main__":
    main()
