"""The human evaluation (hoi.review.pairwise, hoi.viz.views, hoi.synth.voter, hoi.metrics.human_eval): the kappas
against a hand-computed example, a published one and naive re-implementations, the bootstrap over videos against a
loop over resamples, the views' cameras against the geometry worked by hand, a round's blinding and key, the
simulated voter against the frames.csv comparison frame by frame, the export's errors, and the DAG (the round, the
tally, the summary's section; the round reads no truth; people's exports). The real-server round is
tests/labelstudio/test_pairwise.py (make test-labelstudio)."""

import itertools
import json
import math
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hoi.metrics.human_eval import (
    CHOICES,
    agreement,
    bootstrap_samples,
    bootstrap_shares,
    cohen_kappa,
    fleiss_kappa,
    tally,
    tally_markdown,
    vote_counts,
)
from hoi.review.pairwise import DRAW, KEY_VERSION, LEFT, RIGHT, VOTE, EvalPlan, pairwise_label_config, read_votes
from hoi.review.tasks import choice_item
from hoi.synth.voter import simulated_export, vote
from hoi.viz.views import VIEWS, shared_cameras

METHODS = ["ours", "phosa"]


# ---------------------------------------------------------------------------------------------------------------
# Agreement


def naive_cohen(a, b):
    """Cohen's kappa from its confusion matrix, written out with loops."""
    cats = list(CHOICES)
    n = len(a)
    table = [[0] * len(cats) for _ in cats]
    for x, y in zip(a, b):
        table[cats.index(x)][cats.index(y)] += 1
    p_o = sum(table[i][i] for i in range(len(cats))) / n
    p_e = sum((sum(table[i]) / n) * (sum(table[r][i] for r in range(len(cats))) / n) for i in range(len(cats)))
    return (p_o - p_e) / (1 - p_e)


def naive_fleiss(ratings):
    """Fleiss' kappa from each task's list of votes: the share of agreeing ordered pairs of votes per task, the
    pooled shares of the categories, with loops."""
    cats = sorted({r for task in ratings for r in task})
    agree = []
    for task in ratings:
        pairs = [(x, y) for i, x in enumerate(task) for j, y in enumerate(task) if i != j]
        agree.append(sum(x == y for x, y in pairs) / len(pairs))
    total = sum(len(t) for t in ratings)
    p_e = sum((sum(t.count(c) for t in ratings) / total) ** 2 for c in cats)
    return (sum(agree) / len(agree) - p_e) / (1 - p_e)


def test_cohen_kappa_by_hand():
    # 6 tasks; agree on tasks 1, 3, 4, 6: p_o = 4/6. Voter 1: A 3, B 2, draw 1; voter 2: A 1, B 3, draw 2:
    # p_e = (3 * 1 + 2 * 3 + 1 * 2) / 36 = 11/36; kappa = (24/36 - 11/36) / (25/36) = 13/25
    a = ["A", "A", "B", "draw", "A", "B"]
    b = ["A", "B", "B", "draw", "draw", "B"]
    assert cohen_kappa(a, b) == pytest.approx(13 / 25, abs=1e-12)
    assert cohen_kappa(a, a) == 1.0
    assert math.isnan(cohen_kappa(["A"] * 4, ["A"] * 4))  # chance agreement 1
    with pytest.raises(ValueError, match="none of"):
        cohen_kappa(["A", "left"], ["A", "B"])


def test_cohen_kappa_matches_the_naive_confusion_matrix():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(5, 40))
        a = list(rng.choice(CHOICES, n, p=[0.5, 0.2, 0.3]))
        b = [x if rng.random() < 0.6 else str(rng.choice(CHOICES)) for x in a]
        assert cohen_kappa(a, b) == pytest.approx(naive_cohen(a, b), abs=1e-12)


def test_fleiss_kappa_of_the_published_example():
    # Fleiss (1971) as worked on Wikipedia's "Fleiss' kappa": 10 subjects, 14 raters, 5 categories:
    # P = 0.378, P_e = 0.213, kappa = 0.210
    counts = np.array(
        [
            [0, 0, 0, 0, 14],
            [0, 2, 6, 4, 2],
            [0, 0, 3, 5, 6],
            [0, 3, 9, 2, 0],
            [2, 2, 8, 1, 1],
            [7, 7, 0, 0, 0],
            [3, 2, 6, 3, 0],
            [2, 5, 3, 2, 2],
            [6, 5, 2, 1, 0],
            [0, 2, 2, 3, 7],
        ]
    )
    assert fleiss_kappa(counts) == pytest.approx(0.210, abs=5e-4)
    ratings = [[c for c, n in enumerate(row) for _ in range(n)] for row in counts]
    assert fleiss_kappa(counts) == pytest.approx(naive_fleiss(ratings), abs=1e-12)


def test_fleiss_kappa_with_different_numbers_of_votes_matches_the_naive_pairs():
    rng = np.random.default_rng(5)
    for _ in range(20):
        ratings = []
        for _ in range(int(rng.integers(3, 15))):
            truth = str(rng.choice(CHOICES))
            k = int(rng.integers(2, 6))
            ratings.append([truth if rng.random() < 0.7 else str(rng.choice(CHOICES)) for _ in range(k)])
        counts = np.array([[t.count(c) for c in CHOICES] for t in ratings])
        if len({r for t in ratings for r in t}) < 2:
            continue
        assert fleiss_kappa(counts) == pytest.approx(naive_fleiss(ratings), abs=1e-12)
    with pytest.raises(ValueError, match="two or more votes"):
        fleiss_kappa(np.array([[2, 0, 0], [1, 0, 0]]))


def _votes(rows):
    """A votes table from ``(category, video, frame, voter, vote)`` rows (the task key: category/video/frame)."""
    return pd.DataFrame(
        [(c, v, f, f"{c}/{v}/{f}", who, x) for c, v, f, who, x in rows],
        columns=["category", "video", "frame_id", "key", "voter", "vote"],
    )


def test_agreement_says_which_kappa():
    a = ["A", "A", "B", "draw", "A", "B"]
    b = ["A", "B", "B", "draw", "draw", "B"]
    rows = [("cello", "v0", i, 7, x) for i, x in enumerate(a)] + [("cello", "v0", i, 9, x) for i, x in enumerate(b)]
    rows.append(("cello", "v0", 99, 7, "A"))  # one vote only: left out of the kappa
    assert agreement(_votes(rows)) == ("Cohen", pytest.approx(13 / 25), 6)
    c = ["A", "B", "B", "draw", "A", "A"]
    three = rows + [("cello", "v0", i, 11, x) for i, x in enumerate(c)]
    kind, kappa, tasks = agreement(_votes(three))
    assert (kind, tasks) == ("Fleiss", 6)
    assert kappa == pytest.approx(naive_fleiss([list(t) for t in zip(a, b, c)]))
    assert agreement(_votes([("cello", "v0", 0, 7, "A")]))[0] == ""


# ---------------------------------------------------------------------------------------------------------------
# The bootstrap over videos


def _clustered_votes(rng, category="cello", n_videos=8):
    rows = []
    for v in range(n_videos):
        p = rng.dirichlet([1, 1, 1])
        for f in range(int(rng.integers(1, 6))):
            for voter in range(int(rng.integers(1, 4))):
                rows.append((category, f"v{v}", f, voter, str(rng.choice(CHOICES, p=p))))
    return _votes(rows)


def naive_interval(votes, seed_rng_draws, n):
    """The percentile interval of the shares over ``n`` resamples of the videos, with the resamples' video indices
    ``seed_rng_draws`` (n, V) and each resample's votes counted one by one."""
    vids = sorted(set(votes["video"]))
    by_video = {v: list(votes.loc[votes["video"] == v, "vote"]) for v in vids}
    samples = []
    for b in range(n):
        pooled = Counter()
        for i in seed_rng_draws[b]:
            pooled.update(by_video[vids[i]])
        total = sum(pooled.values())
        samples.append([pooled[c] / total for c in CHOICES])
    return np.percentile(np.array(samples), [2.5, 97.5], axis=0)


def test_bootstrap_resamples_videos_as_a_loop_does():
    rng = np.random.default_rng(11)
    votes = _clustered_votes(rng)
    counts = vote_counts(votes, "video")
    assert counts.sum() == len(votes) and counts.shape == (8, 3)
    n = 300
    got = bootstrap_shares([counts], np.random.default_rng(42), n)
    draws = np.random.default_rng(42).integers(0, 8, size=(n, 8))
    np.testing.assert_allclose(got, naive_interval(votes, draws, n), atol=1e-12)


def test_bootstrap_of_the_mean_resamples_each_category_on_its_own():
    rng = np.random.default_rng(12)
    a, b = _clustered_votes(rng, "cello", 6), _clustered_votes(rng, "violin", 9)
    n = 200
    got = bootstrap_shares([vote_counts(a, "video"), vote_counts(b, "video")], np.random.default_rng(1), n)
    r = np.random.default_rng(1)
    draws_a, draws_b = r.integers(0, 6, size=(n, 6)), r.integers(0, 9, size=(n, 9))
    samples = []
    for k in range(n):
        s = []
        for votes, draws in ((a, draws_a), (b, draws_b)):
            vids = sorted(set(votes["video"]))
            pooled = Counter(x for i in draws[k] for x in votes.loc[votes["video"] == vids[i], "vote"])
            s.append([pooled[c] / sum(pooled.values()) for c in CHOICES])
        samples.append(np.mean(s, axis=0))
    np.testing.assert_allclose(got, np.percentile(samples, [2.5, 97.5], axis=0), atol=1e-12)


def test_bootstrap_over_videos_is_wider_than_over_frames_when_a_video_votes_as_one():
    # 10 videos x 20 frames, every frame of a video voted alike (half the videos A, half B): 10 independent
    # draws, not 200; the share of A's interval is about +-1.96 sqrt(0.25 / 10) = +-0.31
    counts = np.array([[20, 0, 0]] * 5 + [[0, 20, 0]] * 5)
    lo, hi = bootstrap_shares([counts], np.random.default_rng(0))[:, 0]
    assert 0.45 < hi - lo < 0.75
    frames = np.array([[1, 0, 0]] * 100 + [[0, 1, 0]] * 100)  # the same votes as 200 one-frame videos
    lo_f, hi_f = bootstrap_shares([frames], np.random.default_rng(0))[:, 0]
    assert 0.1 < hi_f - lo_f < 0.18
    assert np.isnan(bootstrap_shares([np.array([[3, 1, 0]])], np.random.default_rng(0))).all()  # one video
    samples = bootstrap_samples(counts, np.random.default_rng(0), 50)
    np.testing.assert_allclose(samples.sum(1), 1.0)


def test_tally_by_hand():
    # cello: 2 videos; v0: frames 0-1, two voters; v1: frame 0, one voter. violin: one video, one frame, 2 voters
    rows = [
        ("cello", "v0", 0, 1, "A"),
        ("cello", "v0", 0, 2, "A"),
        ("cello", "v0", 1, 1, "B"),
        ("cello", "v0", 1, 2, "draw"),
        ("cello", "v1", 0, 1, "A"),
        ("violin", "w0", 0, 1, "draw"),
        ("violin", "w0", 0, 3, "draw"),
    ]
    table = tally(_votes(rows), METHODS, seed=0).set_index("category")
    cello, violin, mean = table.loc["cello"], table.loc["violin"], table.loc["mean"]
    assert (cello["frames"], cello["videos"], cello["voters"], cello["votes"]) == (3, 2, 2, 5)
    assert (cello["ours_pct"], cello["phosa_pct"], cello["draw_pct"]) == pytest.approx((60, 20, 20))
    assert (violin["ours_pct"], violin["draw_pct"]) == (0, 100) and np.isnan(violin["ours_lo"])  # one video
    assert mean["ours_pct"] == pytest.approx(30) and mean["draw_pct"] == pytest.approx(60)
    assert (mean["frames"], mean["videos"], mean["voters"], mean["votes"]) == (4, 3, 3, 7)
    # the cello interval: its 2 videos resampled; v0 alone (A, A, B, draw) or v1 alone (A) or both
    assert cello["ours_lo"] == pytest.approx(50) and cello["ours_hi"] == pytest.approx(100)
    # agreement on cello: tasks v0/0 (A, A) and v0/1 (B, draw), voters 1 and 2: Cohen's
    # p_o = 1/2, voter 1: A 1, B 1; voter 2: A 1, draw 1: p_e = 1/4; kappa = (1/2 - 1/4) / (3/4) = 1/3
    assert cello["kappa_kind"] == "Cohen" and cello["kappa"] == pytest.approx(1 / 3)
    assert violin["kappa_kind"] == "Cohen" and math.isnan(violin["kappa"])  # every vote a draw
    md = tally_markdown(tally(_votes(rows), METHODS, 0), METHODS, "simulated", 5.0, 2)
    assert "not evidence of what people prefer" in md and "within 5 cm" in md
    assert "| cello | 3 | 2 | 2 | 5 | 60.0 [50.0, 100.0] |" in md
    assert "not evidence" not in tally_markdown(tally(_votes(rows), METHODS, 0), METHODS, "labelstudio", None, 2)
    with pytest.raises(ValueError, match="voted twice"):
        tally(_votes(rows + [rows[0]]), METHODS, 0)


# ---------------------------------------------------------------------------------------------------------------
# The views' cameras


def _upright(x=0.0, depth=3.0, yaw_deg=0.0):
    """An upright person facing the camera at ``depth``: the body frame's y up -> the camera's -y, its +z (the
    person's front) towards the camera, turned by ``yaw``."""
    flip = np.diag([1.0, -1.0, -1.0])
    a = np.radians(yaw_deg)
    yaw = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return flip @ yaw, np.array([x, 0.0, depth])


def _box(cam_R, cam_T, half=(0.3, 0.9, 0.2)):
    corners = np.array(list(itertools.product(*[(-h, h) for h in half])))
    return corners @ cam_R.T + cam_T


def _project(R, T, K, X):
    x = X @ R.T + T
    return np.array([K[0] * x[0] / x[2] + K[2], K[1] * x[1] / x[2] + K[3]]), x[2]


def test_views_are_placed_from_the_bodies_as_worked_by_hand():
    R, T = _upright()
    body = _box(R, T)
    obj = body[:2] + [0.5, 0, 0]
    (right, top, back, left) = shared_cameras([R], [body], [obj], ["right", "top", "back", "left"], 100)
    centre = np.array([0.0, 0.0, 3.0])
    for cam in (right, top, back, left):
        uv, z = _project(*cam, centre)
        np.testing.assert_allclose(uv, [50, 50], atol=1e-9)  # each looks at the bodies' centre
    position = {n: -c[0].T @ c[1] for n, c in zip(("right", "top", "back", "left"), (right, top, back, left))}
    # right: a quarter turn to the image camera's right (+x) at the centre's height; left the other side; back
    # beyond the person; top above (camera -y)
    assert position["right"][0] > 0.5 and abs(position["right"][1]) < 1e-9 and position["right"][2] == pytest.approx(3)
    assert position["left"][0] < -0.5 and position["left"][2] == pytest.approx(3)
    assert position["back"][2] > 3.5 and abs(position["back"][0]) < 1e-9
    assert position["top"][1] < -0.5 and abs(position["top"][0]) < 1e-9
    # up in the scene is up in the side views (v smaller above the centre); in the top view the image camera's
    # side is at the bottom
    assert _project(*right, centre + [0, -0.5, 0])[0][1] < 50
    assert _project(*top, centre + [0, 0, -0.5])[0][1] > 50
    # every vertex of the body and the object is in view
    for cam in (right, top, back, left):
        for X in np.concatenate([body, obj]):
            uv, z = _project(*cam, X)
            assert z > 0 and (0 <= uv).all() and (uv <= 100).all()


def test_views_are_the_same_whatever_the_methods_order_and_mean_both_bodies():
    Ra, Ta = _upright(x=-0.2, yaw_deg=10)
    Rb, Tb = _upright(x=0.4, depth=3.5, yaw_deg=-30)
    ba, bb = _box(Ra, Ta), _box(Rb, Tb)
    oa, ob = ba[:3] + 0.1, bb[:3] - 0.4
    one = shared_cameras([Ra, Rb], [ba, bb], [oa, ob], list(VIEWS), 64)
    two = shared_cameras([Rb, Ra], [bb, ba], [ob, oa], list(VIEWS), 64)
    for (R1, T1, K1), (R2, T2, K2) in zip(one, two):
        np.testing.assert_allclose(R1, R2, atol=1e-12)
        np.testing.assert_allclose(T1, T2, atol=1e-12)
        assert K1 == K2
    both = np.concatenate([ba, bb])
    centre = 0.5 * (both.min(0) + both.max(0))  # the box around both bodies
    for cam in one:
        np.testing.assert_allclose(_project(*cam, centre)[0], [32, 32], atol=1e-9)
    with pytest.raises(ValueError, match="unknown views"):
        shared_cameras([Ra], [ba], [oa], ["front"], 64)


# ---------------------------------------------------------------------------------------------------------------
# A round, its key and the simulated voter


def write_world(folder: Path, frames_per_video=(3, 3), size=64):
    """Two methods' fit tables of a small scene (an upright person, a basketball held at a method's own place, two
    videos) and its frames tables; returns ``({method: fit}, {video: frames}, {method: object offsets})``."""
    import cv2

    from hoi.io import write_table
    from hoi.tables.frames import encode_jpeg

    folder.mkdir(parents=True, exist_ok=True)
    rows = [(f"v{v}", f) for v, n in enumerate(frames_per_video) for f in range(n)]
    n = len(rows)
    R, T = _upright()
    K = np.array([80.0, 80.0, size / 2, size / 2])
    offsets = {"ours": np.array([0.35, -0.1, 0.25]), "phosa": np.array([0.35, -0.1, 1.2])}
    fits = {}
    for m, t in offsets.items():
        cols = {
            "video": [v for v, _ in rows],
            "frame_id": np.array([f for _, f in rows], np.int64),
            "betas": np.zeros((n, 6)),
            "body_pose": np.zeros((n, 21, 3)),
            "cam_R": np.tile(R, (n, 1, 1)),
            "cam_T": np.tile(T, (n, 1)),
            "K": np.tile(K, (n, 1)),
            "obj_R": np.tile(np.eye(3), (n, 1, 1)),
            "obj_t": np.tile(t, (n, 1)) + np.arange(n)[:, None] * [0.0, 0.02, 0.0],
            "obj_scale": np.ones(n),
            "obj_articulation": np.zeros((n, 1)),
        }
        fits[m] = folder / f"{m}.parquet"
        write_table(fits[m], cols, "fit", 1, {"category": "basketball", "method": m})
    frames = {}
    for v in sorted({v for v, _ in rows}):
        ids = [f for w, f in rows if w == v]
        images = [np.full((size, size, 3), 60 + 30 * i, np.uint8) for i in ids]
        for im in images:
            cv2.circle(im, (size // 2, size // 2), size // 5, (200, 180, 90), -1)
        cols = {
            "frame_id": np.array(ids, np.int64),
            "timestamp": np.array(ids, np.float64),
            "width": np.full(len(ids), size, np.int32),
            "height": np.full(len(ids), size, np.int32),
            "jpeg": [encode_jpeg(im) for im in images],
        }
        frames[v] = folder / f"{v}.frames.parquet"
        meta = {"source": "test", "source_fps": 1.0, "source_frame_count": len(ids), "sample_fps": 1.0}
        write_table(frames[v], cols, "frames", 1, meta)
    return fits, frames, offsets


SETTINGS = {"methods": METHODS, "seed": 3, "views": ["right", "top"], "size": 48, "max_frames": None, "overlap": 2}


def _jpeg_segments(data: bytes) -> list[int]:
    """The markers of a JPEG's header segments, up to the start of the scan."""
    assert data[:2] == b"\xff\xd8"
    markers, i = [], 2
    while True:
        marker = data[i + 1]
        markers.append(marker)
        if marker == 0xDA:
            return markers
        i += 2 + int.from_bytes(data[i + 2 : i + 4], "big")


def test_a_round_is_blind_and_its_key_undoes_the_order(anny_body, tmp_path):
    import cv2
    import torch

    from hoi.metrics.evaluate import object_vertices
    from hoi.metrics.human_eval_round import write_eval_round
    from hoi.objects import load_template
    from hoi.tables.fits import read_fit_table
    from hoi.tables.frames import FrameImages, decode_jpeg
    from hoi.viz.views import reconstruction_image, to_camera

    fits, frames, _ = write_world(tmp_path / "world")
    root = tmp_path / "results"
    out, key_path = root / "human_eval/basketball/round", root / "human_eval/basketball/key.json"
    counts = write_eval_round("basketball", fits, frames, anny_body, out, key_path, root, SETTINGS)
    assert counts["frames"] == 6 and 0 < counts["A_left"] < 6  # both orders drawn (seed 3)
    key = json.loads(key_path.read_text())
    assert key["methods"] == METHODS and key["seed"] == 3 and key["version"] == KEY_VERSION
    tasks = json.loads((out / "tasks.json").read_text())
    assert len(tasks) == 6 and {t["data"]["key"] for t in tasks} == {t["key"] for t in key["tasks"]}
    assert [t["data"]["key"] for t in tasks] != [t["key"] for t in key["tasks"]]  # the tasks in a random order
    # nothing a voter sees names a method or a frame
    for t in tasks:
        assert set(t) == {"data"} and set(t["data"]) == {"key", LEFT, RIGHT}
    images = sorted((out / "images").iterdir())
    assert len(images) == 12 and all(len(p.stem) == 16 and set(p.stem) <= set("0123456789abcdef") for p in images)
    assert sorted(p.name for p in out.iterdir()) == ["images", "project.json", "tasks.json", "tasks.xml"]
    shown = [p.read_bytes() for p in images] + [
        (out / f).read_bytes() for f in ("tasks.json", "tasks.xml", "project.json")
    ]
    for text in ("ours", "phosa", "v0", "v1"):
        assert not [data[:40] for data in shown if text.encode() in data]
    for p in images:  # JFIF, tables, frame, scan: no EXIF, no comment
        assert set(_jpeg_segments(p.read_bytes())) <= {0xE0, 0xDB, 0xC0, 0xC4, 0xDA}
    assert json.loads((out / "project.json").read_text())["maximum_annotations"] == 2
    assert (out / "tasks.xml").read_text() == pairwise_label_config()
    # the key: each task's image on a side is the JPEG of that side's method's reconstruction, drawn again here
    tables = {m: read_fit_table(p)[0] for m, p in fits.items()}
    template = load_template("basketball")
    reader = FrameImages({v: str(p) for v, p in frames.items()})
    with torch.no_grad():
        rest = anny_body(torch.zeros(1, 6, dtype=anny_body.dtype), torch.zeros(1, 21, 3, dtype=anny_body.dtype))
    body = rest.vertices[0].double().numpy()  # every fit's body: zero shape and pose
    for t in key["tasks"]:
        video, fid = np.array(tables["ours"]["video"]), tables["ours"]["frame_id"]
        i = int(np.flatnonzero((video == t["video"]) & (fid == t["frame_id"]))[0])
        place = {m: (tables[m]["cam_R"][i], tables[m]["cam_T"][i]) for m in METHODS}
        obj = {m: object_vertices(template, tables[m]["obj_R"][i], tables[m]["obj_t"][i], 1.0, [0.0]) for m in METHODS}
        scene = {m: (to_camera(body, *place[m]), to_camera(obj[m], *place[m])) for m in METHODS}
        cams = shared_cameras([place[m][0] for m in METHODS], *zip(*scene.values()), ["right", "top"], 48)
        image = reader.image(t["video"], t["frame_id"])
        faces = anny_body.faces.numpy()
        jpeg = {}
        for m in METHODS:
            drawn = reconstruction_image(
                image, scene[m][0], faces, scene[m][1], template.faces, tables[m]["K"][i], cams, 48
            )
            ok, data = cv2.imencode(".jpg", cv2.cvtColor(drawn, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92])
            jpeg[m] = decode_jpeg(data.tobytes())
        assert not np.array_equal(jpeg["ours"], jpeg["phosa"])
        for side in (LEFT, RIGHT):
            got = decode_jpeg((out / "images" / t["images"][side]).read_bytes())
            assert [np.array_equal(got, jpeg[m]) for m in METHODS] == [m == t[side] for m in METHODS]
    # the same seed gives the same round; another seed another order and other names
    again = root / "again"
    write_eval_round("basketball", fits, frames, anny_body, again / "round", again / "key.json", root, SETTINGS)
    assert json.loads((again / "key.json").read_text()) == key
    other = root / "other"
    write_eval_round(
        "basketball", fits, frames, anny_body, other / "round", other / "key.json", root, {**SETTINGS, "seed": 4}
    )
    other_key = json.loads((other / "key.json").read_text())
    assert [t[LEFT] for t in other_key["tasks"]] != [t[LEFT] for t in key["tasks"]]
    assert not {t["key"] for t in other_key["tasks"]} & {t["key"] for t in key["tasks"]}
    # max_frames: that many frames, drawn with the seed
    few = root / "few"
    write_eval_round(
        "basketball", fits, frames, anny_body, few / "round", few / "key.json", root, {**SETTINGS, "max_frames": 4}
    )
    assert len(json.loads((few / "key.json").read_text())["tasks"]) == 4


def _hand_round(tmp_path, frames, a_left):
    """A round's key and tasks.json written as write_eval_round writes them (no images): ``frames`` (video, frame)
    and whether method A is on the left."""
    tasks, key_tasks = [], []
    for n, ((video, fid), left) in enumerate(zip(frames, a_left)):
        order = METHODS if left else METHODS[::-1]
        images = {LEFT: f"{n:04d}aaaaaaaaaaaa.jpg", RIGHT: f"{n:04d}bbbbbbbbbbbb.jpg"}
        k = f"t{n:012x}"
        tasks.append({"data": {"key": k, **{s: f"/data/local-files/?d=round/images/{images[s]}" for s in images}}})
        key_tasks.append({"key": k, "video": video, "frame_id": fid, LEFT: order[0], RIGHT: order[1], "images": images})
    (tmp_path / "round").mkdir(parents=True)
    (tmp_path / "round/tasks.json").write_text(json.dumps(tasks[::-1]))
    key = {"version": KEY_VERSION, "category": "cello", "methods": METHODS, "seed": 0, "views": [], "tasks": key_tasks}
    (tmp_path / "key.json").write_text(json.dumps(key))
    return tmp_path / "round", tmp_path / "key.json", tasks


def test_simulated_votes_undone_equal_the_frames_csv_comparison_frame_by_frame(tmp_path):
    rng = np.random.default_rng(8)
    frames = [(f"v{v}", f) for v in range(4) for f in range(5)]
    err = {m: rng.uniform(0, 40, len(frames)) for m in METHODS}
    err["ours"][:4] = [10.0, 20.0, 30.0, 12.5]
    err["phosa"][:4] = [15.0, 15.0, 34.999, 12.5]  # at and within the margin: draws
    for m in METHODS:
        pd.DataFrame(
            {
                "video": [v for v, _ in frames],
                "frame_id": [f for _, f in frames],
                "rotation_deg": 1.0,
                "translation_cm": err[m],
            }
        ).to_csv(tmp_path / f"{m}.frames.csv", index=False)
    a_left = rng.random(len(frames)) < 0.5
    round_dir, key_path, _ = _hand_round(tmp_path, frames, a_left)
    csv = {m: tmp_path / f"{m}.frames.csv" for m in METHODS}
    counts = simulated_export(round_dir, key_path, csv, 5.0, 3, tmp_path / "export.json")
    assert sum(counts.values()) == len(frames) and all(counts.values())  # lefts, rights and draws
    votes = read_votes(tmp_path / "export.json", key_path)
    assert len(votes) == 3 * len(frames) and set(votes["voter"]) == {f"simulated voter {j}" for j in (1, 2, 3)}
    # the comparison of the two frames.csv, frame by frame
    a, b = (pd.read_csv(csv[m]).set_index(["video", "frame_id"])["translation_cm"] for m in METHODS)
    expected = {f: ("draw" if abs(a[f] - b[f]) <= 5.0 else "A" if a[f] < b[f] else "B") for f in a.index}
    assert list(expected.values())[:4] == ["draw"] * 4
    for _, row in votes.iterrows():
        assert row["vote"] == expected[(row["video"], row["frame_id"])]
    assert vote(1.0, 7.0, 5.0) == LEFT and vote(7.0, 1.0, 5.0) == RIGHT and vote(1.0, 6.0, 5.0) == DRAW
    pd.read_csv(csv["ours"]).iloc[1:].to_csv(tmp_path / "short.csv", index=False)
    with pytest.raises(ValueError, match="short.csv: no row for video 'v0' frame 0"):
        simulated_export(round_dir, key_path, {**csv, "ours": tmp_path / "short.csv"}, 5.0, 1, tmp_path / "x.json")


def _annotation(ident, voter, side, *, cancelled=False, at="2026-01-02T10:00:00Z"):
    result = [] if side is None else [choice_item(side, VOTE, LEFT)]
    return {"id": ident, "completed_by": voter, "result": result, "was_cancelled": cancelled, "updated_at": at}


def test_read_votes_undoes_the_shuffle_and_refuses_bad_exports(tmp_path):
    frames = [("v0", 0), ("v0", 1), ("v1", 0)]
    round_dir, key_path, tasks = _hand_round(tmp_path, frames, [True, False, False])
    late = "2026-01-03T10:00:00Z"
    export = [
        {"id": 1, "data": tasks[0]["data"], "annotations": [_annotation(1, 5, LEFT), _annotation(2, 6, RIGHT)]},
        # voter 5 changed their mind (the later annotation counts); voter 6 skipped
        {
            "id": 2,
            "data": tasks[1]["data"],
            "annotations": [
                _annotation(4, 5, LEFT, at=late),
                _annotation(3, 5, RIGHT),
                _annotation(5, 6, None, cancelled=True),
            ],
        },
        {"id": 3, "data": tasks[2]["data"], "annotations": [_annotation(6, 5, DRAW)]},
    ]
    votes = read_votes(export, key_path)
    got = {(r["video"], r["frame_id"], r["voter"]): (r["side"], r["vote"]) for _, r in votes.iterrows()}
    # frame v0/0: ours left; v0/1 and v1/0: phosa left
    assert got == {
        ("v0", 0, 5): (LEFT, "A"),
        ("v0", 0, 6): (RIGHT, "B"),
        ("v0", 1, 5): (LEFT, "B"),
        ("v1", 0, 5): (DRAW, "draw"),
    }
    bad = json.loads(json.dumps(export))
    bad[2]["annotations"] = []
    with pytest.raises(ValueError, match="not finished: 1 of its 3 tasks"):
        read_votes(bad, key_path)
    bad = json.loads(json.dumps(export))
    bad[0]["data"]["key"] = "tffffffffffff"
    with pytest.raises(ValueError, match="not a task of the round"):
        read_votes(bad, key_path)
    bad = json.loads(json.dumps(export))
    bad[0]["data"][LEFT], bad[0]["data"][RIGHT] = bad[0]["data"][RIGHT], bad[0]["data"][LEFT]
    with pytest.raises(ValueError, match="is not the key's"):
        read_votes(bad, key_path)
    bad = json.loads(json.dumps(export))
    bad[0]["annotations"][0]["result"] = [choice_item("ours", VOTE, LEFT)]
    with pytest.raises(ValueError, match="'ours' is none of"):
        read_votes(bad, key_path)
    bad = json.loads(json.dumps(export))
    del bad[0]["annotations"][0]["completed_by"]
    with pytest.raises(ValueError, match="no completed_by"):
        read_votes(bad, key_path)
    (tmp_path / "broken.json").write_text("[{")
    with pytest.raises(ValueError, match="broken.json: not a Label Studio JSON export"):
        read_votes(tmp_path / "broken.json", key_path)
    with pytest.raises(ValueError, match="nokey.json: not a readable human-evaluation key"):
        read_votes(export, tmp_path / "nokey.json")


def test_the_plan_checks_the_config(tmp_path):
    config = {
        "seed": 7,
        "categories": ["cello", "violin"],
        "fit": {"methods": {"ours": {}, "phosa": {}, "isolation": {}}},
        "human_eval": {
            "enabled": False,
            "methods": ["ours", "phosa"],
            "categories": [],
            "seed": None,
            "max_frames": None,
            "overlap": 3,
            "views": ["right", "top"],
            "size": 256,
            "voter": "labelstudio",
            "draw_margin_cm": 5.0,
            "exports": None,
        },
    }
    plan = EvalPlan.of_config(config)
    assert plan.categories == ("cello", "violin") and plan.settings["seed"] == 7 and plan.methods == ("ours", "phosa")
    assert plan.tally_settings()["margin_cm"] is None  # people have no draw margin
    with pytest.raises(ValueError, match="needs human_eval.exports"):
        plan.export_path("cello")
    with pytest.raises(ValueError, match="no video frames"):
        plan.round_frames("cello", [])
    with pytest.raises(ValueError, match="no truth"):
        plan.metric_frames("cello", has_truth=False)
    assert plan.metric_frames("cello", True) == ["metrics/ours/cello.frames.csv", "metrics/phosa/cello.frames.csv"]
    with pytest.raises(ValueError, match="needs human_eval.exports"):
        plan.exports("res")
    people = EvalPlan.of_config({**config, "human_eval": {**config["human_eval"], "exports": str(tmp_path)}})
    assert people.exports("res") == {}  # people: only the exports that are there
    (tmp_path / "violin.json").write_text("[]")
    assert people.exports("res") == {"export_violin": str(tmp_path / "violin.json")}
    simulated = EvalPlan.of_config({**config, "human_eval": {**config["human_eval"], "voter": "simulated"}})
    assert simulated.exports("res") == {f"export_{c}": f"res/human_eval/{c}/export.json" for c in ("cello", "violin")}
    for change, message in (
        ({"methods": ["ours", "nope"]}, r"\['nope'\] are not in fit.methods"),
        ({"categories": ["barbell"]}, r"\['barbell'\] are not categories of the run"),
    ):
        with pytest.raises(ValueError, match=message):
            EvalPlan.of_config({**config, "human_eval": {**config["human_eval"], **change}})


# ---------------------------------------------------------------------------------------------------------------
# The DAG


def _rule_inputs(dry_run: str, rule: str) -> list[str]:
    """The input files of every job of ``rule`` in a dry run's job list."""
    inputs, current = [], None
    for line in dry_run.splitlines():
        s = line.strip()
        if s.startswith("rule ") or s.startswith("localrule "):
            current = s.split()[1].rstrip(":")
        elif current == rule and s.startswith("input:"):
            inputs += [p.strip() for p in s[len("input:") :].split(",")]
    return inputs


def test_dag_human_eval_round_tally_summary_and_people(tiny_run, tmp_path):
    from dag import planned_jobs, snakemake, write_config

    ref, _ = tiny_run
    tmp = tmp_path / "checkout"
    shutil.copytree(ref, tmp, symlinks=True)  # the finished tiny run with its Snakemake metadata
    cfg = write_config(tmp / "he.yaml", "results", **{"human_eval.enabled": True})
    res = tmp / "results"
    dry = snakemake("-n", "human_eval", config_file=cfg, cwd=tmp)
    inputs = _rule_inputs(dry.stdout + dry.stderr, "human_eval_round")
    assert len(inputs) >= 6, dry.stdout[-2000:]  # two categories: two fits and the frames each
    assert not [p for p in inputs if "truth" in p or "metrics" in p or "world/" in p]  # cameras from the fits
    assert all("/fit/" in p or "/frames/" in p for p in inputs)
    snakemake("human_eval", config_file=cfg, cwd=tmp)
    for c in ("basketball", "skateboard"):
        assert (res / f"human_eval/{c}/round/tasks.json").is_file() and (res / f"human_eval/{c}/key.json").is_file()
        assert len(list((res / f"human_eval/{c}/round/images").glob("*.jpg"))) >= 2
    md = (res / "metrics/human_eval.md").read_text()
    summary = (res / "metrics/summary.md").read_text()
    assert "## Human evaluation: ours vs phosa" in summary and md.strip() in summary
    assert "Simulated voter, not people" in md and "not evidence of what people prefer" in md
    # the simulated votes, the shuffle undone, are the frames.csv comparison frame by frame (draw margin 5 cm)
    votes = pd.read_csv(res / "metrics/human_eval.votes.csv", dtype={"video": str})
    assert len(votes) == 2 * votes["key"].nunique()  # two voters (test config overlap 2)
    for c in ("basketball", "skateboard"):
        a, b = (pd.read_csv(res / f"metrics/{m}/{c}.frames.csv", dtype={"video": str}) for m in METHODS)
        ab = a.merge(b, on=["video", "frame_id"], suffixes=("_a", "_b"))
        diff = ab["translation_cm_a"] - ab["translation_cm_b"]
        ab["expected"] = np.where(diff.abs() <= 5.0, "draw", np.where(diff < 0, "A", "B"))
        got = votes[votes["category"] == c].merge(ab, on=["video", "frame_id"])
        assert len(got) == len(votes[votes["category"] == c]) == 2 * len(ab)
        assert (got["vote"] == got["expected"]).all()
    table = pd.read_csv(res / "metrics/human_eval.csv")
    assert list(table["category"]) == ["basketball", "skateboard", "mean"] and set(table["voter"]) == {"simulated"}

    # people: the tally waits for the exports and names where they go; an export there is tallied
    exports = tmp_path / "exports"
    people = write_config(
        tmp / "people.yaml",
        "results",
        **{"human_eval.enabled": True, "human_eval.voter": "labelstudio", "human_eval.exports": str(exports)},
    )
    plan = planned_jobs(snakemake("-n", "human_eval", config_file=people, cwd=tmp))
    assert "human_eval_round" not in plan and plan["human_eval_tally"] == 1  # the rounds are kept
    proc = snakemake("human_eval", config_file=people, cwd=tmp, check=False)
    log = (res / "logs/human_eval/tally.log").read_text()
    assert proc.returncode != 0 and "waits for people" in log and str(exports / "basketball.json") in log
    exports.mkdir()
    for c in ("basketball", "skateboard"):
        shutil.copy(res / f"human_eval/{c}/export.json", exports / f"{c}.json")
    snakemake("human_eval", config_file=people, cwd=tmp)
    md = (res / "metrics/human_eval.md").read_text()
    assert "Votes of people in Label Studio" in md and "not evidence" not in md
    assert md.strip() in (res / "metrics/summary.md").read_text()
