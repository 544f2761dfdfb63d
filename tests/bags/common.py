"""Shared command line, bag discovery, expected counts and sidecar comparison
for the Python bag validators in tests/bags/ (standard library only)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable, Iterable


class Failure(Exception):
    """A validation failure: printed as `FAIL <bag>: <message>`."""


def parse_args(description: str, extra: Callable[[argparse.ArgumentParser], None] | None = None):
    p = argparse.ArgumentParser(description=description)
    p.add_argument("bags", nargs="+", help="MCAP files or directories of *.mcap files")
    p.add_argument(
        "--sidecar",
        help="JSON-lines sidecar written with the bag ({topic, type, log_time, msg} per message); "
        "a file (one bag) or a directory holding <bag stem>.jsonl",
    )
    p.add_argument("--expect", help="exact per-topic message counts: /topic=N,/other=M (topics not listed may not appear unless --expect-subset)")
    p.add_argument("--expect-subset", action="store_true", help="with --expect: other topics are allowed")
    if extra:
        extra(p)
    return p.parse_args()


def bag_paths(args_bags: Iterable[str]) -> list[Path]:
    out: list[Path] = []
    for a in args_bags:
        p = Path(a)
        if p.is_dir():
            found = sorted(p.rglob("*.mcap"))
            parts = sorted(p.rglob("*.mcap.part"))
            for part in parts:
                print(f"note: {part}: unfinished bag (.part), not validated", file=sys.stderr)
            if not found:
                raise SystemExit(f"FAIL {p}: no *.mcap files in this directory")
            out.extend(found)
        elif p.is_file():
            out.append(p)
        else:
            raise SystemExit(f"FAIL {p}: no such file or directory")
    return out


def parse_expect(text: str | None) -> dict[str, int] | None:
    if not text:
        return None
    out: dict[str, int] = {}
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        topic, _, n = item.rpartition("=")
        if not topic or not n.isdigit():
            raise SystemExit(f"bad --expect item {item!r} (want /topic=N)")
        out[topic] = int(n)
    return out


def check_counts(counts: dict[str, int], expect: dict[str, int] | None, subset: bool) -> None:
    if expect is None:
        return
    problems = []
    for topic, n in sorted(expect.items()):
        got = counts.get(topic, 0)
        if got != n:
            problems.append(f"{topic}: {got} messages, expected {n}")
    if not subset:
        for topic in sorted(set(counts) - set(expect)):
            problems.append(f"{topic}: {counts[topic]} messages on a topic not in --expect")
    if problems:
        raise Failure("per-topic counts: " + "; ".join(problems))


def sidecar_for(bag: Path, sidecar: str | None, n_bags: int) -> Path | None:
    if not sidecar:
        return None
    s = Path(sidecar)
    if s.is_dir():
        cand = s / (bag.name[: -len(".mcap")] + ".jsonl")
        if not cand.exists():
            raise Failure(f"no sidecar {cand}")
        return cand
    if n_bags != 1:
        raise SystemExit("--sidecar FILE needs exactly one bag; pass a directory of <stem>.jsonl for several")
    return s


def load_sidecar(path: Path) -> dict[str, list[dict[str, Any]]]:
    """Sidecar lines grouped per topic, in write order."""
    per_topic: dict[str, list[dict[str, Any]]] = defaultdict(list)
    with open(path, encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as e:
                raise Failure(f"{path}:{lineno}: bad JSON: {e}") from e
            per_topic[rec["topic"]].append(rec)
    return per_topic


def compare(decoded: Any, expected: Any, path: str, to_py: Callable[[Any], Any]) -> None:
    """Recursive exact comparison of a decoder's value with the sidecar's JSON
    value. `to_py` turns decoder-specific objects into dict/list/scalars."""
    d = to_py(decoded)
    if isinstance(expected, dict):
        if not isinstance(d, dict):
            raise Failure(f"{path}: decoded {type(decoded).__name__}, expected a message {sorted(expected)}")
        if set(d) != set(expected):
            raise Failure(f"{path}: fields {sorted(d)} != sidecar fields {sorted(expected)}")
        for k, v in expected.items():
            compare(d[k], v, f"{path}.{k}", to_py)
    elif isinstance(expected, list):
        if not isinstance(d, (list, tuple)):
            raise Failure(f"{path}: decoded {type(decoded).__name__}, expected an array of {len(expected)}")
        if len(d) != len(expected):
            raise Failure(f"{path}: {len(d)} elements, sidecar has {len(expected)}")
        for i, (a, b) in enumerate(zip(d, expected)):
            compare(a, b, f"{path}[{i}]", to_py)
    elif isinstance(expected, bool):
        if not isinstance(d, bool) or d != expected:
            raise Failure(f"{path}: decoded {d!r}, sidecar {expected!r}")
    elif expected is None:  # serde_json writes NaN/inf as null
        if not (isinstance(d, float) and not math.isfinite(d)):
            raise Failure(f"{path}: decoded {d!r}, sidecar null (non-finite)")
    elif isinstance(expected, (int, float)):
        if isinstance(d, bool) or not isinstance(d, (int, float)) or d != expected:
            raise Failure(f"{path}: decoded {d!r}, sidecar {expected!r}")
        if isinstance(expected, int) and isinstance(d, float) and not float(d).is_integer():
            raise Failure(f"{path}: decoded {d!r}, sidecar integer {expected!r}")
    elif isinstance(expected, str):
        if d != expected:
            raise Failure(f"{path}: decoded string differs from the sidecar ({len(d) if isinstance(d, str) else d!r} vs {len(expected)} chars)")
    else:
        raise Failure(f"{path}: unexpected sidecar value {expected!r}")


def compare_with_sidecar(
    decoded_per_topic: dict[str, list[tuple[int, Any]]],
    sidecar: dict[str, list[dict[str, Any]]],
    to_py: Callable[[Any], Any],
) -> int:
    """decoded_per_topic: topic -> [(log_time, message)] in log-time order
    (stable). Messages are matched per topic by position. Returns the number
    of messages compared."""
    if set(decoded_per_topic) != set(sidecar):
        raise Failure(f"topics in bag {sorted(decoded_per_topic)} != topics in sidecar {sorted(sidecar)}")
    n = 0
    for topic, recs in sidecar.items():
        got = decoded_per_topic[topic]
        if len(got) != len(recs):
            raise Failure(f"{topic}: {len(got)} messages in bag, {len(recs)} in sidecar")
        # The sidecar is in write order; a reader returns log-time order.
        recs = sorted(recs, key=lambda r: r["log_time"])
        for i, ((t, msg), rec) in enumerate(zip(got, recs)):
            if t != rec["log_time"]:
                raise Failure(f"{topic}[{i}]: log_time {t}, sidecar {rec['log_time']}")
            compare(msg, rec["msg"], f"{topic}[{i}]", to_py)
            n += 1
    return n


def run(validator: Callable[[Path, Any], str], args: Any, name: str) -> None:
    """Runs `validator(bag, args) -> summary` over every bag; exits 1 on the first
    failing bag after reporting all of them."""
    bags = bag_paths(args.bags)
    failed = 0
    summaries = []
    for bag in bags:
        try:
            summaries.append(validator(bag, args))
        except Failure as e:
            failed += 1
            print(f"FAIL {name} {bag}: {e}", file=sys.stderr)
        except Exception as e:  # a decoder error is a failure of the bag
            failed += 1
            print(f"FAIL {name} {bag}: {type(e).__name__}: {e}", file=sys.stderr)
    if failed:
        print(f"FAIL {name}: {failed} of {len(bags)} bags failed", file=sys.stderr)
        sys.exit(1)
    if len(bags) == 1:
        print(f"OK {name}: {summaries[0]}")
    else:
        for b, s in zip(bags, summaries):
            print(f"  {b.name}: {s}")
        print(f"OK {name}: {len(bags)} bags")
