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
    build_template(path_or_spec_dict) -> ObjectTemplate
    load_spec(path) -> dict                      # validated spec; SpecError (ValueError)
    spec_path(category) -> Traversable
    Symmetry, rotation_error_deg, symmetric_rotations   # from hoi.objects.symmetry
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from . import symmetry
from .builder import build_template
from .spec import SpecError, load_spec
from .symmetry import Symmetry, rotation_error_deg, symmetric_rotations
from .template import Articulation, ObjectTemplate

__all__ = [
    "CATEGORIES",
    "Articulation",
    "ObjectTemplate",
    "SpecError",
    "Symmetry",
    "build_template",
    "load_spec",
    "load_template",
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


def load_template(category: str) -> ObjectTemplate:
    """The template of ``category`` (built once per process, then cached; read-only arrays).

    Raises ``ValueError`` naming the category and listing the valid ones if unknown.
    """
    if not isinstance(category, str) or category not in CATEGORIES:
        raise ValueError(f"unknown object category {category!r}; valid categories: {', '.join(CATEGORIES)}")
    return _load_cached(category)


load_template.cache_clear = _load_cached.cache_clear  # type: ignore[attr-defined]
