"""Diagnostic (reads the synthetic world's truth): how well a click protocol pins an object's pose down.

Solves the world's own clicks (the producer's ``object_clicks``) of ``--frames`` random train frames of a category
from no start, as the loop's round 0 does, and reports the symmetry-aware rotation error against the truth, the
share over 20 deg, and the click residual at the solution. A solution that fits the clicks as well as the truth
does but lies tens of degrees away means the clicks do not tell the poses apart (not that the solver failed).
Render the world once per protocol (config ``clicks.protocol``) and run this on each::

    python benchmarks/diagnose_click_protocol.py --results results-loop --category skateboard \
        --protocol keypoints --per-part 6
"""

from __future__ import annotations

import argparse

import numpy as np

from hoi.geometry.camera import annotation_intrinsics
from hoi.io import read_table
from hoi.objects import load_template, rotation_error_deg
from hoi.objpose.clicks import click_residuals, solve_object_poses
from hoi.objpose.errors import true_camera_poses
from hoi.objpose.protocol import ClickProtocol
from hoi.tables import detections as det_table
from hoi.tables import truth as truth_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True)
    ap.add_argument("--category", required=True)
    ap.add_argument("--protocol", default="keypoints", choices=["keypoints", "outline"])
    ap.add_argument("--per-part", type=int, default=6)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--fov-deg", type=float, default=55.0, help="the annotation camera (config annotate.fov_deg)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    protocol = ClickProtocol(a.protocol, a.per_part)
    tpl = load_template(a.category)
    det, _ = read_table(f"{a.results}/world/{a.category}/train.detections.parquet", det_table.SCHEMA)
    tr, _ = read_table(f"{a.results}/world/{a.category}/train.truth.parquet", truth_table.SCHEMA)
    clicks = np.asarray(det["object_clicks"], float)
    ok = np.flatnonzero((np.isfinite(clicks[:, :, 0]).sum(1) >= 4) & np.asarray(tr["interacting"], bool))
    rows = np.sort(np.random.default_rng(a.seed).choice(ok, min(a.frames, len(ok)), replace=False))
    W, H = int(tr["width"][rows[0]]), int(tr["height"][rows[0]])
    K = annotation_intrinsics(W, H, a.fov_deg)
    fit = solve_object_poses(
        clicks[rows], tpl, K, None, None, np.ones(len(rows)), min_clicks=4, image_size=(W, H), protocol=protocol
    )
    Rt, _ = true_camera_poses({k: np.asarray(tr[k])[rows] for k in ("cam_R", "cam_T", "obj_R", "obj_t")})
    rot = np.array([rotation_error_deg(fit.R[i], Rt[i], tpl.symmetry) for i in range(len(rows))])
    res = np.array(
        [
            np.nanmean(click_residuals(clicks[r], tpl, K, fit.R[i], fit.t[i], protocol=protocol))
            for i, r in enumerate(rows)
        ]
    )
    n = np.isfinite(clicks[rows, :, 0]).sum(1)
    print(
        f"{a.category} {a.protocol} x{a.per_part}: {len(rows)} frames, median {np.median(n):.0f} clicks; rotation "
        f"median {np.median(rot):.1f} deg, {np.mean(rot > 20):.0%} over 20 deg; click residual median "
        f"{np.median(res):.2f} px"
    )


if __name__ == "__main__":
    main()
