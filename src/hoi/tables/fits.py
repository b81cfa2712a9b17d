"""The fit table: ``fit/{method}/{category}.parquet`` (schema ``fit``, version 1), written by the fit stage
(:func:`hoi.fit.stage.write_fit_table`) and read by the metrics: one row per fitted test frame.

Columns: ``video, frame_id``; fitted ``betas (nb,), body_pose (21, 3), cam_R (3, 3), cam_T (3,), K (4,),
obj_R (3, 3), obj_t (3,), obj_scale, obj_articulation (A,)`` (body frame, docs/conventions.md; articulations stay at 0);
the same with the prefix ``init_`` for the initial estimate; ``loss_<term>`` the final weighted losses;
``contact_body, contact_object`` the numbers of contact candidates; ``virtual_cameras (m, 3)`` the prior's virtual
cameras (methods with the prior only).

``fit/{category}.initial.parquet`` (:func:`hoi.fit.stage.write_initial_estimate`) is the same table with the ``video,
frame_id, K`` and ``init_`` columns only: the initial estimate every method starts from, scored once by the metrics.
Its metadata: ``category``, ``method`` (``initial``), ``skipped`` (a list of ``{video, frame_id, reason, detail}``),
``frame_selection``.
"""

from __future__ import annotations

from collections.abc import Sequence

from hoi.io import read_table

SCHEMA, VERSION = "fit", 1


def read_fit_table(path) -> tuple[dict, dict]:
    """Read a ``fit`` table: ``(columns, metadata)``."""
    return read_table(path, SCHEMA, VERSION)


def skipped_counts(skipped: Sequence[dict]) -> dict[str, int]:
    """``{reason: frames}`` of a list of skipped frames (a fit table's metadata ``skipped``, ``FitInputs.skipped``)."""
    out: dict[str, int] = {}
    for s in skipped:
        out[s["reason"]] = out.get(s["reason"], 0) + 1
    return dict(sorted(out.items()))
