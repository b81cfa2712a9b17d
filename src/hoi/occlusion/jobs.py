"""The two jobs the workflow runs on this library: the occlusion maps of a video's annotated meshes (the annotate job,
and rule occlusion for imported annotations) and a category's mean maps over its train videos (rule mean_occlusion)."""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence

import numpy as np
import torch

from hoi.body import BodyModel
from hoi.io import read_table
from hoi.objects import load_template
from hoi.occlusion.figure import write_mean_occlusion_figure
from hoi.occlusion.mean import mean_occlusion, save_mean_occlusion
from hoi.occlusion.video import occlusion_for_frames, write_occlusion_table
from hoi.tables.annotations import SCHEMA as ANNOTATION_SCHEMA

log = logging.getLogger(__name__)


def fitted_meshes(ann: dict, template, body: BodyModel, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame vertices of the annotated body ``(T, Vb, 3)`` and object ``(T, Vo, 3)`` for ``rows``."""
    with torch.no_grad():
        out = body(
            torch.as_tensor(np.array(ann["betas"][rows]), dtype=body.dtype),
            torch.as_tensor(np.array(ann["body_pose"][rows]), dtype=body.dtype),
        )
    vb = out.vertices.double().numpy()
    R, t, s = ann["obj_R"][rows], ann["obj_t"][rows], ann["obj_scale"][rows]
    vo = s[:, None, None] * template.vertices[None] @ R.transpose(0, 2, 1) + t[:, None]
    return vb, vo


def video_occlusion(
    category: str, annotation_path: str | os.PathLike, out_path: str | os.PathLike, body: BodyModel
) -> dict:
    """Occlusion maps of a video's kept frames (render the fitted body and object, compare with the masks)."""
    ann, meta = read_table(annotation_path, ANNOTATION_SCHEMA)
    template = load_template(category)
    rows = np.flatnonzero(np.asarray(ann["kept"], dtype=bool))
    video = meta.get("video") or (ann["video"][0] if len(ann["video"]) else os.path.basename(str(annotation_path)))
    W, H = int(ann["width"][0]), int(ann["height"][0])
    if len(rows):
        vb, vo = fitted_meshes(ann, template, body, rows)
        occ = occlusion_for_frames(
            vb,
            body.faces.numpy(),
            vo,
            template.faces,
            ann["K"][rows],
            W,
            H,
            [ann["person_mask"][i] for i in rows],
            [ann["object_mask"][i] for i in rows],
            cam_R=ann["cam_R"][rows],
            cam_T=ann["cam_T"][rows],
        )
    else:
        occ = occlusion_for_frames(
            np.zeros((0, body.num_vertices, 3)),
            body.faces.numpy(),
            np.zeros((0, template.num_vertices, 3)),
            template.faces,
            ann["K"][:0],
            W,
            H,
            [],
            [],
        )
    write_occlusion_table(out_path, video, ann["frame_id"][rows].tolist(), occ, category)
    summary = {
        "frames": int(len(rows)),
        "body_occluded_per_frame": float(np.mean(occ.n_body_occluded)) if len(rows) else 0.0,
        "object_occluded_per_frame": float(np.mean(occ.n_object_occluded)) if len(rows) else 0.0,
    }
    log.info("%s/%s: %s", category, video, summary)
    return summary


def category_mean_occlusion(
    category: str, table_paths: Sequence[str | os.PathLike], out_npz, out_png, body: BodyModel
) -> dict:
    """Average the train videos' maps into ``occlusion/{category}.mean.npz`` and draw the heat-map figure."""
    mean = mean_occlusion(table_paths, category=category)
    save_mean_occlusion(out_npz, mean)
    template = load_template(category)
    write_mean_occlusion_figure(
        out_png,
        mean,
        body.v_template_rest.double().numpy(),
        body.faces.numpy(),
        template.vertices,
        template.faces,
        category=category,
    )
    return {
        "frames": mean.n_frames,
        "body_max": float(mean.body.max()),
        "object_max": float(mean.object.max()),
        "body_mean": float(mean.body.mean()),
        "object_mean": float(mean.object.mean()),
    }
