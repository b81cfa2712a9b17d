"""Occlusion maps of every frame of a video, and the ``occlusion/{category}/{video}.parquet`` table."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa

from hoi.io import SchemaError, read_table, write_table
from hoi.render import DEFAULT_NEAR
from hoi.tables import pack_mask, unpack_mask

from . import _checks
from .bits import DEFAULT_DEPTH_TOL, occlusion_bits

SCHEMA = "occlusion"
VERSION = 1


def pack_bits(bits) -> bytes:
    """``(V,)`` bool -> ``(V + 7) // 8`` bytes (:func:`hoi.tables.pack_mask` of a 1-row mask)."""
    a = np.asarray(bits)
    if a.ndim != 1:
        raise ValueError(f"bits must have shape (V,), got {a.shape}")
    return pack_mask(a.astype(bool).reshape(1, -1))


def unpack_bits(data: bytes, n: int) -> np.ndarray:
    """Inverse of :func:`pack_bits`: ``(n,)`` bool; ValueError when the byte count does not fit ``n``."""
    return unpack_mask(bytes(data), 1, int(n))[0]


@dataclass(frozen=True, eq=False)
class FrameOcclusion:
    """Occlusion maps of ``T`` frames (the output of :func:`occlusion_for_frames`).

    Attributes:
        body_bits, object_bits: ``T`` packed bit strings (:func:`pack_bits`).
        n_body_occluded, n_object_occluded: ``(T,)`` int64 numbers of set bits.
        num_body_vertices, num_object_vertices: ``Vb``, ``Vo``.
        settings: the options used (``depth_tol``, ``visibility``, ``near``), recorded in the table metadata.
    """

    body_bits: list
    object_bits: list
    n_body_occluded: np.ndarray
    n_object_occluded: np.ndarray
    num_body_vertices: int
    num_object_vertices: int
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.body_bits)

    def unpacked(self) -> tuple[np.ndarray, np.ndarray]:
        """``(body (T, Vb) bool, object (T, Vo) bool)``."""
        return (
            _unpack_rows(self.body_bits, self.num_body_vertices, "body_bits"),
            _unpack_rows(self.object_bits, self.num_object_vertices, "object_bits"),
        )


def _unpack_rows(rows, n: int, name: str) -> np.ndarray:
    """``T`` packed rows -> ``(T, n)`` bool in one numpy call; SchemaError naming the first bad row."""
    nbytes = (n + 7) // 8
    rows = [None if r is None else bytes(r) for r in rows]
    for t, r in enumerate(rows):
        if r is None or len(r) != nbytes:
            raise SchemaError(
                f"{name} of row {t}: {0 if r is None else len(r)} bytes, expected {nbytes} for {n} vertices"
            )
    if not rows:
        return np.zeros((0, n), dtype=bool)
    flat = np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(len(rows), nbytes)
    return np.unpackbits(flat, axis=1, count=n).astype(bool)


def _per_frame_vertices(v, name: str) -> list:
    if hasattr(v, "detach"):
        v = v.detach().cpu().numpy()
    if isinstance(v, np.ndarray):
        if v.ndim != 3 or v.shape[2] != 3:
            raise ValueError(f"{name} must have shape (T, V, 3) or be a sequence of (V, 3), got {v.shape}")
        return list(v)
    try:
        return list(v)
    except TypeError:
        raise ValueError(f"{name} must have shape (T, V, 3) or be a sequence of (V, 3)") from None


def _per_frame_K(K, n: int) -> list:
    """One intrinsics for all frames (``(4,)``, 3x3, or an object with ``fx, fy, cx, cy``), or ``n`` of them."""
    if all(hasattr(K, a) for a in ("fx", "fy", "cx", "cy")):
        return [K] * n
    if hasattr(K, "detach"):
        K = K.detach().cpu().numpy()
    if isinstance(K, (list, tuple)) and K and all(hasattr(k, "fx") for k in K):
        items = list(K)
    else:
        try:
            a = np.asarray(K, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"K must be (fx, fy, cx, cy), a 3x3 matrix, or one of those per frame; got {K!r}"
            ) from None
        if a.shape in ((4,), (3, 3)):
            return [a] * n
        if a.ndim in (2, 3) and a.shape[1:] in ((4,), (3, 3)):
            items = list(a)
        else:
            raise ValueError(f"K must have shape (4,), (3, 3), (T, 4) or (T, 3, 3), got {a.shape}")
    if len(items) != n:
        raise ValueError(f"K has {len(items)} frames, expected {n}")
    return items


def occlusion_for_frames(
    body_verts,
    body_faces,
    obj_verts,
    obj_faces,
    K,
    width: int,
    height: int,
    person_masks,
    object_masks,
    *,
    cam_R=None,
    cam_T=None,
    depth_tol: float = DEFAULT_DEPTH_TOL,
    visibility: str = "pixel",
    near: float = DEFAULT_NEAR,
    backend: str = "auto",
) -> FrameOcclusion:
    """:func:`occlusion_bits` for ``T`` frames of one video.

    Args:
        body_verts: ``(T, Vb, 3)`` or ``T`` arrays ``(Vb, 3)``: the fitted body per frame, in the camera frame, or
            in the body frame when ``cam_R`` / ``cam_T`` are given (then ``X_cam = cam_R @ X + cam_T``).
        body_faces: ``(Fb, 3)`` shared by all frames.
        obj_verts, obj_faces: the fitted object likewise (same frame as ``body_verts``).
        K: ``(fx, fy, cx, cy)`` (or 3x3) shared by all frames, or ``T`` of them.
        width, height: image size (all frames).
        person_masks, object_masks: ``(T, H, W)`` bool, or ``T`` masks each ``(H, W)`` or packed bytes
            (:func:`hoi.tables.pack_mask`, as stored in the annotation tables).
        cam_R: optional ``(T, 3, 3)``; cam_T: optional ``(T, 3)`` (both or neither).
        depth_tol, visibility, near, backend: as :func:`occlusion_bits`.
    Returns:
        :class:`FrameOcclusion` (packed bits per frame and their counts).
    Raises:
        ValueError: inconsistent frame counts or any per-frame input error (message prefixed ``frame t:``).
    """
    bv = _per_frame_vertices(body_verts, "body_verts")
    ov = _per_frame_vertices(obj_verts, "obj_verts")
    n = len(bv)
    if len(ov) != n:
        raise ValueError(f"obj_verts has {len(ov)} frames, body_verts has {n}")
    width, height = _checks.image_size(width, height)
    Ks = _per_frame_K(K, n)
    pms = _per_frame_masks(person_masks, n, "person_masks")
    oms = _per_frame_masks(object_masks, n, "object_masks")
    R, T = _per_frame_cameras(cam_R, cam_T, n)
    bf = np.asarray(body_faces.detach().cpu().numpy() if hasattr(body_faces, "detach") else body_faces)
    of = np.asarray(obj_faces.detach().cpu().numpy() if hasattr(obj_faces, "detach") else obj_faces)
    nb = no = None
    body_rows, obj_rows = [], []
    cb = np.zeros(n, dtype=np.int64)
    co = np.zeros(n, dtype=np.int64)
    for t in range(n):  # one frame at a time: each frame is a vectorised render
        try:
            b = _checks.vertices(bv[t], "body_verts")
            o = _checks.vertices(ov[t], "obj_verts")
            if nb is None:
                nb, no = len(b), len(o)
            if len(b) != nb or len(o) != no:
                raise ValueError(
                    f"vertex count changed: body {len(b)} (first frame {nb}), object {len(o)} (first frame {no})"
                )
            if R is not None:
                b = b @ R[t].T + T[t]
                o = o @ R[t].T + T[t]
            bb, obits = occlusion_bits(
                b,
                bf,
                o,
                of,
                Ks[t],
                width,
                height,
                pms[t],
                oms[t],
                depth_tol=depth_tol,
                visibility=visibility,
                near=near,
                backend=backend,
            )
        except ValueError as e:
            raise ValueError(f"frame {t}: {e}") from None
        body_rows.append(pack_bits(bb))
        obj_rows.append(pack_bits(obits))
        cb[t] = int(bb.sum())
        co[t] = int(obits.sum())
    if nb is None:  # no frames: vertex counts from a (0, V, 3) array, else from the faces (max index + 1)
        nb = _count_hint(body_verts, bf)
        no = _count_hint(obj_verts, of)
    return FrameOcclusion(
        body_rows,
        obj_rows,
        cb,
        co,
        nb,
        no,
        {"depth_tol": float(depth_tol), "visibility": visibility, "near": float(near)},
    )


def _per_frame_cameras(cam_R, cam_T, n: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(cam_R (n, 3, 3), cam_T (n, 3))`` float64 (numpy or torch in), or ``(None, None)`` when neither is given;
    ValueError for one without the other, a wrong shape or a non-finite value."""
    if (cam_R is None) != (cam_T is None):
        raise ValueError("give both cam_R and cam_T, or neither")
    if cam_R is None:
        return None, None
    R = np.asarray(cam_R.detach().cpu().numpy() if hasattr(cam_R, "detach") else cam_R, dtype=np.float64)
    T = np.asarray(cam_T.detach().cpu().numpy() if hasattr(cam_T, "detach") else cam_T, dtype=np.float64)
    if R.shape != (n, 3, 3):
        raise ValueError(f"cam_R must have shape ({n}, 3, 3), got {R.shape}")
    if T.shape != (n, 3):
        raise ValueError(f"cam_T must have shape ({n}, 3), got {T.shape}")
    if not (np.isfinite(R).all() and np.isfinite(T).all()):
        raise ValueError("cam_R / cam_T contain NaN or infinite values")
    return R, T


def _count_hint(verts, faces) -> int:
    shape = getattr(verts, "shape", None)
    if shape is not None and len(shape) == 3:
        return int(shape[1])
    return int(faces.max()) + 1 if faces.size else 0


def _per_frame_masks(m, n: int, name: str) -> list:
    if hasattr(m, "detach"):
        m = m.detach().cpu().numpy()
    if isinstance(m, np.ndarray):
        if m.ndim != 3:
            raise ValueError(f"{name} must have shape (T, H, W) or be a sequence of masks, got {m.shape}")
        items = list(m)
    elif isinstance(m, (bytes, bytearray)):
        raise ValueError(f"{name} must hold one mask per frame")
    else:
        try:
            items = list(m)
        except TypeError:
            raise ValueError(f"{name} must be a sequence of masks") from None
    if len(items) != n:
        raise ValueError(f"{name} has {len(items)} frames, expected {n}")
    return items


@dataclass(frozen=True, eq=False)
class OcclusionTable:
    """One ``occlusion/{category}/{video}.parquet`` read back (:func:`read_occlusion_table`).

    Attributes:
        video: the video name; category: the object category.
        frame_ids: ``(T,)`` int64.
        body_bits: ``(T, Vb)`` bool; object_bits: ``(T, Vo)`` bool.
        metadata: the file metadata (vertex counts, settings, schema).
    """

    video: str
    category: str
    frame_ids: np.ndarray
    body_bits: np.ndarray
    object_bits: np.ndarray
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.frame_ids)

    @property
    def num_body_vertices(self) -> int:
        return int(self.body_bits.shape[1])

    @property
    def num_object_vertices(self) -> int:
        return int(self.object_bits.shape[1])


def write_occlusion_table(
    path: str | os.PathLike, video: str, frame_ids: Sequence[int], occ: FrameOcclusion, category: str
) -> None:
    """Write ``occ`` as ``occlusion/{category}/{video}.parquet`` (schema ``"occlusion"`` v1), atomically."""
    if not isinstance(video, str) or not video:
        raise ValueError(f"video must be a non-empty string, got {video!r}")
    if not isinstance(category, str) or not category:
        raise ValueError(f"category must be a non-empty string, got {category!r}")
    if not isinstance(occ, FrameOcclusion):
        raise ValueError(f"occ must be a FrameOcclusion, got {type(occ).__name__}")
    fid = np.asarray(frame_ids)
    if fid.ndim != 1 or len(fid) != len(occ):
        raise ValueError(f"frame_ids must have shape ({len(occ)},), got {fid.shape}")
    if len(fid) and not np.issubdtype(fid.dtype, np.integer):
        raise ValueError(f"frame_ids must be integers, got dtype {fid.dtype}")
    if len(np.unique(fid)) != len(fid):
        raise ValueError("frame_ids must be unique")
    nbytes_b, nbytes_o = (occ.num_body_vertices + 7) // 8, (occ.num_object_vertices + 7) // 8
    if any(len(r) != nbytes_b for r in occ.body_bits) or any(len(r) != nbytes_o for r in occ.object_bits):
        raise ValueError("packed bits do not match the vertex counts")
    columns = {
        "video": pa.array([video] * len(fid), type=pa.string()),
        "frame_id": pa.array(fid.astype(np.int64), type=pa.int64()),
        "body_bits": pa.array([bytes(r) for r in occ.body_bits], type=pa.binary()),
        "object_bits": pa.array([bytes(r) for r in occ.object_bits], type=pa.binary()),
        "n_body_occluded": pa.array(np.asarray(occ.n_body_occluded, dtype=np.int64), type=pa.int64()),
        "n_object_occluded": pa.array(np.asarray(occ.n_object_occluded, dtype=np.int64), type=pa.int64()),
    }
    meta = {
        "num_body_vertices": int(occ.num_body_vertices),
        "num_object_vertices": int(occ.num_object_vertices),
        "category": category,
        "video": video,
        **{k: v for k, v in dict(occ.settings).items()},
    }
    write_table(path, columns, SCHEMA, VERSION, metadata=meta)


def read_occlusion_table(path: str | os.PathLike, category: str | None = None) -> OcclusionTable:
    """Read an occlusion table; checks the schema, version, byte lengths, counts and (if given) the category.

    Raises:
        SchemaError (a ValueError): wrong schema/version, a missing column, inconsistent rows, other category.
    """
    cols, meta = read_table(path, SCHEMA, VERSION)
    for key in ("num_body_vertices", "num_object_vertices", "category"):
        if key not in meta:
            raise SchemaError(f"{path}: metadata lacks {key!r}")
    if category is not None and meta["category"] != category:
        raise SchemaError(f"{path}: is an occlusion table of category {meta['category']!r}, expected {category!r}")
    videos = cols["video"]
    vids = set(videos)
    if len(vids) > 1:
        raise SchemaError(f"{path}: holds several videos {sorted(vids)}")
    video = vids.pop() if vids else str(meta.get("video", ""))
    try:
        bb = _unpack_rows(cols["body_bits"], int(meta["num_body_vertices"]), "body_bits")
        ob = _unpack_rows(cols["object_bits"], int(meta["num_object_vertices"]), "object_bits")
    except SchemaError as e:
        raise SchemaError(f"{path}: {e}") from None
    nb = np.asarray(cols["n_body_occluded"], dtype=np.int64)
    no = np.asarray(cols["n_object_occluded"], dtype=np.int64)
    if not (np.array_equal(bb.sum(1), nb) and np.array_equal(ob.sum(1), no)):
        raise SchemaError(f"{path}: n_body_occluded / n_object_occluded disagree with the bits")
    return OcclusionTable(
        video=video,
        category=meta["category"],
        frame_ids=np.asarray(cols["frame_id"], dtype=np.int64),
        body_bits=bb,
        object_bits=ob,
        metadata=meta,
    )
