"""2.5D items (docs/conventions.md): the checks, the augmentations (horizontal flips, symmetric relabellings) and
the true layouts behind them. Shared by the KNN grouping, the flow's training data and the prior diagnosis.

- :func:`as_items` — ``(N, n + 1, 3)`` float64 with checks.
- :mod:`hoi.items.augment` — :func:`augment`, :func:`flip_items`, :func:`permute_items`, the keypoint names and
  permutations of a category's items, :func:`anchor_layouts` (the true 3D layout of an augmented row).
- :mod:`hoi.items.views` — :func:`~hoi.items.views.virtual_views` (the items of a layout from given camera centres;
  imports torch, so it is not imported here).
"""

from hoi.items.augment import (
    MIRROR,
    anchor_layouts,
    augment,
    flip_items,
    item_keypoint_names,
    item_permutations,
    mirror_name,
    mirror_permutation,
    permute_items,
)
from hoi.items.checks import as_items

__all__ = [
    "MIRROR",
    "anchor_layouts",
    "as_items",
    "augment",
    "flip_items",
    "item_keypoint_names",
    "item_permutations",
    "mirror_name",
    "mirror_permutation",
    "permute_items",
]
