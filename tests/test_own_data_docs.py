"""docs/data.md's worked example, run as written: its layout made up with tiny inputs, its manifest as printed, its
converter commands (python -m hoi.data.coco, python -m hoi.data.hmr) run in that folder, and its snakemake command
planned (a dry run from the checkout, the manifest's path made absolute and the results put beside it)."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from test_body import _write_tiny_smpl  # the tiny SMPL model file helper (tests/ is on sys.path)

from hoi.io import read_table
from hoi.objects import load_template
from hoi.tables import detections as det_table
from hoi.tables import read_manifest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs/data.md"


def _example() -> dict:
    """The worked example's code blocks: the layout, the manifest, and the commands (python -m ..., snakemake ...)."""
    text = DOC.read_text().split("## A worked example", 1)[1]
    blocks = [b.strip("\n") for b in re.findall(r"```\n(.*?)```", text, re.S)]
    layout = next(b for b in blocks if b.startswith("my_data/"))
    manifest = next(b for b in blocks if b.startswith("category,video,path,split"))
    commands = [line for b in blocks for line in b.splitlines() if line.startswith(("python -m ", "snakemake "))]
    return {"layout": layout, "manifest": manifest, "commands": commands}


def _make_up(root: Path, layout: str, manifest: str) -> None:
    """The files the layout lists, tiny: 3-frame clips, COCO exports of a person and a racket with its clicks, an
    HMR tool's estimates (SMPL rotation matrices, translation, focal length, image size), the tool's model file."""
    files = [line.strip().split()[0] for line in layout.splitlines()[1:]]
    m = root / "my_data"
    (m / "manifest.csv").parent.mkdir(parents=True)
    (m / "manifest.csv").write_text(manifest + "\n")
    W, H, n = 1920, 1080, 3
    parts = list(load_template("tennis_racket").part_names)
    for f in files:
        path = m / f
        path.parent.mkdir(parents=True, exist_ok=True)
        if f.startswith("clips/"):
            w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 3, (W, H))
            for i in range(n):
                w.write(np.full((H, W, 3), 60 + 40 * i, np.uint8))
            w.release()
        elif f.startswith("coco/"):
            kp = np.column_stack([np.linspace(800, 1100, 17), np.linspace(200, 1000, 17), np.full(17, 2)])
            anns = []
            for i in range(n):
                anns.append(
                    {"image_id": i, "category_id": 1, "bbox": [780, 180, 340, 840], "keypoints": kp.ravel().tolist()}
                )
                clicks = [[1100 + 5 * j, 400 + 9 * j, parts[j % len(parts)]] for j in range(6)]
                anns.append({"image_id": i, "category_id": 2, "bbox": [1080, 380, 120, 200], "object_points": clicks})
            doc = {
                "images": [{"id": i, "frame_id": i, "width": W, "height": H} for i in range(n)],
                "categories": [{"id": 1, "name": "person"}, {"id": 2, "name": "tennis racket"}],
                "annotations": anns,
            }
            path.write_text(json.dumps(doc))
        elif f.startswith("hmr/"):
            facing = np.diag([1.0, -1.0, -1.0])  # the body upright, facing the camera (OpenCV axes)
            np.savez(
                path,
                frame_id=np.arange(n),
                global_orient=np.tile(facing, (n, 1, 1, 1)),
                body_pose=np.tile(np.eye(3), (n, 23, 1, 1)),
                betas=np.zeros((n, 10)),
                transl=np.tile([0.0, 0.2, 8.0], (n, 1)),
                focal=np.array(5000 / 256 * W),
                img_size=np.array([W, H]),
            )
    _write_tiny_smpl(root / "SMPL_NEUTRAL.pkl")  # what --model-file names (the licensed file, here a tiny one)


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    root = tmp_path_factory.mktemp("docs_example")
    ex = _example()
    _make_up(root, ex["layout"], ex["manifest"])
    return root, ex


def test_the_worked_examples_converters_run_as_written(example):
    root, ex = example
    converters = [c for c in ex["commands"] if c.startswith("python -m ")]
    assert [c.split()[2] for c in converters] == ["hoi.data.coco"] * 2 + ["hoi.data.hmr"] * 2
    for command in converters:
        args = shlex.split(command)
        run = subprocess.run([sys.executable, *args[1:]], cwd=root, capture_output=True, text=True)
        assert run.returncode == 0, f"{command}\n{run.stderr}"
    m = read_manifest(root / "my_data/manifest.csv", ["tennis_racket"])
    assert m.cameras("tennis_racket") == {
        "cameras": {"serve_01": {"fx": 1400.0, "fy": 1400.0, "cx": 960.0, "cy": 540.0}}
    }
    for video in ("serve_01", "serve_02"):
        det, meta = read_table(m.entry("tennis_racket", video).detections, det_table.SCHEMA, det_table.VERSION)
        assert det["video"] == [video] * 3 and set(det_table.BODY_ESTIMATE) <= set(det)
        assert det["est_betas"].shape == (3, 6)  # the default run's Anny body: its mean shape, refit later
        np.testing.assert_allclose(det["est_cam_R"], np.tile(np.diag([1.0, -1, -1]), (3, 1, 1)))
        assert meta["body_estimates"] == {video: f"hmr:{video}.npz"}


@pytest.mark.slow
def test_the_worked_examples_snakemake_command_plans_the_run(example):
    root, ex = example
    (command,) = [c for c in ex["commands"] if c.startswith("snakemake ")]
    manifest = root / "my_data/manifest.csv"
    args = shlex.split(command.replace("my_data/manifest.csv", str(manifest)))
    at = args.index("--config") + 1
    args[at:at] = [f"results={root / 'results'}"]  # the results beside the example, not in the checkout
    args[0] = str(Path(sys.executable).with_name("snakemake"))  # the environment's (as tests/dag.py runs it)
    run = subprocess.run([*args, "-n"], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    jobs = dict(re.findall(r"^(\w+)\s+(\d+)$", run.stdout, re.M))
    assert jobs.get("extract_frames") == "2" and jobs.get("annotate") == "1" and "fit" in jobs, run.stdout[-2000:]
