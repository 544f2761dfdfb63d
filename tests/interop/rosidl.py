"""ROS 2 message types for Cyclone DDS, built from the project's .msg files.

The .msg/.srv files in msgs/ are the single source of truth, so the Python
peer never declares a field by hand: every type is generated from its file
and registered under its ROS 2 DDS name (``sensor_msgs/msg/JointState`` ->
``sensor_msgs::msg::dds_::JointState_``).

``canonical(type)`` builds the value the Rust interop node publishes: the same
walk as ``canonical_cdr`` in nodes/kit/src/bin/interop_node.rs (a counter n
over the leaves in field order; float k+0.5, integers k%100, bool k odd,
string "s<k>", fixed arrays T[N] have N elements, sequences 2).
"""

import dataclasses
import pathlib
import types as pytypes

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

ROOT = pathlib.Path(__file__).resolve().parents[2] / "msgs"

PRIMITIVES = {
    "bool": bool, "byte": t.uint8, "char": t.uint8, "int8": t.int8, "uint8": t.uint8,
    "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
    "int64": t.int64, "uint64": t.uint64, "float32": t.float32, "float64": t.float64, "string": str,
}


def definition_path(pkg, kind, name):
    if pkg == "toddler_msgs":
        return ROOT / kind / f"{name}.{kind}"
    return ROOT / "ros" / pkg / kind / f"{name}.{kind}"


def parse(text, pkg):
    """Fields [(type, name)] of one definition; types qualified as pkg/Type."""
    fields = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        ty, rest = line.split(None, 1)
        if "=" in rest:
            continue  # constant
        base, _, suffix = ty.partition("[")
        suffix = "[" + suffix if suffix else ""
        if base not in PRIMITIVES and "/" not in base:
            base = "std_msgs/Header" if base == "Header" else f"{pkg}/{base}"
        fields.append((base + suffix, rest.split()[0]))
    return fields


def split_array(ty):
    """(base, None) for a scalar, (base, N) for T[N], (base, 'seq') for T[] / T[<=N]."""
    if "[" not in ty:
        return ty, None
    base, inner = ty[:-1].split("[", 1)
    if inner == "" or inner.startswith("<="):
        return base, "seq"
    return base, int(inner)


class Registry:
    def __init__(self):
        self.classes = {}   # "pkg/Type" or "pkg/srv/Type_Request" -> class
        self.fields = {}

    def definition(self, full):
        """full: pkg/Type (msg) or pkg/srv/Name_Request|Name_Response."""
        parts = full.split("/")
        if len(parts) == 3 and parts[1] == "srv":
            pkg, _, half = parts
            name, which = half.rsplit("_", 1)
            text = definition_path(pkg, "srv", name).read_text()
            req, _, resp = text.partition("\n---")
            return pkg, "srv", half, req if which == "Request" else resp
        pkg, name = parts[0], parts[-1]
        return pkg, "msg", name, definition_path(pkg, "msg", name).read_text()

    def get(self, full, header=()):
        """The Cyclone class for a type; ``header`` prepends extra fields
        (the Cyclone service-mapping request header)."""
        key = (full, tuple(header))
        if key in self.classes:
            return self.classes[key]
        pkg, kind, name, text = self.definition(full)
        fields = parse(text, pkg)
        annotations = dict(header)
        for ty, fname in fields:
            annotations[fname] = self.annotation(ty)
        cls = pytypes.new_class(name, (IdlStruct,), {"typename": f"{pkg}::{kind}::dds_::{name}_"},
                                lambda d: d.update({"__annotations__": annotations}))
        cls = dataclasses.dataclass(cls)
        self.classes[key] = cls
        self.fields[key] = fields
        return cls

    def annotation(self, ty):
        base, arr = split_array(ty)
        inner = PRIMITIVES[base] if base in PRIMITIVES else self.get(base)
        if arr is None:
            return inner
        if arr == "seq":
            return t.sequence[inner]
        return t.array[inner, arr]

    def canonical(self, full, header_values=None):
        """The canonical value of ``full``; header_values prepends the Cyclone
        service header fields (name -> value)."""
        counter = [0]
        value = self._walk(full, counter, header_values)
        return value

    def _walk(self, full, counter, header_values=None):
        header = tuple((k, t.uint64 if k == "guid" else t.int64) for k in (header_values or {}))
        cls = self.get(full, header)
        kwargs = dict(header_values or {})
        for ty, fname in self.fields[(full, header)]:
            base, arr = split_array(ty)
            if arr is None:
                kwargs[fname] = self._leaf(base, counter)
            else:
                kwargs[fname] = [self._leaf(base, counter) for _ in range(2 if arr == "seq" else arr)]
        return cls(**kwargs)

    def _leaf(self, base, counter):
        if base not in PRIMITIVES:
            return self._walk(base, counter)
        counter[0] += 1
        k = counter[0]
        if base in ("float32", "float64"):
            return k + 0.5
        if base == "bool":
            return k % 2 == 1
        if base == "string":
            return f"s{k}"
        return k % 100


def diff(a, b, path=""):
    """First differing field path between two decoded values, or None."""
    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        for f in dataclasses.fields(a):
            d = diff(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
            if d:
                return d
        return None
    if isinstance(a, (bytes, bytearray)):
        a = list(a)
    if isinstance(b, (bytes, bytearray)):
        b = list(b)
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = diff(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"
