"""Augmented 2.5D items, as the authors do: horizontal flips and symmetric keypoint relabellings.

Flip. Mirroring the image horizontally is mirroring the whole scene (body, object and camera)
about the body's sagittal plane and relabelling left/right. In the body frame (``x`` = the body's
left), with ``M = diag(-1, 1, 1)`` and ``sigma`` the left/right swap of keypoint names::

    d'_k = M d_{sigma(k)},    t' = M t.

So the flip of the item of 3D points ``X`` seen from ``t`` is the item of the mirrored, relabelled
points ``X'_k = M X_{sigma(k)}`` seen from ``M t`` (tested as a round trip). ``sigma`` is built from
the names: SMPL joints ``l_*`` <-> ``r_*``, object keypoints ``*_left`` <-> ``*_right`` and
``left_*`` <-> ``right_*`` (any ``_``-separated token ``left``/``right``, or a leading or trailing
``l``/``r`` token). A name without such a token maps to itself. Objects that are not mirror-symmetric (the
bicycle's drivetrain, the violin's chin rest) become their mirror image, as in the authors' flips.

Permutations. For an object with a finite keypoint symmetry (barbell ends, skateboard nose/tail,
tennis racket face; ``ObjectTemplate.keypoint_permutations``), a relabelled copy
``X[..., perm, :]`` is another valid annotation of the same frame.

:func:`augment` returns originals, permuted copies, flips and flipped permuted copies, with the
index of the source item and the kind of each. Note the camera is unchanged by a permutation, so
an item and its permuted copy have ray distance 0 (all rays meet at the camera): pass
``groups=source_index`` to :func:`hoi.knn.nn_descent` to keep an item's copies out of its
neighbours. Archetype labels of flipped items are mirrored layouts; label them apart (e.g.
``2 * archetype + is_flip``) when measuring purity.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi.items.checks import as_items
from hoi.objects import load_template
from hoi.tables.joints import NUM_JOINTS, SMPL_JOINT_NAMES

__all__ = [
    "MIRROR",
    "mirror_name",
    "mirror_permutation",
    "flip_items",
    "permute_items",
    "item_keypoint_names",
    "item_permutations",
    "augment",
    "anchor_layouts",
]

#: The sagittal mirror in the body frame.
MIRROR = np.diag([-1.0, 1.0, 1.0])

_SWAP = {"left": "right", "right": "left", "Left": "Right", "Right": "Left", "LEFT": "RIGHT", "RIGHT": "LEFT"}
_SWAP_LEAD = {"l": "r", "r": "l", "L": "R", "R": "L"}


def mirror_name(name: str) -> str:
    """The name of the mirrored keypoint: ``l_knee -> r_knee``, ``handlebar_left -> handlebar_right``,
    ``left_hand -> right_hand``; names without a side token are returned unchanged."""
    tokens = name.split("_")
    out = [_SWAP.get(t, t) for t in tokens]
    if len(tokens) > 1 and tokens[0] in _SWAP_LEAD:
        out[0] = _SWAP_LEAD[tokens[0]]
    if len(tokens) > 1 and tokens[-1] in _SWAP_LEAD:
        out[-1] = _SWAP_LEAD[tokens[-1]]
    return "_".join(out)


def mirror_permutation(keypoint_names) -> np.ndarray:
    """``(n,)`` int64 ``sigma``: keypoint ``k`` of a flipped item is keypoint ``sigma[k]`` of the original.

    Raises ``ValueError`` for duplicate names or when the mirror of a name is missing.
    """
    names = [str(x) for x in keypoint_names]
    index = {nm: i for i, nm in enumerate(names)}
    if len(index) != len(names):
        dup = sorted({nm for nm in names if names.count(nm) > 1})
        raise ValueError(f"duplicate keypoint names: {dup}")
    sigma = np.empty(len(names), dtype=np.int64)
    for i, nm in enumerate(names):
        mn = mirror_name(nm)
        if mn not in index:
            raise ValueError(f"keypoint {nm!r} has no mirror {mn!r} among the keypoint names")
        sigma[i] = index[mn]
    return sigma


def flip_items(items, keypoint_names) -> np.ndarray:
    """Horizontal flip of 2.5D items: ``(N, n + 1, 3) -> (N, n + 1, 3)``, ``d'_k = M d_sigma(k)``, ``t' = M t``."""
    X = as_items(items)
    sigma = mirror_permutation(keypoint_names)
    n = X.shape[1] - 1
    if sigma.shape[0] != n:
        raise ValueError(f"{sigma.shape[0]} keypoint names for items with n = {n} rays")
    out = np.empty_like(X)
    out[:, :n] = X[:, sigma] @ MIRROR  # M is symmetric: rows (M d)^T = d^T M
    out[:, n] = X[:, n] @ MIRROR
    return out


def _full_permutations(permutations, n: int) -> np.ndarray:
    """``(G, n)`` or ``(G, K)`` (object keypoints, the last ``K`` of ``n``) -> ``(G', n)`` without identities."""
    if permutations is None:
        return np.zeros((0, n), dtype=np.int64)
    P = np.atleast_2d(np.asarray(permutations, dtype=np.int64))
    G, K = P.shape
    if K > n:
        raise ValueError(f"permutations of {K} keypoints for items with n = {n} rays")
    for row in P:
        if sorted(row.tolist()) != list(range(K)):
            raise ValueError(f"not a permutation of range({K}): {row.tolist()}")
    if K < n:  # object keypoints follow the body joints
        P = np.concatenate([np.broadcast_to(np.arange(n - K), (G, n - K)), (n - K) + P], axis=1)
    keep = ~np.all(P == np.arange(n), axis=1)
    return P[keep]


def permute_items(items, perm) -> np.ndarray:
    """Relabelled copy ``X[:, perm]`` of ``(N, n + 1, 3)`` items (``perm (n,)``; the camera row is kept)."""
    X = as_items(items)
    n = X.shape[1] - 1
    perm = np.asarray(perm, dtype=np.int64)
    return np.concatenate([X[:, perm], X[:, n:]], axis=1)


def item_keypoint_names(category: str) -> tuple[str, ...]:
    """Names of the ``n = 22 + K`` rays of an item of ``category``: the SMPL body joints, then the object's
    keypoints."""
    return tuple(SMPL_JOINT_NAMES[:NUM_JOINTS]) + tuple(load_template(category).keypoint_names)


def item_permutations(category: str) -> np.ndarray:
    """``(G, 22 + K)`` keypoint permutations of an item of ``category`` (identity first), from the template."""
    P = np.asarray(load_template(category).keypoint_permutations, dtype=np.int64)
    return np.concatenate([np.broadcast_to(np.arange(NUM_JOINTS), (P.shape[0], NUM_JOINTS)), NUM_JOINTS + P], axis=1)


def augment(items, keypoint_names, permutations=None, flip: bool = True):
    """Originals, symmetric relabellings, flips and flipped relabellings of 2.5D items.

    Args:
        items: ``(N, n + 1, 3)`` 2.5D items.
        keypoint_names: ``(n,)`` names of the rays (e.g. :func:`item_keypoint_names`).
        permutations: ``(G, n)`` permutations of all rays, or ``(G, K)`` of the last ``K`` (the
            object keypoints, e.g. ``template.keypoint_permutations``); identity rows are skipped.
        flip: add horizontally flipped copies.
    Returns:
        ``items_aug (N * (1 + G') * (1 + flip), n + 1, 3)`` float64 in blocks of ``N``: originals,
        then each permutation, then the flips of all of those; ``source_index (N_aug,)`` int64, the
        original item of each; ``kind (N_aug,)`` str: ``"orig"``, ``"perm{g}"``, ``"flip"``,
        ``"flip+perm{g}"`` (``g`` = row of ``permutations``, counted from 1 without the identity).
    """
    X = as_items(items)
    N, n1, _ = X.shape
    n = n1 - 1
    names = list(keypoint_names)
    if len(names) != n:
        raise ValueError(f"{len(names)} keypoint names for items with n = {n} rays")
    perms = _full_permutations(permutations, n)
    blocks, kinds = [X], ["orig"]
    for g, perm in enumerate(perms, start=1):
        blocks.append(permute_items(X, perm))
        kinds.append(f"perm{g}")
    if flip:
        for b, kd in list(zip(blocks, kinds)):
            blocks.append(flip_items(b, names))
            kinds.append("flip" if kd == "orig" else f"flip+{kd}")
    out = np.concatenate(blocks, axis=0)
    source = np.tile(np.arange(N, dtype=np.int64), len(blocks))
    kind = np.repeat(np.array(kinds), N)
    return out, source, kind


def anchor_layouts(
    layouts: np.ndarray, kind: Sequence[str], keypoint_names: Sequence[str], permutations=None
) -> np.ndarray:
    """The true 3D keypoints of KNN-table rows, relabelled / mirrored as the row's ``kind`` says.

    A row of kind ``perm{g}`` is the frame relabelled by permutation ``g``, ``flip`` its mirror image (see
    above): the same transforms apply to 3D points (``X'_k = M X_sigma(k)``), so the virtual views
    of the transformed layout are the transformed virtual views.

    Args:
        layouts: ``(N, n, 3)`` the true keypoints of each row's source frame.
        kind: ``(N,)`` the rows' kinds (``orig``, ``perm{g}``, ``flip``, ``flip+perm{g}``).
        keypoint_names: ``(n,)`` names; permutations: as given to :func:`augment` for the table.
    """
    L = np.asarray(layouts, dtype=np.float64)
    kind = np.asarray(kind).astype(str)
    if L.ndim != 3 or L.shape[0] != len(kind):
        raise ValueError(f"layouts must be (N={len(kind)}, n, 3), got {L.shape}")
    # points as pseudo-items: a zero camera row, which permutations keep and the mirror leaves at zero
    pseudo = np.concatenate([L, np.zeros((len(L), 1, 3))], 1)
    aug, src, kinds = augment(pseudo, keypoint_names, permutations, flip=bool(np.char.startswith(kind, "flip").any()))
    lookup = {(str(k), int(s)): i for i, (k, s) in enumerate(zip(kinds, src))}
    missing = sorted({k for k in kind if (k, 0) not in lookup})
    if missing:
        raise ValueError(
            f"KNN rows of kinds {missing} cannot be rebuilt from the permutations given "
            f"(known kinds: {sorted(set(kinds.tolist()))})"
        )
    rows = np.array([lookup[(k, i)] for i, k in enumerate(kind)])
    return aug[rows, :-1]
