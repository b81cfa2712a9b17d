"""The fit stage of the DAG: ``fit/{method}/{category}.parquet`` (schema ``fit``, version 1, :mod:`hoi.tables.fits`).

The test frames are the test videos' frames where both the person and the object were detected (the
interaction filter, which selects training frames, is not applied: test frames include non-contact
interactions). Everything a frame is fitted from comes from the detector outputs (keypoints, masks, the
body and object estimates and the object's correspondence map) and the frame image (the flow's condition): the
annotator's clicks, which fixed the test videos' annotated object poses, are not used.

The table's columns are documented with its schema, :mod:`hoi.tables.fits`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import yaml

from hoi.fit.optimize import FitInputs, FitResult, FitSettings, fit_frames, initial_estimate
from hoi.flow.crop import square_crop
from hoi.flow.model import flow_metadata, load_flow
from hoi.io import read_table, write_table
from hoi.objects import load_template, template_file
from hoi.occlusion.mean import load_mean_occlusion
from hoi.render import interpolate, rasterize
from hoi.seeding import rng as make_rng
from hoi.tables import decode_correspondence, encode_correspondence, gather_rows, read_videos, select_rows, unpack_mask
from hoi.tables import detections as det_table
from hoi.tables import truth as truth_table
from hoi.tables.annotations import SCHEMA as ANNOTATION_SCHEMA
from hoi.tables.detections import default_body_estimate, rescale_camera
from hoi.tables.fits import SCHEMA, VERSION, skipped_counts
from hoi.tables.frames import decode_jpeg, read_frames
from hoi.tables.truth import archetype_labels, true_layouts, truth_archetypes, truth_labels

log = logging.getLogger(__name__)

PHOSA_PARTS = Path(__file__).with_name("phosa_parts.yaml")


def phosa_fine_skipped(category: str) -> str | None:
    """Why PHOSA's fine interaction term is skipped for ``category``, or None when it has part pairs: a template
    from a dataset's scan (:mod:`hoi.objects.mesh_template`, BEHAVE's objects) has no authored parts to pair, and
    PHOSA itself runs without the fine term for objects it has no part pairs for."""

    with open(PHOSA_PARTS) as f:
        table = yaml.safe_load(f)
    if category in table and template_file(category) is None:
        return None
    return f"no PHOSA part pairs for {category}: its template is a scanned mesh without authored parts"


def phosa_part_pairs(category: str, body, template) -> list:
    """PHOSA's hand-made (body part, object part) interaction pairs of a category, as vertex index tensors; empty
    for a scanned template (:func:`phosa_fine_skipped`)."""
    import torch

    with open(PHOSA_PARTS) as f:
        table = yaml.safe_load(f)
    if template_file(category) is not None:
        log.info("%s: %s; PHOSA's fine interaction term is skipped", category, phosa_fine_skipped(category))
        return []
    if category not in table:
        raise ValueError(f"{PHOSA_PARTS}: no PHOSA part pairs for category {category!r}")
    pairs = []
    for body_part, obj_part in table[category]:
        if obj_part not in template.contact_regions:
            raise ValueError(
                f"{PHOSA_PARTS}: {category} has no contact region {obj_part!r} "
                f"(regions: {sorted(template.contact_regions)})"
            )
        pairs.append((body.part_vertices(body_part), torch.as_tensor(np.array(template.contact_regions[obj_part]))))
    return pairs


class FrameSkipped(ValueError):
    """A test frame that cannot be fitted: it is skipped with its ``reason`` (a short phrase; the message has the
    file and the frame) and the rest of its category goes on. A job fails only when no frame of its category can
    be fitted."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


#: the fewest correspondence pixels that place an object (a rigid pose from 2D-3D pairs needs 4)
MIN_CORRESPONDENCES = 4


def _correspondences(data: bytes, n_max: int, rng: np.random.Generator, where: str):

    if not data:
        raise FrameSkipped("no correspondence map", f"{where}: no object correspondence map (test frames need one)")
    try:
        mask, coords = decode_correspondence(data)
    except ValueError as e:
        raise FrameSkipped("unreadable correspondence map", f"{where}: {e}") from None
    rows, cols = np.nonzero(mask)
    if len(rows) < MIN_CORRESPONDENCES:
        raise FrameSkipped(
            "correspondence map too small",
            f"{where}: the correspondence map covers {len(rows)} pixels, too few to fit the object",
        )
    pick = rng.choice(len(rows), size=min(n_max, len(rows)), replace=False)
    rows, cols = rows[pick], cols[pick]
    return np.stack([cols + 0.5, rows + 0.5], 1), coords[rows, cols].astype(np.float64)


def with_estimates(d: dict, ann: dict, rows: np.ndarray) -> dict:
    """The test frames' detections with the estimates a detections table may lack: without a body estimate the
    annotation's (:func:`hoi.tables.detections.default_body_estimate`, the start of its refit), without an object
    estimate the annotated object pose (from the clicks) in the camera frame, ``R_c = cam_R obj_R``,
    ``t_c = cam_R obj_t + cam_T`` (the annotation's body camera)."""

    out = dict(d)
    if det_table.BODY_ESTIMATE[0] not in d:
        nb = int(np.asarray(ann["betas"]).shape[1])  # the body model's, as the annotation refit it
        box, K = np.asarray(ann["person_box"])[rows], ann["K"][rows[0]]
        out.update(default_body_estimate(box, K, nb, d["keypoints"], d["keypoint_conf"]))
    if det_table.OBJECT_ESTIMATE[0] not in d:
        cam_R, cam_T = ann["cam_R"][rows], ann["cam_T"][rows]
        out["est_obj_R"] = cam_R @ ann["obj_R"][rows]
        out["est_obj_t"] = np.einsum("tij,tj->ti", cam_R, ann["obj_t"][rows]) + cam_T
    return out


def _rendered_correspondence(template, ann: dict, i: int, W: int, H: int, where: str) -> bytes:
    """A test frame without a correspondence map: the template rendered at its annotated pose (as the paper does for
    WildHOI-test), encoded as :mod:`hoi.tables.correspondence`. FrameSkipped when the frame has no annotated pose."""

    R, t, s = ann["obj_R"][i], ann["obj_t"][i], float(ann["obj_scale"][i])
    cam_R, cam_T = ann["cam_R"][i], ann["cam_T"][i]
    if not (np.isfinite(R).all() and np.isfinite(t).all() and np.isfinite(cam_R).all() and np.isfinite(cam_T).all()):
        raise FrameSkipped("no correspondence map", f"{where}: no correspondence map and no annotated object pose")
    V = np.asarray(template.vertices, dtype=np.float64)
    X_cam = (s * V @ R.T + t) @ cam_R.T + cam_T
    frag = rasterize([(X_cam, template.faces)], *ann["K"][i], W, H)
    return encode_correspondence(frag.mask(0), interpolate(frag, 0, V))


#: the skip reason of a test frame the annotation's interaction filter rejected.
INTERACTION_REJECTED = "not an interaction frame"
#: ``FitInputs.frame_selection`` when no test frame of a category passed the filter and every detected one is fitted.
ALL_DETECTED = "every detected frame (none passed the interaction filter)"


#: the columns of :class:`FitInputs` that :class:`_TestFrames` collects frame by frame
_FRAME_COLUMNS = (
    *("video", "frame_id", "K", "keypoints", "keypoint_conf", "person_mask", "object_mask", "px", "xyz"),
    *("init_betas", "init_body_pose", "init_cam_R", "init_cam_T", "init_obj_R", "init_obj_t", "crops"),
)
#: what the fit reads of a test video's annotation table
_ANNOTATION_COLUMNS = (
    *("video", "frame_id", "kept", "drop_reason", "K", "width", "height", "person_box", "object_box"),
    *("betas", "cam_R", "cam_T", "obj_R", "obj_t", "obj_scale"),
)


class _TestFrames:
    """The test frames of a category, collected video by video (:meth:`add_video`) into the columns of
    :class:`FitInputs` (:meth:`fit_inputs`), with the frames left out and why (``skipped``)."""

    def __init__(self, category, detections, frames, crop_size, max_correspondences, seed, interaction_only):
        self.category, self.detections, self.frames = category, detections, frames
        self.crop_size, self.max_correspondences, self.seed = crop_size, max_correspondences, seed
        self.interaction_only = interaction_only
        self.det_by_video = read_videos(detections, det_table.SCHEMA, det_table.VERSION)
        self.template = load_template(category)
        self.cols: dict[str, list] = {k: [] for k in _FRAME_COLUMNS}
        self.size: tuple[int, int] | None = None
        self.skipped: list[dict] = []

    def _skip(self, video, frame_id: int, reason: str, detail: str) -> None:
        self.skipped.append({"video": str(video), "frame_id": int(frame_id), "reason": reason, "detail": detail})

    def _candidates(self, path, ann: dict) -> tuple[str | None, np.ndarray]:
        """The test frames of a video's detections table (a release's benchmark frames) with a detected person and
        object. The paper fits and scores interaction images: with ``interaction_only`` a frame that the
        annotation's interaction filter rejected is left out, and listed as skipped with the filter's reason
        (counted apart in the metrics). Returns the video and the kept rows of ``ann``."""
        video = ann["video"][0] if len(ann["video"]) else None
        if video is not None and video not in self.det_by_video:
            raise ValueError(f"{path}: no detections table for its video {video!r}")
        detected = set() if video is None else set(np.asarray(self.det_by_video[video]["frame_id"]).tolist())
        candidate = (
            np.isfinite(ann["person_box"]).all(1)
            & np.isfinite(ann["object_box"]).all(1)
            & np.isin(ann["frame_id"], list(detected))
        )
        if self.interaction_only:
            rejected = candidate & ~np.asarray(ann["kept"], bool)
            for i in np.flatnonzero(rejected):
                fid = int(ann["frame_id"][i])
                self._skip(video, fid, INTERACTION_REJECTED, f"{path}: frame {fid}: {ann['drop_reason'][i]}")
            candidate &= ~rejected
        return video, np.flatnonzero(candidate)

    def add_video(self, path) -> None:
        """Add the fittable test frames of one video's annotation table."""
        ann, _ = read_table(path, ANNOTATION_SCHEMA, columns=list(_ANNOTATION_COLUMNS))
        video, kept = self._candidates(path, ann)
        if not len(kept):
            return
        if self.size is None:
            self.size = (int(ann["width"][0]), int(ann["height"][0]))
        elif self.size != (int(ann["width"][0]), int(ann["height"][0])):
            raise ValueError(
                f"{path}: image size {ann['width'][0]}x{ann['height'][0]} differs from the other test "
                f"videos' {self.size[0]}x{self.size[1]}"
            )
        fids = ann["frame_id"][kept]
        d = with_estimates(select_rows(self.det_by_video[video], video, fids, str(self.detections[video])), ann, kept)
        K = ann["K"][kept]
        fr = images = None
        if self.crop_size is not None:
            if not self.frames or video not in self.frames:
                raise ValueError(f"{path}: no frames table for its video {video!r} (the image crops need one)")
            fr = read_frames(self.frames[video])
            images = {int(f): j for j, f in enumerate(fr.frame_id)}
        cam_T0 = rescale_camera(
            np.asarray(d["est_cam_T"]), np.asarray(d["est_focal"]), np.asarray(d["est_princpt"]), K[0]
        )
        for j, i in enumerate(kept):
            self._add_frame(video, ann, int(i), d, j, K[j], cam_T0[j], fr, images)

    def _add_frame(self, video, ann: dict, i: int, d: dict, j: int, K, cam_T0, fr, images) -> None:
        """One frame: annotation row ``i``, detections row ``j``; skipped (with its reason) when it cannot be fitted."""
        fid = int(ann["frame_id"][i])
        W, H = self.size
        where = f"{self.detections[video]} ({video} frame {fid})"
        r = make_rng(self.seed, "fit", self.category, video, fid)
        try:
            if not (np.isfinite(d["est_obj_R"][j]).all() and np.isfinite(d["est_obj_t"][j]).all()):
                raise FrameSkipped("no object estimate", f"{where}: no object estimate and no annotated pose")
            data = d["correspondence"][j] or _rendered_correspondence(self.template, ann, i, W, H, where)
            px, xyz = _correspondences(data, self.max_correspondences, r, where)
            if images is not None and fid not in images:
                raise FrameSkipped("no frame image", f"{self.frames[video]}: no frame {fid}")
        except FrameSkipped as e:
            self._skip(video, fid, e.reason, str(e))
            log.warning("skipping a test frame: %s", e)
            return
        cols = self.cols
        cols["video"].append(video)
        cols["frame_id"].append(fid)
        cols["K"].append(K)
        cols["keypoints"].append(d["keypoints"][j])
        cols["keypoint_conf"].append(d["keypoint_conf"][j])
        cols["person_mask"].append(unpack_mask(d["person_mask"][j], H, W))
        cols["object_mask"].append(unpack_mask(d["object_mask"][j], H, W))
        cols["px"].append(px)
        cols["xyz"].append(xyz)
        for k in ("betas", "body_pose", "cam_R", "obj_R", "obj_t"):
            cols[f"init_{k}"].append(d[f"est_{k}"][j])
        cols["init_cam_T"].append(cam_T0)
        if images is not None:
            img = decode_jpeg(fr.jpeg[images[fid]])
            ob = ann["object_box"][i]
            pb = ann["person_box"][i]
            cols["crops"].append(square_crop(img, pb, ob if np.isfinite(ob).all() else None, size=self.crop_size))

    def fit_inputs(self) -> FitInputs:
        """The collected frames as :class:`FitInputs` (correspondences padded to the most of any frame)."""
        cols = self.cols
        M = max(len(p) for p in cols["px"])
        B = len(cols["video"])
        px, xyz, w = np.zeros((B, M, 2)), np.zeros((B, M, 3)), np.zeros((B, M))
        for b, (p, x) in enumerate(zip(cols["px"], cols["xyz"])):
            px[b, : len(p)], xyz[b, : len(p)], w[b, : len(p)] = p, x, 1.0
        st = lambda k: np.stack(cols[k]).astype(np.float64)  # noqa: E731
        return FitInputs(
            video=cols["video"],
            frame_id=np.asarray(cols["frame_id"], np.int64),
            K=st("K"),
            width=self.size[0],
            height=self.size[1],
            keypoints=st("keypoints"),
            keypoint_conf=st("keypoint_conf"),
            person_mask=np.stack(cols["person_mask"]),
            object_mask=np.stack(cols["object_mask"]),
            corr_pixels=px,
            corr_coords=xyz,
            corr_weights=w,
            init_betas=st("init_betas"),
            init_body_pose=st("init_body_pose"),
            init_cam_R=st("init_cam_R"),
            init_cam_T=st("init_cam_T"),
            init_obj_R=st("init_obj_R"),
            init_obj_t=st("init_obj_t"),
            crops=np.stack(cols["crops"]) if cols["crops"] else None,
            skipped=self.skipped,
        )


def load_fit_inputs(
    category: str,
    annotation_paths: Sequence,
    detections: Mapping[str, str | os.PathLike],
    frames: Mapping[str, str | os.PathLike] | None = None,
    crop_size: int | None = None,
    max_correspondences: int = 300,
    seed: int = 0,
    interaction_only: bool = True,
) -> FitInputs:
    """Collect the test frames of a category into :class:`FitInputs`.

    A frame that cannot be fitted (no or a too small object correspondence map, no image for the crop) is left out
    and listed in ``FitInputs.skipped`` with its reason; so is, with ``interaction_only`` (the paper's test images
    are interaction images), a frame that the annotation's interaction filter rejected (reason ``not an
    interaction frame``). When the filter leaves no frame of the category at all, every detected frame is fitted
    instead and ``FitInputs.frame_selection`` says so. ValueError only when no frame is left.

    Args:
        annotation_paths: the test videos' annotation tables (detected boxes and the fitting camera ``K``).
        detections: ``{video: detections table}`` of the test videos (:mod:`hoi.tables.detections`).
        frames: ``{video: frames table}`` (for the image crops; None when the flow is not image-conditioned).
        crop_size: the flow's crop size.
    """
    test = _TestFrames(category, detections, frames, crop_size, max_correspondences, seed, interaction_only)
    for path in annotation_paths:
        test.add_video(path)
    if not test.cols["video"] and interaction_only and any(x["reason"] == INTERACTION_REJECTED for x in test.skipped):
        # No frame of the category passed the interaction filter: fit every detected frame rather than none, and
        # say so (FitInputs.frame_selection travels to the fit table and the metrics record).
        log.warning("%s: no test frame passed the interaction filter; fitting every detected test frame", category)
        inp = load_fit_inputs(
            category, annotation_paths, detections, frames, crop_size, max_correspondences, seed, interaction_only=False
        )
        inp.frame_selection = ALL_DETECTED
        return inp
    if not test.cols["video"]:
        why = f"; skipped: {skipped_counts(test.skipped)} (first: {test.skipped[0]['detail']})" if test.skipped else ""
        raise ValueError(
            f"{category}: no test frames with a detected person and object to fit "
            f"(annotations: {list(map(str, annotation_paths))}){why}"
        )
    return test.fit_inputs()


def add_truth(inp: FitInputs, truth: Mapping, layout: bool = False, archetype: bool = False) -> FitInputs:
    """The prior diagnosis's oracles: set ``inp.target_layout`` (the true layout) and / or ``inp.archetype`` (the
    true archetype labels) of the frames from the truth tables ``{video: path}``."""

    if layout:
        inp.target_layout, _ = true_layouts(truth, inp.video, inp.frame_id)
    if archetype:
        arch, _ = truth_labels(truth, np.asarray(inp.video).astype(str), inp.frame_id)
        inp.archetype = archetype_labels(truth_archetypes(truth), arch, np.zeros(len(inp), bool))
    return inp


def use_true_intrinsics(inp: FitInputs, K) -> FitInputs:
    """Fit with the frames' true intrinsics ``K (B, 4)`` (the oracle-annotations flow's convention): ``inp.K``
    becomes ``K``, and the body's starting translation is moved to it as an estimator's is (its origin keeps its
    pixel, its depth scales with the focal length, :func:`hoi.tables.detections.rescale_camera`). The object's
    start, a metric pose in the camera frame, is kept. Returns ``inp``, changed in place."""

    K = np.asarray(K, np.float64)
    if K.shape != (len(inp), 4) or not np.isfinite(K).all() or (K[:, :2] <= 0).any():
        raise ValueError(f"use_true_intrinsics: K must be ({len(inp)}, 4) finite with positive focal lengths")
    K0 = np.asarray(inp.K, np.float64)
    T = np.asarray(inp.init_cam_T, np.float64)
    inp.init_cam_T = np.concatenate(
        [rescale_camera(T[i : i + 1], K0[i : i + 1, :2], K0[i : i + 1, 2:], K[i]) for i in range(len(inp))]
    )
    inp.K = K
    return inp


def write_fit_table(path, inp: FitInputs, res: FitResult, n_articulation: int, metadata: dict) -> None:
    """Write a :class:`FitResult` as the ``fit`` table (:mod:`hoi.tables.fits`)."""
    B = len(inp)
    art = np.zeros((B, max(1, n_articulation)))
    cols = {
        "video": list(inp.video),
        "frame_id": inp.frame_id,
        "K": inp.K,
        "betas": res.betas,
        "body_pose": res.body_pose,
        "cam_R": res.cam_R,
        "cam_T": res.cam_T,
        "obj_R": res.obj_R,
        "obj_t": res.obj_t,
        "obj_scale": res.obj_scale,
        "obj_articulation": art,
        **{f"init_{k}": v for k, v in res.init.items()},
        "init_obj_articulation": art,
        **{f"loss_{k}": v for k, v in res.losses.items()},
        "contact_body": res.contact_candidates[:, 0],
        "contact_object": res.contact_candidates[:, 1],
    }
    if res.virtual_cameras is not None:
        cols["virtual_cameras"] = res.virtual_cameras
    write_table(path, cols, SCHEMA, VERSION, metadata=metadata)


def write_initial_estimate(
    category: str, annotation_paths: Sequence, detections: Mapping[str, str | os.PathLike], out_path, seed: int = 0
) -> dict:
    """The initial estimate of a category's test frames (the detectors' body and object estimates in the body frame,
    what every method starts from: :func:`hoi.fit.optimize.initial_estimate`) as a ``fit`` table of ``init_``
    columns only, ``fit/{category}.initial.parquet``: the metrics score it once for every method. The frames are
    those :func:`load_fit_inputs` takes without image crops (a method whose prior needs crops also skips a frame
    without its image; the metrics check that a fit has this table's frame count); its metadata lists the skipped
    ones."""

    inp = load_fit_inputs(category, annotation_paths, detections, max_correspondences=4, seed=seed)
    init = initial_estimate(inp)
    cols = {
        "video": list(inp.video),
        "frame_id": inp.frame_id,
        "K": inp.K,
        **{f"init_{k}": v for k, v in init.items()},
        "init_obj_articulation": np.zeros((len(inp), max(1, len(load_template(category).articulation)))),
    }
    meta = {
        "category": category,
        "method": "initial",
        "skipped": list(inp.skipped),
        "frame_selection": inp.frame_selection,
    }
    write_table(out_path, cols, SCHEMA, VERSION, metadata=meta)
    summary = {"frames": len(inp), "frames_skipped": len(inp.skipped)}
    log.info("%s/initial: %s", category, summary)
    return summary


def category_fit(
    category: str,
    method: str,
    settings: dict,
    annotation_paths: Sequence,
    detections: Mapping[str, str | os.PathLike],
    out_path,
    body,
    frames: Mapping[str, str | os.PathLike] | None = None,
    flow_path=None,
    mean_path=None,
    seed: int = 0,
    progress: Callable | None = None,
    truth: Mapping[str, str | os.PathLike] | None = None,
) -> dict:
    """Fit a category's test frames with one method and write ``fit/{method}/{category}.parquet``.

    Args:
        settings: the method's fit settings (:class:`FitSettings` fields plus ``max_correspondences``).
        flow_path: ``flow/{category}.pt`` (methods with the prior); mean_path: ``occlusion/{category}.mean.npz``.
        detections, frames: ``{video: table}`` of the test videos (:func:`load_fit_inputs`).
        truth: ``{video: truth table}``, read only by the ``oracle`` interaction and a flow conditioned on the
            true archetype (the prior diagnosis).
    Returns:
        figures for the log and MLflow.
    """

    settings = dict(settings)
    n_corr = int(settings.pop("max_correspondences", 300))
    cfg = FitSettings.from_dict(settings)
    template = load_template(category)
    flow = mean = None
    if cfg.uses_prior:
        if flow_path is None or not os.path.exists(flow_path):
            raise FileNotFoundError(f"{category}/{method}: the flow {flow_path} is missing; run the flow stage first")
        flow = load_flow(flow_path)
    if cfg.uses_contact:
        mean = load_mean_occlusion(mean_path, category)
    crop = flow.config.image_size if (flow is not None and flow.config.condition == "image") else None
    inp = load_fit_inputs(category, annotation_paths, detections, frames, crop, n_corr, seed)
    oracle_flow = flow is not None and flow.config.condition == "archetype"
    # a flow trained on the true 2.5D items (annotations: oracle) lives in the true cameras' convention: its test
    # frames are fitted with the true intrinsics, not the annotation's assumed field of view
    true_k = flow is not None and flow_metadata(flow_path).get("settings", {}).get("annotations") == "oracle"
    if cfg.interaction == "oracle" or oracle_flow or true_k:
        if not truth:
            raise FileNotFoundError(
                f"{category}/{method}: the oracle interaction and the oracle flows (true archetype, true items) "
                "need the test videos' truth tables, got none"
            )
        add_truth(inp, truth, layout=cfg.interaction == "oracle", archetype=oracle_flow)
        if true_k:
            use_true_intrinsics(inp, gather_rows(truth, truth_table.SCHEMA, inp.video, inp.frame_id, ["K"])["K"])
    pairs = phosa_part_pairs(category, body, template) if cfg.interaction == "phosa" else None
    log.info(
        "%s/%s: fitting %d test frames (%d + %d + %d steps)",
        category,
        method,
        len(inp),
        cfg.steps_object,
        cfg.steps_relative,
        cfg.steps_all,
    )
    res = fit_frames(
        inp,
        body,
        template,
        cfg,
        flow=flow,
        mean_map=mean,
        phosa_pairs=pairs,
        seed=seed,
        progress=progress,
        desc=f"fit {method}/{category}",
    )
    write_fit_table(
        out_path,
        inp,
        res,
        len(template.articulation),
        {
            "category": category,
            "method": method,
            "settings": {**settings, "max_correspondences": n_corr},
            "flow": str(flow_path) if flow is not None else None,
            "seconds_per_frame": res.seconds / len(inp),
            "skipped": list(inp.skipped),
            "frame_selection": inp.frame_selection,
            **({"phosa_fine_skipped": phosa_fine_skipped(category)} if cfg.interaction == "phosa" else {}),
        },
    )
    summary = {
        "frames": len(inp),
        "seconds": res.seconds,
        "seconds_per_frame": res.seconds / len(inp),
        "frames_skipped": len(inp.skipped),
        **{f"loss_{k}": float(np.mean(v)) for k, v in res.losses.items()},
        "contact_body_mean": float(res.contact_candidates[:, 0].mean()),
        "contact_object_mean": float(res.contact_candidates[:, 1].mean()),
    }
    log.info("%s/%s: %s", category, method, summary)
    return summary
