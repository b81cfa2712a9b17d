"""Category spec files: loading and validation.

A category is described entirely by a YAML file (``categories/<name>.yaml``); the
generic builder (:mod:`hoi.objects.builder`) interprets it. All coordinates in a spec are
metres in the spec's *authoring frame*; the builder then translates the template so that
``origin`` (default: the bounding-box centre) becomes the template origin.

Top-level fields (``*`` = required)::

    name*            str, the category name
    typical_size*    float, real-world size in metres (largest bounding-box extent)
    description      str
    canonical_frame  str, human-readable description of the axes
    origin           "bbox_center" (default) | "none" | [x, y, z] (authoring point -> origin)
    primitives*      list of primitives (below), each with a ``part`` label
    keypoints*       list of {name*, select*, part}
    contact_regions* mapping name -> selector
    symmetry*        {type*: none|spherical|rotational, axis, elements, tolerance}
    articulation     mapping name -> {type: revolute, parts*, axis_point*, axis_direction*, limits}

Primitive fields: ``type*`` (one of :data:`PRIMITIVE_FIELDS`), ``part*`` (label; not
needed inside a boolean node's ``children``), placement ``scale [3]``, ``axis [3]`` (local
+Y is mapped onto it), ``rotate [3]`` (extrinsic x, y, z Euler angles, degrees), ``center
[3]``, or ``start [3]`` / ``end [3]`` for axial primitives (sets axis, centre and length),
``mirror`` (``x|y|z``: add a copy mirrored in that authoring-frame plane through the
origin; ``mirror_part`` labels the copy), ``repeat {count*, angle_deg*, axis*, point}``
(copies rotated about a line), ``refine`` (max edge length after meshing), ``regions``
(list of ``{part*, box*}``: faces whose centroid lies in the box, in the primitive's
un-mirrored authoring coordinates, get that part label).

A selector (keypoints, contact regions) is a mapping, or a list of mappings whose
results are united; a mapping intersects all of its conditions: ``parts [names]``,
``near {point*, radius*}``, ``box {min*, max*}`` (``null`` entries are unbounded),
``normal {direction*, min_dot*}`` (area-weighted vertex normal), ``nearest {point*,
count*}`` (applied last, among the vertices passing the other conditions). Selector
coordinates are in the authoring frame.

Specs are parsed with ``yaml.safe_load``; YAML anchors and ``<<:`` merge keys may be used
to reuse a primitive (e.g. the four skateboard wheels). Every problem raises :class:`SpecError` (a ``ValueError``)
naming the file and the field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = ["SpecError", "PRIMITIVE_FIELDS", "load_spec", "validate_spec"]


class SpecError(ValueError):
    """A category spec is malformed; the message names the file and the field."""


_PLACEMENT = {
    "scale",
    "axis",
    "rotate",
    "center",
    "start",
    "end",
    "mirror",
    "mirror_part",
    "repeat",
    "refine",
    "regions",
    "name",
    "part",
    "type",
}

#: primitive type -> (required fields, optional fields), besides placement fields.
PRIMITIVE_FIELDS: dict[str, tuple[set[str], set[str]]] = {
    "box": ({"size"}, set()),
    "cylinder": ({"radius"}, {"height", "radius_top", "segments", "length_segments", "phase_deg"}),
    "capsule": ({"radius"}, {"height", "segments", "rings", "length_segments", "phase_deg"}),
    "sphere": ({"radius"}, {"subdivisions"}),
    "torus": ({"major_radius", "minor_radius"}, {"segments", "tube_segments"}),
    "annulus": ({"inner_radius", "outer_radius", "height"}, {"segments"}),
    "lathe": ({"profile"}, {"segments", "smooth", "max_edge", "phase_deg"}),
    "extrusion": ({"outline", "depth"}, {"mirror_x", "smooth", "max_edge"}),
    "sweep": ({"path", "section"}, {"closed", "up", "smooth", "max_edge"}),
    "union": ({"children"}, set()),
    "intersection": ({"children"}, set()),
    "difference": ({"children"}, set()),
}
BOOLEAN_TYPES = {"union", "intersection", "difference"}
AXIAL_TYPES = {"cylinder", "capsule", "box"}

_TOP_REQUIRED = {"name", "typical_size", "primitives", "keypoints", "contact_regions", "symmetry"}
_TOP_OPTIONAL = {"description", "canonical_frame", "origin", "articulation"}
_SELECTOR_KEYS = {"parts", "near", "box", "normal", "nearest"}


class _V:
    """Validation context carrying the source name for error messages."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, msg: str):
        raise SpecError(f"{self.source}: {path}: {msg}")

    # --------------------------------------------------------------- scalar checks
    def mapping(self, x, path) -> dict:
        if not isinstance(x, dict):
            self.fail(path, f"expected a mapping, got {type(x).__name__}")
        return x

    def keys(self, d: dict, path: str, required: set[str], optional: set[str]):
        for k in sorted(required):
            if k not in d:
                self.fail(f"{path}.{k}" if path else k, "missing required field")
        allowed = required | optional
        for k in d:
            if k not in allowed:
                self.fail(f"{path}.{k}" if path else str(k), f"unknown field (allowed: {sorted(allowed)})")

    def number(self, x, path, positive=False, nonneg=False) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            self.fail(path, f"expected a number, got {x!r}")
        x = float(x)
        if positive and not x > 0:
            self.fail(path, f"must be > 0, got {x}")
        if nonneg and x < 0:
            self.fail(path, f"must be >= 0, got {x}")
        return x

    def integer(self, x, path, minimum=None) -> int:
        if isinstance(x, bool) or not isinstance(x, int):
            self.fail(path, f"expected an integer, got {x!r}")
        if minimum is not None and x < minimum:
            self.fail(path, f"must be >= {minimum}, got {x}")
        return int(x)

    def string(self, x, path) -> str:
        if not isinstance(x, str) or not x:
            self.fail(path, f"expected a non-empty string, got {x!r}")
        return x

    def vector(self, x, path, n=3, allow_none=False) -> list:
        if not isinstance(x, (list, tuple)) or len(x) != n:
            self.fail(path, f"expected a list of {n} numbers, got {x!r}")
        out = []
        for i, v in enumerate(x):
            if allow_none and v is None:
                out.append(None)
            else:
                out.append(self.number(v, f"{path}[{i}]"))
        return out

    def points(self, x, path, dim) -> list:
        if not isinstance(x, (list, tuple)) or len(x) < 2:
            self.fail(path, f"expected a list of at least 2 points of dimension {dim}")
        return [self.vector(p, f"{path}[{i}]", dim) for i, p in enumerate(x)]

    def nonzero(self, v, path):
        if sum(c * c for c in v) < 1e-18:
            self.fail(path, "vector must be non-zero")
        return v


def _validate_curve(v: _V, x, path, dim):
    """A point list, or ``{ellipse: [a, b], segments: n}``."""
    if isinstance(x, dict):
        v.keys(x, path, {"ellipse"}, {"segments"})
        v.vector(x["ellipse"], f"{path}.ellipse", 2)
        if min(x["ellipse"]) <= 0:
            v.fail(f"{path}.ellipse", "semi-axes must be > 0")
        if "segments" in x:
            v.integer(x["segments"], f"{path}.segments", 3)
        return
    v.points(x, path, dim)


def _validate_primitive(v: _V, p, path: str, need_part: bool):
    v.mapping(p, path)
    if "type" not in p:
        v.fail(f"{path}.type", "missing required field")
    t = p["type"]
    if t not in PRIMITIVE_FIELDS:
        v.fail(f"{path}.type", f"unknown primitive type {t!r} (valid: {sorted(PRIMITIVE_FIELDS)})")
    req, opt = PRIMITIVE_FIELDS[t]
    req = set(req) | ({"part"} if need_part else set())
    v.keys(p, path, req, opt | _PLACEMENT)
    if "part" in p:
        v.string(p["part"], f"{path}.part")
    _validate_placement(v, p, path, t)
    _validate_sizes(v, p, path, t)
    _validate_shape(v, p, path, t)


def _validate_placement(v: _V, p, path: str, t: str) -> None:
    """Where a primitive sits: centre, axis or start / end, rotation, scale, mirror, repeats, refinement, regions."""
    for k in ("center", "axis", "rotate", "scale", "start", "end"):
        if k in p:
            v.vector(p[k], f"{path}.{k}")
    if "axis" in p:
        v.nonzero(p["axis"], f"{path}.axis")
    if "scale" in p and min(p["scale"]) <= 0:
        v.fail(f"{path}.scale", "scale factors must be > 0")
    if ("start" in p) != ("end" in p):
        v.fail(f"{path}.{'end' if 'start' in p else 'start'}", "start and end must be given together")
    if "start" in p:
        if t not in AXIAL_TYPES:
            v.fail(f"{path}.start", f"start/end only for {sorted(AXIAL_TYPES)}")
        for k in ("center", "axis", "height"):
            if k in p:
                v.fail(f"{path}.{k}", "cannot be combined with start/end")
        if sum((a - b) ** 2 for a, b in zip(p["start"], p["end"])) < 1e-18:
            v.fail(f"{path}.end", "end must differ from start")
    if "mirror" in p and p["mirror"] not in ("x", "y", "z"):
        v.fail(f"{path}.mirror", f"expected one of x, y, z, got {p['mirror']!r}")
    if "mirror_part" in p:
        if "mirror" not in p:
            v.fail(f"{path}.mirror_part", "needs 'mirror'")
        v.string(p["mirror_part"], f"{path}.mirror_part")
    if "repeat" in p:
        r = v.mapping(p["repeat"], f"{path}.repeat")
        v.keys(r, f"{path}.repeat", {"count", "angle_deg", "axis"}, {"point"})
        v.integer(r["count"], f"{path}.repeat.count", 1)
        v.number(r["angle_deg"], f"{path}.repeat.angle_deg")
        v.nonzero(v.vector(r["axis"], f"{path}.repeat.axis"), f"{path}.repeat.axis")
        if "point" in r:
            v.vector(r["point"], f"{path}.repeat.point")
    if "refine" in p:
        v.number(p["refine"], f"{path}.refine", positive=True)
    if "regions" in p:
        if not isinstance(p["regions"], list) or not p["regions"]:
            v.fail(f"{path}.regions", "expected a non-empty list")
        for i, r in enumerate(p["regions"]):
            rp = f"{path}.regions[{i}]"
            v.mapping(r, rp)
            v.keys(r, rp, {"part", "box"}, set())
            v.string(r["part"], f"{rp}.part")
            _validate_box(v, r["box"], f"{rp}.box")


def _validate_sizes(v: _V, p, path: str, t: str) -> None:
    """A primitive's sizes and resolutions."""
    for k in (
        "radius",
        "radius_top",
        "height",
        "major_radius",
        "minor_radius",
        "inner_radius",
        "outer_radius",
        "depth",
        "max_edge",
    ):
        if k in p:
            v.number(p[k], f"{path}.{k}", positive=True)
    for k in ("segments", "tube_segments"):
        if k in p:
            v.integer(p[k], f"{path}.{k}", 3)
    for k in ("length_segments", "rings", "smooth"):
        if k in p:
            v.integer(p[k], f"{path}.{k}", 1)
    if "subdivisions" in p:
        v.integer(p["subdivisions"], f"{path}.subdivisions", 0)
        if p["subdivisions"] > 5:
            v.fail(f"{path}.subdivisions", "at most 5")
    if "phase_deg" in p:
        v.number(p["phase_deg"], f"{path}.phase_deg")
    if t in ("cylinder", "capsule") and "start" not in p and "height" not in p:
        v.fail(f"{path}.height", "missing required field (or give start/end)")


def _validate_shape(v: _V, p, path: str, t: str) -> None:
    """The fields of one primitive type (box, annulus, torus, lathe, extrusion, sweep, the boolean nodes)."""
    if t == "box":
        n = 2 if "start" in p else 3
        v.vector(p["size"], f"{path}.size", n)
        if min(p["size"]) <= 0:
            v.fail(f"{path}.size", "sizes must be > 0")
    if t == "annulus" and not p["inner_radius"] < p["outer_radius"]:
        v.fail(f"{path}.inner_radius", "must be smaller than outer_radius")
    if t == "torus" and not p["minor_radius"] < p["major_radius"]:
        v.fail(f"{path}.minor_radius", "must be smaller than major_radius")
    if t == "lathe":
        prof = v.points(p["profile"], f"{path}.profile", 2)
        if any(r < 0 for r, _ in prof):
            v.fail(f"{path}.profile", "radii must be >= 0")
        if any(r <= 0 for r, _ in prof[1:-1]):
            v.fail(f"{path}.profile", "interior radii must be > 0 (only the end points may be 0)")
    if t == "extrusion":
        _validate_curve(v, p["outline"], f"{path}.outline", 2)
        if "mirror_x" in p and not isinstance(p["mirror_x"], bool):
            v.fail(f"{path}.mirror_x", "expected true/false")
    if t == "sweep":
        _validate_curve(v, p["path"], f"{path}.path", 3)
        s = v.mapping(p["section"], f"{path}.section")
        if "circle" in s:
            v.keys(s, f"{path}.section", {"circle"}, {"segments"})
            v.number(s["circle"], f"{path}.section.circle", positive=True)
            if "segments" in s:
                v.integer(s["segments"], f"{path}.section.segments", 3)
        elif "rect" in s:
            v.keys(s, f"{path}.section", {"rect"}, set())
            w = v.vector(s["rect"], f"{path}.section.rect", 2)
            if min(w) <= 0:
                v.fail(f"{path}.section.rect", "sizes must be > 0")
        else:
            v.fail(f"{path}.section", "expected {circle: r} or {rect: [w, h]}")
        if "closed" in p and not isinstance(p["closed"], bool):
            v.fail(f"{path}.closed", "expected true/false")
        if "up" in p:
            v.nonzero(v.vector(p["up"], f"{path}.up"), f"{path}.up")
    if t in BOOLEAN_TYPES:
        ch = p["children"]
        if not isinstance(ch, list) or len(ch) < 1:
            v.fail(f"{path}.children", "expected a non-empty list of primitives")
        for i, c in enumerate(ch):
            _validate_primitive(v, c, f"{path}.children[{i}]", need_part=False)
            for k in ("mirror", "repeat", "regions", "part"):
                if k in c:
                    v.fail(f"{path}.children[{i}].{k}", "not allowed inside a boolean node")


def _validate_box(v: _V, b, path):
    v.mapping(b, path)
    v.keys(b, path, {"min", "max"}, set())
    lo = v.vector(b["min"], f"{path}.min", allow_none=True)
    hi = v.vector(b["max"], f"{path}.max", allow_none=True)
    for i, (a, c) in enumerate(zip(lo, hi)):
        if a is not None and c is not None and a > c:
            v.fail(f"{path}.min[{i}]", "min must be <= max")


def _validate_selector(v: _V, s, path: str, parts: set[str]):
    items = s if isinstance(s, list) else [s]
    if not items:
        v.fail(path, "empty selector list")
    for i, it in enumerate(items):
        ip = f"{path}[{i}]" if isinstance(s, list) else path
        v.mapping(it, ip)
        v.keys(it, ip, set(), _SELECTOR_KEYS)
        if not it:
            v.fail(ip, f"selector needs at least one of {sorted(_SELECTOR_KEYS)}")
        if "parts" in it:
            ps = it["parts"]
            if not isinstance(ps, list) or not ps:
                v.fail(f"{ip}.parts", "expected a non-empty list of part names")
            for j, n in enumerate(ps):
                if n not in parts:
                    v.fail(f"{ip}.parts[{j}]", f"unknown part {n!r} (parts: {sorted(parts)})")
        if "near" in it:
            n = v.mapping(it["near"], f"{ip}.near")
            v.keys(n, f"{ip}.near", {"point", "radius"}, set())
            v.vector(n["point"], f"{ip}.near.point")
            v.number(n["radius"], f"{ip}.near.radius", positive=True)
        if "box" in it:
            _validate_box(v, it["box"], f"{ip}.box")
        if "normal" in it:
            n = v.mapping(it["normal"], f"{ip}.normal")
            v.keys(n, f"{ip}.normal", {"direction", "min_dot"}, set())
            v.nonzero(v.vector(n["direction"], f"{ip}.normal.direction"), f"{ip}.normal.direction")
            v.number(n["min_dot"], f"{ip}.normal.min_dot")
        if "nearest" in it:
            n = v.mapping(it["nearest"], f"{ip}.nearest")
            v.keys(n, f"{ip}.nearest", {"point", "count"}, set())
            v.vector(n["point"], f"{ip}.nearest.point")
            v.integer(n["count"], f"{ip}.nearest.count", 1)


def _collect_parts(prims) -> set[str]:
    out = set()
    for p in prims:
        out.add(p["part"])
        if "mirror_part" in p:
            out.add(p["mirror_part"])
        for r in p.get("regions", []):
            out.add(r["part"])
    return out


def validate_spec(data: Any, source: str = "<spec>") -> dict:
    """Validate a parsed spec mapping; returns it unchanged or raises :class:`SpecError`."""
    v = _V(source)
    d = v.mapping(data, "<top level>")
    v.keys(d, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    v.string(d["name"], "name")
    v.number(d["typical_size"], "typical_size", positive=True)
    for k in ("description", "canonical_frame"):
        if k in d:
            v.string(d[k], k)
    if "origin" in d:
        o = d["origin"]
        if isinstance(o, str):
            if o not in ("bbox_center", "none"):
                v.fail("origin", f"expected 'bbox_center', 'none' or [x, y, z], got {o!r}")
        else:
            v.vector(o, "origin")
    prims = d["primitives"]
    if not isinstance(prims, list) or not prims:
        v.fail("primitives", "expected a non-empty list")
    for i, p in enumerate(prims):
        _validate_primitive(v, p, f"primitives[{i}]", need_part=True)
    parts = _collect_parts(prims)

    kps = d["keypoints"]
    if not isinstance(kps, list) or not kps:
        v.fail("keypoints", "expected a non-empty list")
    seen = set()
    for i, k in enumerate(kps):
        kp = f"keypoints[{i}]"
        v.mapping(k, kp)
        v.keys(k, kp, {"name", "select"}, {"part"})
        n = v.string(k["name"], f"{kp}.name")
        if n in seen:
            v.fail(f"{kp}.name", f"duplicate keypoint name {n!r}")
        seen.add(n)
        _validate_selector(v, k["select"], f"{kp}.select", parts)
        if "part" in k and k["part"] not in parts:
            v.fail(f"{kp}.part", f"unknown part {k['part']!r}")

    cr = v.mapping(d["contact_regions"], "contact_regions")
    if not cr:
        v.fail("contact_regions", "expected at least one region")
    for name, s in cr.items():
        v.string(name, "contact_regions")
        _validate_selector(v, s, f"contact_regions.{name}", parts)

    _validate_symmetry(v, d["symmetry"], len(kps))
    if "articulation" in d:
        _validate_articulation(v, d["articulation"], parts)
    return d


def _validate_symmetry(v: _V, symmetry, n_keypoints: int) -> None:
    """The ``symmetry`` section: its type, axis and elements (each with a permutation of the keypoints)."""
    sym = v.mapping(symmetry, "symmetry")
    v.keys(sym, "symmetry", {"type"}, {"axis", "elements", "tolerance"})
    st = sym["type"]
    if st not in ("none", "spherical", "rotational"):
        v.fail("symmetry.type", f"expected none, spherical or rotational, got {st!r}")
    if st != "rotational":
        for k in ("axis", "elements"):
            if k in sym:
                v.fail(f"symmetry.{k}", f"not allowed with type {st!r}")
    else:
        if "axis" not in sym and "elements" not in sym:
            v.fail("symmetry.axis", "rotational symmetry needs 'axis' and/or 'elements'")
        if "axis" in sym:
            v.nonzero(v.vector(sym["axis"], "symmetry.axis"), "symmetry.axis")
        if "elements" in sym:
            els = sym["elements"]
            if not isinstance(els, list) or not els:
                v.fail("symmetry.elements", "expected a non-empty list")
            for i, e in enumerate(els):
                ep = f"symmetry.elements[{i}]"
                v.mapping(e, ep)
                v.keys(e, ep, {"name", "axis", "angle_deg", "keypoint_permutation"}, set())
                v.string(e["name"], f"{ep}.name")
                v.nonzero(v.vector(e["axis"], f"{ep}.axis"), f"{ep}.axis")
                v.number(e["angle_deg"], f"{ep}.angle_deg")
                perm = e["keypoint_permutation"]
                if not isinstance(perm, list) or sorted(perm) != list(range(n_keypoints)):
                    v.fail(
                        f"{ep}.keypoint_permutation", f"expected a permutation of 0..{n_keypoints - 1}, got {perm!r}"
                    )
    if "tolerance" in sym:
        v.number(sym["tolerance"], "symmetry.tolerance", positive=True)


def _validate_articulation(v: _V, articulation, parts: set) -> None:
    """The ``articulation`` section: revolute joints of named parts, each part in one, one part left static."""
    arts = v.mapping(articulation, "articulation")
    used: set[str] = set()
    for name, a in arts.items():
        ap = f"articulation.{name}"
        v.string(name, "articulation")
        v.mapping(a, ap)
        v.keys(a, ap, {"parts", "axis_point", "axis_direction"}, {"type", "limits"})
        if a.get("type", "revolute") != "revolute":
            v.fail(f"{ap}.type", f"only 'revolute' is supported, got {a['type']!r}")
        ps = a["parts"]
        if not isinstance(ps, list) or not ps:
            v.fail(f"{ap}.parts", "expected a non-empty list of part names")
        for j, n in enumerate(ps):
            if n not in parts:
                v.fail(f"{ap}.parts[{j}]", f"unknown part {n!r} (parts: {sorted(parts)})")
            if n in used:
                v.fail(f"{ap}.parts[{j}]", f"part {n!r} is already in another articulation")
            used.add(n)
        v.vector(a["axis_point"], f"{ap}.axis_point")
        v.nonzero(v.vector(a["axis_direction"], f"{ap}.axis_direction"), f"{ap}.axis_direction")
        if "limits" in a:
            lo, hi = v.vector(a["limits"], f"{ap}.limits", 2)
            if not lo <= 0.0 <= hi:
                v.fail(f"{ap}.limits", "limits must bracket 0 (the rest pose)")
    if used >= parts:
        v.fail("articulation", "at least one part must stay static")


def load_spec(path: str | Path) -> dict:
    """Read and validate the YAML spec at ``path``; raises :class:`SpecError` on problems."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise SpecError(f"{path}: cannot read spec file ({e})") from e
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise SpecError(f"{path}: invalid YAML ({e})") from e
    return validate_spec(data, source=str(path))
