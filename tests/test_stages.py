"""The category-level stages called as the DAG calls them: KNN grouping and flow training on annotation tables
written here (a known 3D layout seen from many cameras), and their clear failures."""

import numpy as np
import pytest
import torch

from hoi.geometry import points_to_25d
from hoi.io import write_table
from hoi.knn.stage import category_knn
from hoi.tables.annotations import SCHEMA, VERSION
from hoi.tables.knn import read_knn

KNN = {
    "k": 4,
    "mode": "plain",
    "n_iters": 10,
    "delta": 0.001,
    "similarity_threshold": 0.0,
    "alpha": 0.5,
    "max_distance": None,
    "flip": True,
    "permutations": True,
    "shrink_k": True,
}


def _annotations(tmp_path, n_videos=4, frames=5, seed=0):
    """Tables of basketball videos: two interaction layouts, each video one camera around the body."""
    rng = np.random.default_rng(seed)
    layouts = [rng.normal(0, 0.4, (23, 3)) for _ in range(2)]
    paths = []
    for v in range(n_videos):
        az = 2 * np.pi * v / n_videos
        eye = np.array([3 * np.sin(az), 0.3, 3 * np.cos(az)])
        X = layouts[v % 2][None] + rng.normal(0, 0.005, (frames, 23, 3))
        items = points_to_25d(torch.as_tensor(X), torch.as_tensor(eye).expand(frames, 3)).numpy()
        n = frames
        cols = {
            "video": [f"v{v}"] * n,
            "frame_id": np.arange(n),
            "kept": np.ones(n, bool),
            "x25d": items,
            "person_box": np.tile([10.0, 10, 50, 90], (n, 1)),
            "object_box": np.tile([30.0, 40, 45, 55], (n, 1)),
        }
        p = tmp_path / f"v{v}.parquet"
        write_table(p, cols, SCHEMA, VERSION, {"video": f"v{v}"})
        paths.append(p)
    return paths


def test_knn_stage_groups_the_same_layout_across_cameras(tmp_path):
    paths = _annotations(tmp_path)
    summary, cols = category_knn("basketball", paths, tmp_path / "knn.parquet", dict(KNN))
    table, meta = read_knn(tmp_path / "knn.parquet")
    assert len(table["item"]) == 2 * 20 and meta["k"] == 4  # every frame and its flip
    nb = table["neighbours"]
    orig = np.array([k == "orig" for k in table["kind"]])
    video = np.array(table["video"])
    # an original item's neighbours are the same layout (videos of equal parity), never its own flip
    for i in np.flatnonzero(orig):
        for j in nb[i][nb[i] >= 0]:
            assert table["source_item"][j] != table["source_item"][i]
    same_parity = [
        int(video[i][1]) % 2 == int(video[j][1]) % 2
        for i in np.flatnonzero(orig)
        for j in nb[i]
        if j >= 0 and table["kind"][j] == "orig"
    ]
    assert np.mean(same_parity) > 0.9


def test_knn_stage_errors_are_clear(tmp_path):
    empty = tmp_path / "empty.parquet"
    write_table(
        empty,
        {"video": ["v0"], "frame_id": np.arange(1), "kept": np.zeros(1, bool), "x25d": np.zeros((1, 24, 3))},
        SCHEMA,
        VERSION,
    )
    with pytest.raises(ValueError, match="no kept train frames"):
        category_knn("basketball", [empty], tmp_path / "k.parquet", dict(KNN))
    with pytest.raises(ValueError, match="needs the train videos' truth tables"):
        category_knn("basketball", _annotations(tmp_path), tmp_path / "k.parquet", {**KNN, "mode": "gt"})


def test_flow_stage_fails_clearly_without_knn_or_with_too_few_items(tmp_path):
    from hoi.prior.stage import category_flow

    settings = {
        "supervision": "2d-knn",
        "condition": "none",
        "coupling": "affine",
        "depth": 2,
        "width": 16,
        "image_size": 32,
        "batch_size": 4,
        "neighbours_per_anchor": 2,
        "epochs": 1,
        "max_steps": 4,
        "lr": 1e-3,
        "log_every": 2,
        "checkpoint_every": 2,
    }
    paths = _annotations(tmp_path, n_videos=2, frames=1)
    with pytest.raises(FileNotFoundError, match="run the knn stage first"):
        category_flow(
            "basketball", tmp_path / "missing.parquet", paths, {}, tmp_path / "f.pt", tmp_path / "c.png", settings
        )
    category_knn("basketball", paths, tmp_path / "knn.parquet", {**KNN, "k": 1})
    with pytest.raises(ValueError, match="too few to train a flow"):
        category_flow(
            "basketball",
            tmp_path / "knn.parquet",
            paths,
            {},
            tmp_path / "f.pt",
            tmp_path / "c.png",
            {**settings, "batch_size": 8, "validation_videos": 0},
        )


@pytest.mark.slow
def test_flow_stage_trains_and_validation_nll_falls(tmp_path):
    from hoi.flow import load_flow
    from hoi.prior.stage import category_flow

    settings = {
        "supervision": "2d-knn",
        "condition": "none",
        "coupling": "affine",
        "depth": 2,
        "width": 32,
        "image_size": 32,
        "batch_size": 8,
        "neighbours_per_anchor": 2,
        "epochs": 50,
        "max_steps": 120,
        "lr": 3e-3,
        "log_every": 20,
        "checkpoint_every": 60,
        "noise": 0.05,
    }
    paths = _annotations(tmp_path, n_videos=12, frames=4)  # held-out videos see the layouts from new cameras
    category_knn("basketball", paths, tmp_path / "knn.parquet", dict(KNN))
    s = category_flow(
        "basketball",
        tmp_path / "knn.parquet",
        paths,
        {},
        tmp_path / "f.pt",
        tmp_path / "c.png",
        {**settings, "validation_videos": 2},
        checkpoint_path=tmp_path / "ck.pt",
        cameras_path=tmp_path / "cam.png",
    )
    assert s["val_nll_last"] < s["val_nll_first"]
    assert (tmp_path / "c.png").stat().st_size > 0 and (tmp_path / "cam.png").stat().st_size > 0
    model = load_flow(tmp_path / "f.pt")
    assert model.config.dim == 3 * (22 + 1 + 1)
