"""The object correspondence map codec: per test frame, the object's mask and the template coordinates of its
pixels (the paper's dense object-to-template correspondences, from which the object is placed).

Stored in the detections table's ``correspondence`` column as the bytes of a compressed ``.npz`` with three
arrays: ``shape`` ``(2,)`` = ``(H, W)``, ``mask`` = :func:`hoi.tables.masks.pack_mask` of the ``(H, W)`` object
mask, ``coords`` ``(M, 3)`` float16 template coordinates (metres, template frame) of the ``M`` mask pixels in
row-major order. An empty value means the frame has no map.
"""

from __future__ import annotations

import io

import numpy as np

from hoi.tables.masks import pack_mask, unpack_mask


def encode_correspondence(mask: np.ndarray, coords: np.ndarray) -> bytes:
    """``(H, W)`` bool mask and ``(H, W, 3)`` template coordinates -> bytes (only the mask pixels' coordinates are
    kept, as float16). Decode with :func:`decode_correspondence`."""
    mask = np.asarray(mask, dtype=bool)
    coords = np.asarray(coords)
    if mask.ndim != 2 or coords.shape != (*mask.shape, 3):
        raise ValueError(f"correspondence: mask (H, W) and coords (H, W, 3) expected, got {mask.shape}, {coords.shape}")
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        shape=np.array(mask.shape),
        mask=np.frombuffer(pack_mask(mask), np.uint8),
        coords=coords[mask].astype(np.float16),
    )
    return buf.getvalue()


def decode_correspondence(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`encode_correspondence`: ``(H, W)`` mask and ``(H, W, 3)`` float32 coordinates (0 off-mask).

    Raises:
        ValueError: the bytes are not a correspondence map (not an ``.npz`` without pickles, missing arrays, or a
            coordinate count that does not match the mask).
    """
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            H, W = (int(x) for x in z["shape"])
            mask = unpack_mask(z["mask"].tobytes(), H, W)
            values = z["coords"].astype(np.float32)
    except (OSError, KeyError, ValueError, EOFError) as e:
        raise ValueError(f"not a correspondence map ({e})") from None
    if values.shape != (int(mask.sum()), 3):
        raise ValueError(f"correspondence map: {values.shape[0]} coordinates for a mask of {int(mask.sum())} pixels")
    coords = np.zeros((H, W, 3), np.float32)
    coords[mask] = values
    return mask, coords
