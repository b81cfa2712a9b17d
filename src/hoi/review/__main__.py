"""Move a loop round or a human-evaluation round between ``hoi`` and a Label Studio server (URL and token from
``LABEL_STUDIO_URL`` and ``LABEL_STUDIO_API_KEY``, never from the config):

    python -m hoi.review push results/loop/cello/r1/labelstudio --title "cello r1"
    python -m hoi.review pull 7 --out exports/cello/r1.json
    python -m hoi.review push results/human_eval/cello/round --title "cello eval"
    python -m hoi.review pull 8 --out exports/human_eval/cello.json

``push`` creates a project with the round's label config, connects a local-files storage of the round's
``images/`` (the server must serve files from a folder above it: ``LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT``),
imports the tasks (with their predictions, if any) and prints the project's id. A loop round's project uses
"Uncertainty sampling" (the least confident frames first); a round with a ``project.json`` (a human-evaluation
round, :mod:`hoi.review.pairwise`) takes its settings from it: its voters per task (``maximum_annotations``) and
the tasks in random order. ``pull`` writes the project's JSON export, the file the workflow's next job reads.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hoi.io.atomic import atomic_path
from hoi.review.labelstudio import client_from_env


def push_round(client, round_dir: Path, title: str) -> tuple[int, list[int]]:
    """Create a project from a round folder (its ``tasks.xml``, and the project's settings in ``project.json``
    where there is one), connect its ``images/`` as a local-files storage, import its ``tasks.json``. Returns the
    project id and the task ids."""
    tasks_file, config_file = round_dir / "tasks.json", round_dir / "tasks.xml"
    for f in (tasks_file, config_file):
        if not f.is_file():
            raise FileNotFoundError(
                f"{f}: missing (the workflow's loop_labelstudio_round or human_eval_round rule writes it)"
            )
    tasks = json.loads(tasks_file.read_text())
    version = tasks[0]["predictions"][0]["model_version"] if tasks and tasks[0].get("predictions") else None
    settings_file = round_dir / "project.json"
    try:
        settings = json.loads(settings_file.read_text()) if settings_file.is_file() else {}
    except json.JSONDecodeError as e:
        raise ValueError(f"{settings_file}: not JSON ({e})") from None
    project = client.create_project(title, config_file.read_text(), model_version=version, **settings)
    client.add_local_storage(project, str((round_dir / "images").resolve()))
    return project, client.import_tasks(project, tasks)


def pull_export(client, project: int, out: Path) -> int:
    """Write a project's JSON export to ``out`` (atomically). Returns its number of tasks."""
    export = client.export(project)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        Path(tmp).write_text(json.dumps(export, indent=1))
    return len(export)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hoi.review", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    push = sub.add_parser("push", help="create a project from a round folder and import its tasks")
    push.add_argument("round", type=Path, help="a round's folder (tasks.json, tasks.xml, images/, project.json)")
    push.add_argument("--title", required=True)
    pull = sub.add_parser("pull", help="write a project's JSON export")
    pull.add_argument("project", type=int)
    pull.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    client = client_from_env()
    if args.command == "push":
        project, ids = push_round(client, args.round, args.title)
        print(f"project {project}: {len(ids)} tasks imported")
    else:
        print(f"{args.out}: {pull_export(client, args.project, args.out)} tasks")
    return 0


if __name__ == "__main__":
    sys.exit(main())
