"""Object templates of the 8 WildHOI categories, built from data.

Each category is a YAML spec in ``hoi/objects/categories/<name>.yaml`` (primitives with
sizes, placements and part labels; keypoints and contact regions as vertex selectors;
symmetry; typical size; articulation). One generic builder
(:func:`build_template`) turns any spec into an :class:`ObjectTemplate`: a watertight,
part-labelled triangle mesh at real-world size (metres) with keypoints defined as means of
vertex sets. See :mod:`hoi.objects.spec` for the spec format.

The object in the body frame is ``X = s * V @ R_rel.T + t_rel`` (docs/conventions.md) for template
vertices ``V``; ``s = 1`` is the real-world size (:attr:`ObjectTemplate.typical_size`).

Canonical frames (all origins at the rest-pose bounding-box centre; "left" = +X
throughout, i.e. the left of someone looking along the object's forward/up axes):

==============  ==========================================================================
category        canonical frame
==============  ==========================================================================
barbell         bar along X (2.2 m), plates 45 cm; symmetric: any rotation about X and
                the end-for-end half-turn about Z. Keypoints: end_left (+X), plate_left,
                plate_right, end_right.
baseball_bat    long axis +Y, knob at -Y, barrel end at +Y (0.84 m); any rotation about Y.
                Keypoints: knob_end, barrel_end.
basketball      centre at the origin (diameter 0.24 m); full SO(3) symmetry. Keypoint:
                center.
bicycle         length along Z (1.70 m), front wheel at +Z, up +Y (tyres touch the bottom
                of the bounding box), drivetrain on the right (-X); no symmetry;
                articulation ``steer`` (radians, + turns the front wheel towards +X) about
                the head-tube axis. Keypoints: rear/front_wheel_center, bottom_bracket,
                saddle_nose, saddle_rear, handlebar_left/right, pedal_left/right, stem.
cello           long axis +Y (1.25 m), endpin at -Y, scroll at +Y, strings facing +Z;
                no symmetry. 14 keypoints: scroll, nut, neck_heel, body_top,
                upper_bout_l/r, waist_l/r, lower_bout_l/r, body_bottom, endpin, bridge,
                fingerboard_end.
skateboard      length along Z (0.80 m), nose at +Z, deck top facing +Y; half-turn about
                Y swaps nose and tail. Keypoints: nose, tail, 4 wheel centres, 2 trucks.
tennis_racket   long axis +Y (0.685 m), butt at -Y, head at +Y, string bed in the XY
                plane; half-turn about Y (face flip). Keypoints: head_top, head_left,
                head_right, throat_left, throat_right, handle_top, butt.
violin          long axis +Y (0.60 m), end button at -Y, scroll at +Y, strings facing +Z,
                chin rest at -X; no symmetry. 14 keypoints as the cello, with chinrest
                instead of endpin and end_button as body bottom.
==============  ==========================================================================

Public API::

    CATEGORIES                                   # the 8 names
    load_template(category) -> ObjectTemplate    # cached; ValueError for unknown names
    template_from_mesh, save_template, read_template   # templates from a dataset's meshes (hoi.objects.mesh_template)
    TEMPLATES_ENV                                # "HOI_OBJECT_TEMPLATES": folders of <category>.npz template files
    build_template(path_or_spec_dict) -> ObjectTemplate
    load_spec(path) -> dict                      # validated spec; SpecError (ValueError)
    spec_path(category) -> Traversable
    Symmetry, rotation_error_deg, symmetric_rotations   # from hoi.objects.symmetry
"""

from __future__ import annotations

import os
from functools import cache
from importlib import resources
from pathlib import Path

from . import symmetry
from .builder import build_template
from .mesh_template import read_template, save_template, template_from_mesh
from .spec import SpecError, load_spec
from .symmetry import Symmetry, rotation_error_deg, symmetric_rotations
from .template import Articulation, ObjectTemplate

__all__ = [
    "CATEGORIES",
    "TEMPLATES_ENV",
    "Articulation",
    "ObjectTemplate",
    "SpecError",
    "Symmetry",
    "build_template",
    "load_spec",
    "load_template",
    "read_template",
    "save_template",
    "template_from_mesh",
    "rotation_error_deg",
    "spec_path",
    "symmetric_rotations",
    "symmetry",
]

#: The WildHOI object categories, in a fixed order.
CATEGORIES: tuple[str, ...] = (
    "barbell",
    "baseball_bat",
    "basketball",
    "bicycle",
    "cello",
    "skateboard",
    "tennis_racket",
    "violin",
)


def spec_path(category: str):
    """The packaged spec file of ``category`` (an ``importlib.resources`` Traversable).

    Raises ``ValueError`` naming the category and listing the valid ones if unknown.
    """
    if category not in CATEGORIES:
        raise ValueError(f"unknown object category {category!r}; valid categories: {', '.join(CATEGORIES)}")
    return resources.files(__package__).joinpath("categories", f"{category}.yaml")


@cache
def _load_cached(category: str) -> ObjectTemplate:
    with resources.as_file(spec_path(category)) as p:
        return build_template(p)


#: environment variable: ``os.pathsep``-separated folders of ``<category>.npz`` template files (written by
#: :func:`save_template`, e.g. the BEHAVE converter's ``behave/objects/``); they come before the packaged specs,
#: so a dataset's own mesh of a category (BEHAVE's basketball) replaces the authored one. The workflow sets it.
TEMPLATES_ENV = "HOI_OBJECT_TEMPLATES"


def template_file(category: str) -> Path | None:
    """The template file of ``category`` in the folders of ``$HOI_OBJECT_TEMPLATES``, or None."""
    for folder in filter(None, os.environ.get(TEMPLATES_ENV, "").split(os.pathsep)):
        p = Path(folder) / f"{category}.npz"
        if p.is_file():
            return p
    return None


@cache
def _read_cached(path: str, mtime_ns: int) -> ObjectTemplate:
    return read_template(path)


def load_template(category: str) -> ObjectTemplate:
    """The template of ``category``: a template file of ``$HOI_OBJECT_TEMPLATES`` if there is one, else the
    packaged spec (built once per process, then cached; read-only arrays).

    Raises ``ValueError`` naming the category and listing the valid ones if unknown.
    """
    if isinstance(category, str) and (p := template_file(category)) is not None:
        return _read_cached(str(p), p.stat().st_mtime_ns)
    if not isinstance(category, str) or category not in CATEGORIES:
        extra = os.environ.get(TEMPLATES_ENV, "")
        raise ValueError(
            f"unknown object category {category!r}; valid categories: {', '.join(CATEGORIES)}"
            + (f", or a template file <category>.npz in {extra}" if extra else "")
        )
    return _load_cached(category)


def _clear_caches() -> None:
    _load_cached.cache_clear()
    _read_cached.cache_clear()


load_template.cache_clear = _clear_caches  # type: ignore[attr-defined]
