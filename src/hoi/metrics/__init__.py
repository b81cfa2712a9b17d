"""Evaluation of human-object reconstructions and the paper's result tables.

Protocols (metres inside, cm and degrees reported; both meshes in the body frame of docs/conventions.md, pelvis at the
origin with zero global orientation, object ``X = s * V @ R.T + t``):

- **WildHOI** (the paper's outdoor-dataset experiments): chamfer distance between 10,000 surface samples of
  the predicted and the true mesh, body and object separately, *without* alignment (``wildhoi_smpl_cm``,
  ``wildhoi_object_cm``); plus the object's symmetry-aware rotation error (``rotation_deg``, minimum over the
  category's symmetries) and its translation error relative to the body (``translation_cm``).
- **BEHAVE** (the paper's BEHAVE experiments): the same chamfers after one similarity Procrustes (scale,
  rotation, translation) fitted on the concatenated body and object vertices, prediction onto truth
  (``behave_smpl_cm``, ``behave_object_cm``).

Public API::

    sample_surface(vertices (V,3), faces (F,3), n, rng) -> (n, 3)
    chamfer_distance(a (N,3), b (M,3)) -> float
    mesh_chamfer(pred_vertices (V,3), true_vertices (V,3), faces (F,3), n_samples=10000, rng=None) -> float
    similarity_procrustes(X (N,3), Y (N,3)) -> (s, R (3,3), t (3,))
    apply_similarity(X (N,3), s, R, t) -> (N, 3)
    frame_errors(pred_body, true_body, body_faces, pred_obj, true_obj, obj_faces,
                 pred_R, true_R, pred_t, true_t, symmetry, rng, n_samples=10000) -> dict
    object_vertices(template, R, t, scale, articulation) -> (Vo, 3)
    evaluate_fit(fit, truth, body_model, template, seed=0, n_samples=10000) -> (DataFrame, dict)
    summary_table(records) -> DataFrame;  summary_markdown(records) -> str
    write_summary(records, csv_path, md_path);  read_metric_records(paths) -> list[dict]
"""

from hoi.metrics.evaluate import FIT_COLUMNS, METRIC_KEYS, TRUTH_COLUMNS, evaluate_fit, frame_errors, object_vertices
from hoi.metrics.procrustes import apply_similarity, similarity_procrustes
from hoi.metrics.summary import (
    SETTING_KEYS,
    behave_markdown,
    read_metric_records,
    summary_markdown,
    summary_table,
    validate_record,
    write_summary,
)
from hoi.metrics.surface import chamfer_distance, face_areas, mesh_chamfer, sample_surface

__all__ = [
    "FIT_COLUMNS",
    "METRIC_KEYS",
    "SETTING_KEYS",
    "TRUTH_COLUMNS",
    "apply_similarity",
    "behave_markdown",
    "chamfer_distance",
    "evaluate_fit",
    "face_areas",
    "frame_errors",
    "mesh_chamfer",
    "object_vertices",
    "read_metric_records",
    "sample_surface",
    "similarity_procrustes",
    "summary_markdown",
    "summary_table",
    "validate_record",
    "write_summary",
]
