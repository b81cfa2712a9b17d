"""Per-video intrinsics in the manifest: read and checked (hoi.tables.manifest), and the annotation camera each
video gets in the annotation and in the loop (hoi.geometry.camera.annotation_intrinsics), against the closed form."""

import math

import numpy as np
import pytest

from hoi.geometry.camera import annotation_intrinsics
from hoi.io import write_table
from hoi.tables import concat_columns, pack_mask, read_manifest, write_manifest
from hoi.tables import loop as lt
from hoi.tables.frames import encode_jpeg

W, H = 64, 48
HEADER = "category,video,path,split,detections,truth,fx,fy,cx,cy,fov_deg"


def _manifest(tmp_path, rows: list[str]):
    path = tmp_path / "my.csv"
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    return path


ROWS = [
    "tennis_racket,own,clips/own.mp4,train,det.parquet,,500,510,30.5,22.25,",  # its own intrinsics
    "tennis_racket,wide,clips/wide.mp4,test,det.parquet,,,,,,90",  # its own field of view
    "tennis_racket,plain,clips/plain.mp4,test,det.parquet,,,,,,",  # neither: the config's
]


def _closed_form(fov_deg: float) -> np.ndarray:
    f = W / 2 / math.tan(math.radians(fov_deg) / 2)
    return np.array([f, f, W / 2, H / 2])


WANT = {"own": np.array([500, 510, 30.5, 22.25]), "wide": np.array([W / 2, W / 2, W / 2, H / 2])}
WANT["plain"] = _closed_form(55.0)


def test_the_manifest_carries_each_videos_camera_and_writes_it_back(tmp_path):
    m = read_manifest(_manifest(tmp_path, ROWS), ["tennis_racket"])
    assert m.cameras("tennis_racket") == {
        "cameras": {"own": {"fx": 500.0, "fy": 510.0, "cx": 30.5, "cy": 22.25}, "wide": {"fov_deg": 90.0}}
    }
    assert m.entry("tennis_racket", "plain").camera is None and m.cameras("cello") == {}
    write_manifest(tmp_path / "again.csv", m.entries["tennis_racket"].values())
    again = read_manifest(tmp_path / "again.csv", ["tennis_racket"])
    assert again.entries == m.entries
    # a manifest without cameras keeps its six columns (the synthetic world's, byte for byte as before)
    write_manifest(tmp_path / "plain.csv", [m.entry("tennis_racket", "plain")])
    assert (tmp_path / "plain.csv").read_text().splitlines()[0] == "category,video,path,split,detections,truth"
    assert read_manifest(tmp_path / "plain.csv", ["tennis_racket"]).cameras("tennis_racket") == {}


def test_each_video_gets_its_own_annotation_camera_in_the_annotation_and_the_loop(tmp_path):
    from hoi.annotate.pipeline import prepare_video
    from hoi.loop.stage import LoopSettings, load_split
    from hoi.objects import load_template

    m = read_manifest(_manifest(tmp_path, ROWS), ["tennis_racket"])
    settings = {"fov_deg": 55.0, "iou_threshold": 0.0, "object": {"min_clicks": 4}} | m.cameras("tennis_racket")
    for video, want in WANT.items():  # the closed form of each
        np.testing.assert_allclose(annotation_intrinsics(W, H, 55.0, m.entry("tennis_racket", video).camera), want)

    class Body:  # what the annotation's preparation needs of the body (the default estimate's shape size)
        num_betas = 6

    template = load_template("tennis_racket")
    frames_tables, inputs = {}, []
    for video in WANT:
        n = 2
        frames = {"frame_id": np.arange(n), "timestamp": np.arange(n) / 30.0, "width": [W] * n, "height": [H] * n}
        det = {
            "person_box": np.tile([10.0, 5, 30, 45], (n, 1)),
            "object_box": np.tile([25.0, 10, 40, 30], (n, 1)),
            "person_mask": [pack_mask(np.zeros((H, W), bool))] * n,
            "object_mask": [pack_mask(np.zeros((H, W), bool))] * n,
            "keypoints": np.zeros((n, 22, 2)),
            "keypoint_conf": np.zeros((n, 22)),
            "object_clicks": np.full((n, 4, 3), np.nan),
            "video": [video] * n,
            "frame_id": np.arange(n),
        }
        prep = prepare_video(video, "train", frames, det, template, Body(), settings)
        np.testing.assert_allclose(prep.K, WANT[video], err_msg=video)
        np.testing.assert_allclose(prep.cols["K"], np.tile(WANT[video], (n, 1)), err_msg=video)
        jpeg = encode_jpeg(np.zeros((H, W, 3), np.uint8))
        frames_tables[video] = tmp_path / f"{video}.frames.parquet"
        write_table(
            frames_tables[video],
            {**{k: np.asarray(v) for k, v in frames.items()}, "jpeg": [jpeg] * n},
            "frames",
            1,
            {"source_fps": 30.0, "source_frame_count": n},
        )
        inputs.append({k: det[k] for k in lt.INPUT_COLUMNS})
    cols = concat_columns(inputs)
    lt.write(tmp_path / "inputs.parquet", cols, lt.INPUTS, {"category": "tennis_racket"})
    loop = LoopSettings.from_dict({"fov_deg": 55.0} | m.cameras("tennis_racket"), seed=0)
    frames_by_video = {v: str(p) for v, p in frames_tables.items()}
    split = load_split(tmp_path / "inputs.parquet", frames_by_video, loop.fov_deg, loop.cameras)
    for (video, _), K in zip(split.keys(), split.K):
        np.testing.assert_allclose(K, WANT[video], err_msg=video)


@pytest.mark.parametrize(
    "cells, message",
    [
        ("500,500,32,,", r"my.csv:2: tennis_racket/v: intrinsics need all of fx, fy, cx, cy .*without \['cy'\]"),
        ("500,500,32,24,60", r"my.csv:2: tennis_racket/v: give intrinsics \(fx, fy, cx, cy\) or fov_deg, not both"),
        ("-500,500,32,24,", r"my.csv:2: tennis_racket/v: fx must be a finite positive number, got '-500'"),
        ("500,500,0,24,", r"my.csv:2: tennis_racket/v: cx must be a finite positive number, got '0'"),
        ("500,nan,32,24,", r"my.csv:2: tennis_racket/v: fy must be a finite positive number, got 'nan'"),
        ("500,inf,32,24,", r"fy must be a finite positive number, got 'inf'"),
        ("abc,500,32,24,", r"my.csv:2: tennis_racket/v: fx must be a number, got 'abc'"),
        (",,,,180", r"my.csv:2: tennis_racket/v: fov_deg must be between 0 and 180 degrees, got '180'"),
        (",,,,0", r"fov_deg must be a finite positive number, got '0'"),
    ],
)
def test_a_bad_camera_names_the_manifest_and_the_row(tmp_path, cells, message):
    path = _manifest(tmp_path, [ROWS[2], f"tennis_racket,v,clips/v.mp4,train,det.parquet,,{cells}"])
    path.write_text(path.read_text().replace(ROWS[2] + "\n", ""))  # the bad row on line 2
    with pytest.raises(ValueError, match=message):
        read_manifest(path, ["tennis_racket"])
    with pytest.raises(ValueError, match="annotation camera: fx, fy, cx, cy must be finite and positive"):
        annotation_intrinsics(W, H, 55.0, {"fx": 500, "fy": float("nan"), "cx": 32, "cy": 24})
    with pytest.raises(ValueError, match=r"annotation camera: expected fx, fy, cx, cy or fov_deg, got \['fx'\]"):
        annotation_intrinsics(W, H, 55.0, {"fx": 500})
