"""``make test-labelstudio``: a human-evaluation round against a real Label Studio server (conftest.py). The round is
written as the workflow writes it (hoi.review.pairwise, two methods' fits of a small scene, rendered), pushed as
``python -m hoi.review push`` does, and voted through the API by two voters, two users who signed up on the
server's page as people do, each served the tasks by the server's labelling stream; the export is pulled and
tallied. Each vote must land on the method it was meant for, whatever the shuffle did, and the kappa must be the
one worked by hand. Skipped unless ``HOI_LABEL_STUDIO`` names the executable."""

import os
import re
import sys
from pathlib import Path

import pytest
import requests

from hoi.metrics.human_eval_round import write_eval_round
from hoi.review.labelstudio import LabelStudioClient
from hoi.review.pairwise import LEFT, RIGHT, VOTE, read_key, read_votes
from hoi.review.tasks import choice_item

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from test_human_eval import METHODS, SETTINGS, write_world  # noqa: E402 - the scene of the round's own test

pytestmark = [
    pytest.mark.skipif(
        not os.environ.get("HOI_LABEL_STUDIO"),
        reason="a real Label Studio server test: make test-labelstudio (HOI_LABEL_STUDIO)",
    ),
    pytest.mark.slow,
]

#: what each voter means, per frame in the key's order (v0/0, v0/1, v0/2, v1/0, v1/1, v1/2): method A (ours) better,
#: B (phosa) better, or a draw. They agree on frames 1, 3, 4, 6: p_o = 4/6; voter 1 gives A 3, B 2, draw 1 and
#: voter 2 A 1, B 3, draw 2: p_e = (3 * 1 + 2 * 3 + 1 * 2) / 36 = 11/36; Cohen's kappa = (24/36 - 11/36) / (25/36)
#: = 13/25. Shares of the 12 votes: A 4 (33.3%), B 5 (41.7%), draw 3 (25%).
MEANT = {
    "voter-one@example.com": ["A", "A", "B", "draw", "A", "B"],
    "voter-two@example.com": ["A", "B", "B", "draw", "draw", "B"],
}


def _sign_up(url: str, email: str, password: str) -> str:
    """Sign up on the server's page as a person does (the form and its CSRF token), then read the new user's API
    token as the Account page does (``GET /api/current-user/token`` in the logged-in session)."""
    s = requests.Session()
    page = s.get(f"{url}/user/signup/", timeout=30)
    csrf = re.search(r'name="csrfmiddlewaretoken" value="([^"]+)"', page.text)
    assert page.status_code == 200 and csrf, page.text[:500]
    form = {"csrfmiddlewaretoken": csrf.group(1), "email": email, "password": password}
    r = s.post(f"{url}/user/signup/", data=form, headers={"Referer": f"{url}/user/signup/"}, allow_redirects=False)
    assert r.status_code == 302, r.text[:500]
    r = s.get(f"{url}/api/current-user/token", timeout=30)
    assert r.status_code == 200, r.text[:300]
    return r.json()["token"]


def test_a_pairwise_round_voted_by_two_people(label_studio, anny_body, tmp_path):
    from hoi.metrics.human_eval import write_tally
    from hoi.review.__main__ import pull_export, push_round

    server = label_studio
    fits, frames, _ = write_world(tmp_path / "world")
    round_dir, key_path = server.files_root / "eval/basketball/round", server.files_root / "eval/basketball/key.json"
    write_eval_round("basketball", fits, frames, anny_body, round_dir, key_path, server.files_root, SETTINGS)
    key = read_key(key_path)
    frames_order = [(t["video"], t["frame_id"]) for t in key["tasks"]]
    assert frames_order == [("v0", 0), ("v0", 1), ("v0", 2), ("v1", 0), ("v1", 1), ("v1", 2)]
    a_left = [t[LEFT] == METHODS[0] for t in key["tasks"]]
    assert any(a_left) and not all(a_left)  # both orders: the test sees the shuffle undone both ways

    admin = LabelStudioClient(server.url, server.token)
    project, ids = push_round(admin, round_dir, "hoi pairwise test")
    settings = admin.project(project)
    assert settings["maximum_annotations"] == 2 and settings["sampling"] == "Uniform sampling"
    assert settings["parsed_label_config"][VOTE]["labels"] == [LEFT, RIGHT, "draw"]
    assert len(ids) == 6

    voters = {email: LabelStudioClient(server.url, _sign_up(server.url, email, "vote-pass-123")) for email in MEANT}
    user_ids = {}
    by_key = {t["key"]: (n, t) for n, t in enumerate(key["tasks"])}
    for email, client in voters.items():
        user_ids[email] = client._request("GET", "/api/current-user/whoami")[1]["id"]
        served = []
        while (task := client.next_task(project)) is not None:  # the labelling stream, in the server's order
            k = task["data"]["key"]
            served.append(k)
            assert len(served) <= 6, served
            if len(served) == 1:  # the images are served to a voter; the key, beside them, is not
                image = requests.get(server.url + task["data"][LEFT], headers=client._session.headers, timeout=30)
                n, entry = by_key[k]
                assert image.status_code == 200
                assert image.content == (round_dir / "images" / entry["images"][LEFT]).read_bytes()
                hidden = requests.get(
                    f"{server.url}/data/local-files/?d=eval/basketball/key.json",
                    headers=client._session.headers,
                    timeout=30,
                )
                assert hidden.status_code in (403, 404) and b"methods" not in hidden.content
            n, entry = by_key[k]
            meant = MEANT[email][n]
            side = "draw" if meant == "draw" else (LEFT if entry[LEFT] == METHODS["AB".index(meant)] else RIGHT)
            client.annotate(task["id"], [choice_item(side, VOTE, LEFT)], lead_time=3.0)
        assert sorted(served) == sorted(by_key), "each voter is served every task once"
    assert len(set(user_ids.values())) == 2

    out = tmp_path / "export.json"
    assert pull_export(admin, project, out) == 6
    votes = read_votes(out, key_path)
    assert len(votes) == 12
    names = {v: k for k, v in user_ids.items()}
    sides = set()
    for _, row in votes.iterrows():
        n, _ = by_key[row["key"]]
        assert row["vote"] == MEANT[names[row["voter"]]][n], row.to_dict()  # the method it was meant for
        sides.add(row["side"])
    assert sides == {LEFT, RIGHT, "draw"}
    md, csv, raw = tmp_path / "he.md", tmp_path / "he.csv", tmp_path / "votes.csv"
    table = write_tally(votes, METHODS, "labelstudio", 0, None, 2, md, csv, raw).set_index("category")
    row = table.loc["basketball"]
    assert row["kappa_kind"] == "Cohen" and row["kappa"] == pytest.approx(13 / 25, abs=1e-12)
    assert (row["ours_pct"], row["phosa_pct"], row["draw_pct"]) == pytest.approx((100 * 4 / 12, 100 * 5 / 12, 25))
    assert (row["frames"], row["videos"], row["voters"], row["votes"]) == (6, 2, 2, 12)
    assert "0.52 (Cohen, 6 tasks)" in md.read_text() and "people in Label Studio" in md.read_text()
