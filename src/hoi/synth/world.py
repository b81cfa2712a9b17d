"""The synthetic WildHOI-like world: many people doing similar interactions with one object category, each
video filmed from another viewpoint (the paper's "Internet as a multi-view capture system").

:func:`render_category` writes, for one category: ``videos/{video}.mp4`` (MPEG-4), ``{split}.truth.parquet``
(ground truth per source frame), ``{split}.detections.parquet`` (simulated detector outputs per source frame) and
``manifest.csv`` (the videos, their split and these tables): exactly the input contract of :mod:`hoi.tables`, one
producer beside the dataset readers. With ``world.unseen_archetype`` (the unseen-interaction probe), one archetype
of a category is held out of every train video and shown by extra test videos (:func:`assign_archetypes`).
Everything is drawn from ``rng(seed, "world", category, video)``, so a category is reproducible from one seed.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from scipy.spatial.transform import Rotation

from hoi.body import BodyModel
from hoi.geometry import look_at
from hoi.io import atomic_path, write_table
from hoi.objects import ObjectTemplate, load_template
from hoi.objpose.protocol import ClickProtocol
from hoi.progress import Progress
from hoi.render import interpolate, rasterize, shade
from hoi.seeding import rng as make_rng
from hoi.synth import detectors
from hoi.synth.archetypes import Archetype, load_archetypes
from hoi.synth.clicks import simulate_clicks
from hoi.synth.split import probe_videos, unseen_count, world_videos
from hoi.tables import VideoEntry, concat_columns, encode_correspondence, pack_mask, take_rows, write_manifest
from hoi.tables import detections as det_table
from hoi.tables import truth as truth_table
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS, SMPL_JOINT_NAMES

log = logging.getLogger(__name__)

#: Arms down, standing: the pose of frames where the object has been put aside.
STANDING_POSE = {"l_shoulder": [0.0, 0.0, -1.3], "r_shoulder": [0.0, 0.0, 1.3]}


@dataclass
class VideoPlan:
    """Everything random about one video, drawn up front."""

    video: str
    split: str
    archetype: Archetype
    betas: np.ndarray  # (num_betas,)
    pose_jitter: np.ndarray  # (21, 3)
    rot_jitter: np.ndarray  # (3,)
    transl_jitter: np.ndarray  # (3,)
    scale: float
    phase: float
    n_frames: int
    n_away: int  # first frames with the object put aside
    away_side: float
    azimuth: float
    elevation: float
    distance_scale: float
    fov_deg: float
    colors: dict
    path: CameraPath | None = None  # the camera's path and the person's turning (None: a static camera)
    grip_offsets: dict | None = None  # limb end -> (3,) object-frame offset of its reach target (None: exact)
    frame_phases: np.ndarray | None = None  # (n_frames,) the action's time of each frame (None: i / fps)


@dataclass(frozen=True)
class CameraPath:
    """How the viewpoint of one video changes over its frames (drawn up front, applied linearly in time).

    ``turn_rad``: the person's turn relative to the camera (azimuth change from the first to the last frame);
    ``elevation_rad``: the elevation change; ``zoom``: the focal length's change as a fraction of the framing
    margin (``distance_scale - 1``), signed (in or out); ``shake_rad``: the per-frame rotation jitter's std of a
    handheld camera.
    """

    turn_rad: float = 0.0
    elevation_rad: float = 0.0
    zoom: float = 0.0
    shake_rad: float = 0.0


def _standing_pose() -> np.ndarray:
    pose = np.zeros((NUM_BODY_POSE, 3))
    for name, v in STANDING_POSE.items():
        pose[SMPL_JOINT_NAMES.index(name) - 1] = v
    return pose


def plan_video(
    category: str,
    video: str,
    split: str,
    settings: dict,
    seed: int,
    body: BodyModel,
    archetypes: tuple[Archetype, ...],
    archetype: Archetype | None = None,
) -> VideoPlan:
    """Draw the actor, archetype (unless given), jitter, camera and colours of one video, and what makes it a
    video in the wild (:func:`_plan_in_the_wild`)."""
    r = make_rng(seed, "world", category, video)
    w = np.array([a.weight for a in archetypes])
    arch = archetypes[int(r.choice(len(archetypes), p=w / w.sum()))]
    if archetype is not None:  # assigned across the category's videos (assign_archetypes)
        arch = archetype
    jit, cam = settings["archetype_jitter"], settings["camera"]
    n_frames = max(1, int(round(settings["duration_s"] * settings["fps"])))
    away = r.random() < settings["away_fraction"]
    plan = VideoPlan(
        video=video,
        split=split,
        archetype=arch,
        betas=body.sample_betas(r, 1, settings["actor"]["beta_std"])[0],
        pose_jitter=r.normal(0, jit["pose_rad"], (NUM_BODY_POSE, 3)),
        rot_jitter=r.normal(0, jit["object_rot_rad"], 3),
        transl_jitter=r.normal(0, jit["object_transl_m"], 3),
        scale=float(r.uniform(1 - jit["scale"], 1 + jit["scale"])),
        phase=float(r.uniform(0, 2 * math.pi)),
        n_frames=n_frames,
        n_away=int(round(n_frames * r.uniform(0.25, 0.5))) if away and n_frames > 2 else 0,
        away_side=float(r.choice([-1.0, 1.0])),
        azimuth=math.radians(r.uniform(*cam["azimuth_deg"])),
        elevation=math.radians(r.uniform(*cam["elevation_deg"])),
        distance_scale=float(r.uniform(*cam["distance_scale"])),
        fov_deg=float(r.uniform(*cam["fov_deg"])),
        colors={
            "skin": r.uniform([0.45, 0.3, 0.2], [0.95, 0.8, 0.7]),
            "shirt": r.uniform(0.05, 0.95, 3),
            "trousers": r.uniform(0.05, 0.6, 3),
            "shoes": r.uniform(0.0, 0.3, 3),
            "sky": r.uniform([0.4, 0.5, 0.6], [0.8, 0.9, 1.0]),
            "ground": r.uniform([0.2, 0.2, 0.1], [0.6, 0.55, 0.45]),
            "horizon": float(r.uniform(0.35, 0.6)),
            "object_tint": r.uniform(0.8, 1.2, 3),
            "noise_seed": int(r.integers(2**31)),
        },
    )
    _plan_in_the_wild(plan, settings, make_rng(seed, "world-wild", category, video))
    return plan


def _plan_in_the_wild(plan: VideoPlan, settings: dict, r: np.random.Generator) -> None:
    """Draw what makes a video unlike a static studio shot, from its own stream ``r`` (so that a world with all
    of it off draws exactly what it drew before): the camera path, the object's size among the category's
    products, the grip's offset from the exact handle point, and each frame's phase of the action."""
    p = settings.get("camera", {}).get("path") or {}
    turn, elev = float(p.get("turn_deg", 0.0)), float(p.get("elevation_deg", 0.0))
    zoom, shake = float(p.get("zoom", 0.0)), float(p.get("shake_deg", 0.0))
    if turn or elev or zoom or shake:
        plan.path = CameraPath(
            turn_rad=math.radians(r.uniform(-turn, turn)),
            elevation_rad=math.radians(r.uniform(-elev, elev)),
            zoom=float(r.uniform(-zoom, zoom)),
            shake_rad=math.radians(shake),
        )
    sizes = settings.get("object_size")
    if sizes:
        rel, w = (
            np.asarray(sizes["relative"], float),
            np.asarray(sizes.get("weights") or [1.0] * len(sizes["relative"])),
        )
        if rel.shape != w.shape:
            raise ValueError(f"world.object_size: {len(rel)} sizes but {len(w)} weights")
        plan.scale = float(rel[int(r.choice(len(rel), p=w / w.sum()))])
    grip = float(settings.get("grip_offset_m", 0.0))
    if grip:
        plan.grip_offsets = {end: r.normal(0, grip, 3) for end in sorted(plan.archetype.reach)}
    if settings.get("action_phase", "continuous") == "sampled":
        plan.frame_phases = r.uniform(0, 1, plan.n_frames)  # fraction of the action's period: set per frame


def unseen_archetype(
    archetypes: tuple[Archetype, ...], settings: Mapping, seed: int, category: str
) -> Archetype | None:
    """The archetype the unseen-interaction probe holds out of every train video of ``category``
    (``world.unseen_archetype``; docs/evidence.md), drawn uniformly from a stream of its own, ``rng(seed,
    "unseen_archetype", category)``; None without the probe (off, or fewer than
    :data:`~hoi.synth.split.UNSEEN_MIN_ARCHETYPES` archetypes)."""
    if not unseen_count(settings, category):
        return None
    return archetypes[int(make_rng(seed, "unseen_archetype", category).integers(len(archetypes)))]


def assign_archetypes(
    split: Mapping[str, str],
    archetypes: tuple[Archetype, ...],
    seed: int,
    category: str,
    held_out: Archetype | None = None,
    probe: Collection[str] = (),
) -> dict[str, Archetype]:
    """Balanced archetypes (``world.archetypes: balanced``): the train videos cycle through the category's
    archetypes in a seeded order, so each has ``floor(n_train / A)`` train videos or more; each test video draws
    its archetype by weight among those. Every test archetype is then present in training.

    With the unseen-interaction probe, ``held_out`` is left out of the cycle (and so of every ordinary test video's
    draw) and every video of ``probe`` (test videos of ``split``) takes it. Without (None, no probe videos) the
    assignment is the one before the probe existed.

    Returns:
        ``{video: archetype}`` for every video of ``split`` (``{video: "train" | "test"}``).
    """
    r = make_rng(seed, "archetypes", category)
    train = [v for v, sp in split.items() if sp == "train"]
    keep = [held_out is None or a.name != held_out.name for a in archetypes]
    order = [int(i) for i in r.permutation(len(archetypes)) if keep[int(i)]]
    out = {v: archetypes[order[i % len(order)]] for i, v in enumerate(train)}
    seen = sorted({a.name for a in out.values()})
    pool = [a for a in archetypes if a.name in seen]
    w = np.array([a.weight for a in pool])
    probe = set(probe)
    for v, sp in split.items():
        if sp == "test" and v not in probe:
            out[v] = pool[int(r.choice(len(pool), p=w / w.sum()))]
    if probe:
        if held_out is None:
            raise ValueError(f"{category}: probe videos {sorted(probe)[:3]} but no held-out archetype")
        out.update({v: held_out for v in probe})
    return out


def video_archetypes(
    split: Mapping[str, str], archetypes: tuple[Archetype, ...], settings: Mapping, seed: int, category: str
) -> tuple[tuple[Archetype, ...], dict[str, Archetype]]:
    """What :func:`plan_video` draws each video's archetype from and the archetypes assigned up front, for the
    world's videos ``split`` (:func:`~hoi.synth.split.world_videos`): ``(drawn_from, {video: archetype})``.

    ``world.archetypes: balanced`` assigns every video (:func:`assign_archetypes`); ``drawn`` assigns none, each
    video draws by weight. With the unseen-interaction probe the held-out archetype (:func:`unseen_archetype`) is
    left out of ``drawn_from`` and assigned to every probe video; without it ``drawn_from`` is ``archetypes``.
    """
    probe, held = probe_videos(settings, category), unseen_archetype(archetypes, settings, seed, category)
    if settings.get("archetypes") == "balanced":
        assigned = assign_archetypes(split, archetypes, seed, category, held, probe)
    else:  # drawn: the ordinary videos draw among the others, the probe's take the held-out one
        assigned = {v: held for v in probe}
    return tuple(a for a in archetypes if held is None or a.name != held.name), assigned


def body_vertex_colors(body: BodyModel, plan: VideoPlan) -> np.ndarray:
    """``(V, 3)`` clothing colours from rest-pose height and the body's parts."""
    rest = body.v_template_rest.detach().cpu().numpy()
    c = np.empty((len(rest), 3))
    c[:] = plan.colors["shirt"]
    c[rest[:, 1] < -0.06] = plan.colors["trousers"]
    for part in ("left_foot", "right_foot"):
        c[body.part_vertices(part).numpy()] = plan.colors["shoes"]
    for part in ("head", "left_hand", "right_hand", "left_forearm", "right_forearm"):
        c[body.part_vertices(part).numpy()] = plan.colors["skin"]
    return c


def object_vertex_colors(template: ObjectTemplate, plan: VideoPlan, seed: int, per_video: bool = True) -> np.ndarray:
    """``(V, 3)`` one colour per part, tinted per video. With ``per_video`` each video draws its own part colours
    (products differ: one skateboard's deck is red, another's black), so a model cannot find a part by its colour;
    otherwise a part's colour is stable per category and part name (the world before per-video colours)."""
    key = (template.name, plan.video) if per_video else (template.name,)
    palette = np.array([make_rng(seed, "part-colour", *key, p).uniform(0.1, 0.9, 3) for p in template.part_names])
    return np.clip(palette[template.vertex_part] * plan.colors["object_tint"], 0, 1)


def background(plan: VideoPlan, height: int, width: int) -> np.ndarray:
    """``(H, W, 3)`` uint8: sky gradient above a textured ground."""
    r = np.random.default_rng(plan.colors["noise_seed"])
    rows = np.linspace(0, 1, height)[:, None, None]
    hz = plan.colors["horizon"]
    sky = plan.colors["sky"] * (1.0 - 0.35 * rows / max(hz, 1e-3))
    ground = plan.colors["ground"] * (0.8 + 0.3 * (rows - hz) / max(1 - hz, 1e-3))
    img = np.where(rows < hz, sky, ground) * np.ones((1, width, 1))
    noise = cv2.resize(
        r.normal(0, 0.035, (height // 24 + 2, width // 24 + 2, 3)), (width, height), interpolation=cv2.INTER_CUBIC
    )
    return (np.clip(img + noise, 0, 1) * 255).astype(np.uint8)


def _object_away_pose(vertices: np.ndarray, arch_rot: np.ndarray, side: float, floor_y: float):
    """The object put aside: on the floor beside the person, ``(R (3, 3), t (3,))``."""
    R = Rotation.from_rotvec(arch_rot).as_matrix()
    v = vertices @ R.T
    t = np.array([side * (0.9 + 0.5 * float(np.ptp(v[:, 0]))), floor_y - v[:, 1].min(), 0.3])
    return R, t


def video_cameras(
    plan: VideoPlan, points: np.ndarray, width: int, height: int, r: np.random.Generator
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per frame ``(cam_R (3, 3), cam_T (3,), K (4,))``: a camera that frames every point the video shows
    (``points (P, 3)``, body frame) from the planned direction, moved along the plan's :class:`CameraPath`
    (linearly from the first to the last frame: the person's turn, an elevation change, a zoom within the framing
    margin, and a handheld shake drawn from ``r``). Without a path, every frame has the same camera."""
    centre = 0.5 * (points.min(0) + points.max(0))
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    half_fov = math.radians(plan.fov_deg) / 2
    dist = radius / math.sin(half_fov) * plan.distance_scale
    f0 = 0.5 * width / math.tan(half_fov)
    path = plan.path or CameraPath()
    T = plan.n_frames
    out = []
    for i in range(T):
        a = i / (T - 1) if T > 1 else 0.0
        az, el = plan.azimuth + a * path.turn_rad, plan.elevation + a * path.elevation_rad
        d = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
        eye = centre + dist * d
        cam_R = look_at(torch.as_tensor(eye), torch.as_tensor(centre)).numpy()
        if path.shake_rad:
            cam_R = detectors.random_rotation(r, path.shake_rad) @ cam_R
        # a zoom in never crops what the margin keeps in view: the focal grows by at most distance_scale
        z = path.zoom * (plan.distance_scale - 1.0)
        f = f0 * (1.0 + (a if z >= 0 else 1.0 - a) * abs(z))
        out.append((cam_R, -cam_R @ eye, np.array([f, f, width / 2, height / 2])))
    return out


def simulate_video(
    plan: VideoPlan, settings: dict, body: BodyModel, template: ObjectTemplate, seed: int, category: str
) -> tuple[list[np.ndarray], dict, dict]:
    """Pose, render and detect one video. Returns ``(frames RGB, gt columns, detection columns)``."""
    T, fps = plan.n_frames, settings["fps"]
    W, H = int(settings["width"]), int(settings["height"])
    times = np.arange(T) / fps
    arch = plan.archetype
    with torch.no_grad():  # the actor's T-pose joints, for the IK
        rest_joints = body(torch.as_tensor(plan.betas[None], dtype=body.dtype)).joints[0].double().numpy()
        rest_floor = float(body(torch.as_tensor(plan.betas[None], dtype=body.dtype)).vertices[0, :, 1].min())
    art = dict(arch.articulation)
    obj_v_rest = template.vertices_at(**art)
    obj_kp_rest = template.keypoints_at(**art)
    R_rel, t_rel, poses = _video_motion(plan, times, template, rest_joints, rest_floor, obj_v_rest)
    with torch.no_grad():
        out = body(
            torch.as_tensor(np.repeat(plan.betas[None], T, 0), dtype=body.dtype),
            torch.as_tensor(poses, dtype=body.dtype),
        )
    verts = out.vertices.double().numpy()
    joints = out.joints.double().numpy()
    obj_v = plan.scale * obj_v_rest[None] @ R_rel.transpose(0, 2, 1) + t_rel[:, None]
    obj_kp = plan.scale * obj_kp_rest[None] @ R_rel.transpose(0, 2, 1) + t_rel[:, None]

    pts = np.concatenate([joints.reshape(-1, 3), obj_v[:, ::7].reshape(-1, 3), verts[:, ::50].reshape(-1, 3)])
    cams = video_cameras(plan, pts, W, H, make_rng(seed, "world-camera", category, plan.video))

    body_colors = body_vertex_colors(body, plan)
    obj_colors = object_vertex_colors(template, plan, seed, settings["object_colours"] == "per_video")
    bg = background(plan, H, W)
    faces_b, faces_o = body.faces.numpy(), template.faces
    r = make_rng(seed, "detect", category, plan.video)
    det_s = settings["detector"]
    protocol = ClickProtocol.from_settings(settings.get("clicks"))  # what the simulated annotator clicks
    frames, gt, det = [], _columns(), _columns()
    for i in range(T):
        cam_R, cam_T, K = cams[i]
        to_cam = lambda X: X @ cam_R.T + cam_T  # noqa: E731, B023
        vb, vo = to_cam(verts[i]), to_cam(obj_v[i])
        frag = rasterize([(vb, faces_b), (vo, faces_o)], *K, W, H)
        frames.append(shade(frag, [(vb, faces_b), (vo, faces_o)], [body_colors, obj_colors], background=bg))
        kp3 = np.concatenate([joints[i], obj_kp[i]])
        kp_cam = to_cam(kp3)
        uv = kp_cam[:, :2] / kp_cam[:, 2:] * K[:2] + K[2:]
        person, obj = frag.mask(0), frag.mask(1)
        frame = {"i": i, "time": float(times[i]), "cam": cams[i], "size": (W, H)}
        frame.update(pose=poses[i], R_rel=R_rel[i], t_rel=t_rel[i])
        _append_truth(gt, plan, template, art, frame, joints[i], obj_kp[i], uv, obj)
        _append_detections(det, plan, template, frame, frag, person, obj, uv, kp_cam, obj_v_rest, r, det_s, protocol)
    return frames, _stack(gt), _stack(det)


def _video_motion(plan: VideoPlan, times, template, rest_joints, rest_floor: float, obj_v_rest):
    """The object's pose relative to the body and the body pose of each frame: ``(R_rel (T, 3, 3), t_rel (T, 3),
    body_pose (T, 21, 3))`` (the object put aside for the first ``plan.n_away`` frames)."""
    arch, T = plan.archetype, plan.n_frames
    R_rel, t_rel, poses = np.empty((T, 3, 3)), np.empty((T, 3)), np.empty((T, NUM_BODY_POSE, 3))
    standing = _standing_pose()
    # the action's time of each frame: continuous, or a random phase per frame (frames seconds apart in a video)
    action_t = times if plan.frame_phases is None else plan.frame_phases * arch.motion.period_s
    for i, t in enumerate(action_t):
        if i < plan.n_away:
            R_rel[i], t_rel[i] = _object_away_pose(obj_v_rest * plan.scale, arch.rotation, plan.away_side, rest_floor)
            poses[i] = standing + plan.pose_jitter
        else:
            R_rel[i], t_rel[i] = arch.object_pose_at(
                t, plan.phase, template, plan.scale, plan.rot_jitter, plan.transl_jitter
            )
            poses[i] = arch.body_pose_at(
                t,
                plan.phase,
                rest_joints,
                R_rel[i],
                t_rel[i],
                plan.scale,
                template,
                plan.pose_jitter,
                plan.grip_offsets,
            )
    return R_rel, t_rel, poses


def _append_truth(gt: dict, plan: VideoPlan, template, art: dict, frame: dict, joints, obj_kp, uv, obj_mask) -> None:
    """One frame's row of the truth table (``frame``: its index ``i``, ``time``, camera ``cam = (R, T, K)``, image
    ``size = (W, H)``, body ``pose`` and object ``R_rel, t_rel``)."""
    i, (cam_R, cam_T, K), (W, H) = frame["i"], frame["cam"], frame["size"]
    arch, interacting = plan.archetype, frame["i"] >= plan.n_away
    gt["video"].append(plan.video)
    gt["frame_id"].append(i)
    gt["timestamp"].append(frame["time"])
    gt["split"].append(plan.split)
    gt["archetype"].append(arch.name)
    gt["contact"].append(bool(arch.contact and interacting))
    gt["interacting"].append(bool(interacting))
    for k, v in (
        ("betas", plan.betas),
        ("body_pose", frame["pose"]),
        ("cam_R", cam_R),
        ("cam_T", cam_T),
        ("K", K),
        ("obj_R", frame["R_rel"]),
        ("obj_t", frame["t_rel"]),
        ("joints_3d", joints),
        ("obj_kps_3d", obj_kp),
        ("kps_2d", uv),
    ):
        gt[k].append(np.asarray(v, dtype=np.float64))
    gt["obj_scale"].append(plan.scale)
    gt["obj_articulation"].append(np.array([art.get(a, 0.0) for a in sorted(template.articulation)] or [0.0]))
    gt["width"].append(W)
    gt["height"].append(H)
    gt["visible_object_px"].append(int(obj_mask.sum()))


def _append_detections(
    det: dict,
    plan: VideoPlan,
    template,
    frame: dict,
    frag,
    person,
    obj,
    uv,
    kp_cam,
    obj_v_rest,
    r,
    det_s: dict,
    protocol: ClickProtocol,
) -> None:
    """One frame's row of the detections table: the simulated detectors' masks, boxes, keypoints, body and object
    estimates and part clicks (drawn from ``r`` in this order), and the object's correspondence map."""
    i, (cam_R, cam_T, K) = frame["i"], frame["cam"]
    pm = detectors.noisy_mask(person, r, det_s["mask_boundary_px"])
    om = detectors.noisy_mask(obj, r, det_s["mask_boundary_px"])
    kp, conf = detectors.simulate_keypoints(uv[:NUM_JOINTS], kp_cam[:NUM_JOINTS, 2], frag.depth, r, det_s)
    kp, conf = detectors.invert_keypoints(kp, conf, r, det_s.get("keypoint_inversion", 0.0))
    est = detectors.simulate_body_estimate(plan.betas, frame["pose"], cam_R, cam_T, uv[0], K, r, det_s)
    oR, ot = detectors.simulate_object_estimate(cam_R @ frame["R_rel"], cam_R @ frame["t_rel"] + cam_T, K, r, det_s)
    det["video"].append(plan.video)
    det["frame_id"].append(i)
    det["person_box"].append(detectors.box_from_mask(pm, r, det_s["box_jitter"]))
    det["object_box"].append(detectors.box_from_mask(om, r, det_s["box_jitter"]))
    det["person_mask"].append(pack_mask(pm))
    det["object_mask"].append(pack_mask(om))
    det["keypoints"].append(kp)
    det["keypoint_conf"].append(conf)
    for k in ("betas", "body_pose", "cam_R", "cam_T", "focal", "princpt"):
        det[f"est_{k}"].append(est[k])
    det["est_obj_R"].append(oR)
    det["est_obj_t"].append(ot)
    obj_v_cam = plan.scale * obj_v_rest @ (cam_R @ frame["R_rel"]).T + (cam_R @ frame["t_rel"] + cam_T)
    det["object_clicks"].append(
        simulate_clicks(protocol, frag, 1, template, obj_v_cam, plan.scale, K, r, noise_px=det_s["click_px"])
    )
    # every frame's: the fit reads the test frames' and, for the validation fits (hoi.fit.validation), the held-out
    # train videos'; drawn from no stream, so the other columns do not depend on it
    coords = interpolate(frag, 1, obj_v_rest)
    det["correspondence"].append(encode_correspondence(obj, coords))


def _columns():
    from collections import defaultdict

    return defaultdict(list)


def _stack(cols: dict) -> dict:
    return {k: (np.stack(v) if isinstance(v[0], np.ndarray) else v) for k, v in cols.items()}


def write_video(path: str | Path, frames: list[np.ndarray], fps: float) -> None:
    """Write RGB frames as an MPEG-4 (mp4v) ``.mp4`` with OpenCV, atomically."""
    H, W = frames[0].shape[:2]
    with atomic_path(path) as tmp:
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (W, H))
        if not writer.isOpened():
            raise RuntimeError(f"{path}: OpenCV cannot open an mp4v video writer")
        for f in frames:
            writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
        writer.release()


def render_category(
    category: str,
    settings: dict,
    seed: int,
    body: BodyModel,
    out_videos: str | Path,
    out_truth: Mapping[str, str | Path],
    out_detections: Mapping[str, str | Path],
    out_manifest: str | Path,
) -> dict:
    """Render every video of a category and write what the input contract asks of a dataset (:mod:`hoi.tables`):
    the videos, per split one detections table and one truth table of the split's videos (``out_truth``,
    ``out_detections``: ``{"train": path, "test": path}``, so that no file of a test video feeds a job that
    learns), and the category's manifest pointing at them. Returns summary figures."""
    t0 = time.perf_counter()
    template = load_template(category)
    archetypes = load_archetypes(category)
    split = world_videos(settings, seed, category)  # the ordinary videos, then the probe's (world.unseen_archetype)
    probe, held = probe_videos(settings, category), unseen_archetype(archetypes, settings, seed, category)
    if held is not None:
        log.info(
            "%s: archetype %r held out of every train video; %d probe test videos (%s..%s) show it",
            category,
            held.name,
            len(probe),
            probe[0],
            probe[-1],
        )
    Path(out_videos).mkdir(parents=True, exist_ok=True)
    gts, dets = [], []
    drawn_from, assigned = video_archetypes(split, archetypes, settings, seed, category)
    bar = Progress(len(split), f"world {category}", unit="video")
    for video, sp in split.items():
        plan = plan_video(category, video, sp, settings, seed, body, drawn_from, assigned.get(video))
        frames, gt, det = simulate_video(plan, settings, body, template, seed, category)
        write_video(Path(out_videos) / f"{video}.mp4", frames, settings["fps"])
        gts.append(gt)
        dets.append(det)
        log.debug(
            "%s: %s (%s, %s, %d frames, %d away)", category, video, sp, plan.archetype.name, plan.n_frames, plan.n_away
        )
        bar.update(1)
    bar.close()
    gt_all, det_all = concat_columns(gts), concat_columns(dets)
    meta = {
        "category": category,
        "seed": seed,
        "fps": settings["fps"],
        "keypoint_names": list(template.keypoint_names),
        "body": body.kind,
    }
    archetype_names = {"archetypes": [a.name for a in archetypes]}  # the archetype condition's vocabulary
    # the test truth names the archetype no train video shows: the metrics flag its frames unseen_interaction
    unseen = {"train": {}, "test": {"unseen_archetypes": [held.name] if held is not None else []}}
    for sp in ("train", "test"):
        rows = np.flatnonzero(np.asarray(gt_all["split"]) == sp)
        write_table(
            out_truth[sp],
            take_rows(gt_all, rows),
            truth_table.SCHEMA,
            truth_table.VERSION,
            {**meta, **archetype_names, **unseen[sp]},
        )
        write_table(out_detections[sp], take_rows(det_all, rows), det_table.SCHEMA, det_table.VERSION, meta)
    write_manifest(
        out_manifest,
        [
            VideoEntry(category, v, str(Path(out_videos) / f"{v}.mp4"), sp, out_detections[sp], out_truth[sp])
            for v, sp in split.items()
        ],
    )
    n_frames = len(gt_all["frame_id"])
    summary = {
        "videos": len(split),
        "frames": n_frames,
        "seconds": time.perf_counter() - t0,
        "interacting_fraction": float(np.mean(gt_all["interacting"])),
        "test_videos": sum(s == "test" for s in split.values()),
        **({"probe_videos": len(probe)} if probe else {}),  # of the test videos; the held-out archetype: the log
    }
    summary["frames_per_second"] = n_frames / summary["seconds"]
    return summary
