"""Step 1 of the annotation: the interaction filter (paper, "Data Collection and Preprocessing").

A frame is kept when a person box and an object box exist and their IoU exceeds a threshold.
"""

from __future__ import annotations

import numpy as np

from hoi.tables.annotations import box_iou


def interaction_filter(
    person_box: np.ndarray,
    object_box: np.ndarray,
    iou_threshold: float,
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Keep frames with both boxes and box IoU > ``iou_threshold``.

    Returns:
        ``kept (N,) bool``, ``reasons`` (N strings, empty when kept) and ``iou (N,)``.
    """
    person_box, object_box = np.asarray(person_box, np.float64), np.asarray(object_box, np.float64)
    iou = box_iou(person_box, object_box)
    has_p = np.isfinite(person_box).all(1)
    has_o = np.isfinite(object_box).all(1)
    reasons = []
    for hp, ho, v in zip(has_p, has_o, iou):
        if not hp:
            reasons.append("no person box")
        elif not ho:
            reasons.append("no object box")
        elif v <= iou_threshold:
            reasons.append(f"box IoU {v:.3f} <= {iou_threshold}")
        else:
            reasons.append("")
    kept = np.array([r == "" for r in reasons], dtype=bool)
    return kept, reasons, iou
