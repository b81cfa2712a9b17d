"""A small REST client of a Label Studio server (1.23), for the human review rounds of :mod:`hoi.review.tasks`.

Label Studio runs in an environment of its own (``.venv-ls``, from ``labelstudio.lock``: its pins clash with the
project's); hoi talks to it over HTTP with ``requests`` only, authenticated with a legacy API token (header
``Authorization: Token <token>``; a server started with ``--enable-legacy-api-token --user-token <token>``, or the
token on the user's Account & Settings page).

A review round, as the test (``tests/labelstudio``) runs it::

    client = client_from_env()                      # LABEL_STUDIO_URL, LABEL_STUDIO_API_KEY
    pid = client.create_project("cello r1", label_config(parts), model_version="pose-r1")
    client.add_local_storage(pid, "/data/frames")   # serve /data/local-files/?d=frames/... to the annotators
    client.import_round(pid, items, parts)          # one task per frame, the model's clicks as its prediction
    ...                                             # people annotate (least confident first), or annotate()
    answers = read_export(client.export(pid), parts)

``requests`` is imported when a client is made, so :mod:`hoi.review.tasks` and this module import without it.
Every HTTP error raises :class:`LabelStudioError` with the method, the URL path, the status and the server's
message (never the token).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from hoi.review.tasks import ReviewItem, round_tasks

__all__ = ["LabelStudioClient", "LabelStudioError", "client_from_env"]

#: the project sampling modes of Label Studio (``Project.sampling``)
SAMPLINGS = ("Sequential sampling", "Uniform sampling", "Uncertainty sampling")


class LabelStudioError(RuntimeError):
    """A Label Studio request failed (or the client is not configured).

    Attributes:
        method: the HTTP method (``None`` when no request was made).
        path: the URL path of the request, without the server's address or query.
        status: the HTTP status (``None`` when no answer came: connection refused, timeout).
        detail: the server's message (its ``detail`` and ``validation_errors``), or the connection error.
    """

    def __init__(self, detail: str, *, method: str | None = None, path: str | None = None, status: int | None = None):
        self.method, self.path, self.status, self.detail = method, path, status, detail
        where = f"Label Studio {method} {path}" if method else "Label Studio"
        super().__init__(f"{where}: {'HTTP ' + str(status) + ': ' if status is not None else ''}{detail}")


class LabelStudioClient:
    """A Label Studio server's REST API.

    Args:
        url: the server's address, e.g. ``http://127.0.0.1:8080`` (a trailing ``/`` is dropped).
        token: a legacy API token (sent as ``Authorization: Token <token>``).
        timeout: seconds to wait for each answer.
    """

    def __init__(self, url: str, token: str, timeout: float = 30):
        import requests

        if not url:
            raise LabelStudioError("no server URL given")
        if not token:
            raise LabelStudioError("no API token given")
        self.url = url.rstrip("/")
        self.timeout = float(timeout)
        self._token = token
        self._requests = requests
        self._session = requests.Session()
        self._session.headers.update({"Authorization": f"Token {token}", "Accept": "application/json"})

    def __repr__(self):
        return f"LabelStudioClient({self.url!r})"  # never the token

    # -----------------------------------------------------------------------------------------------------------
    # HTTP

    def _request(self, method: str, path: str, *, params=None, json=None, ok=(200, 201, 204)):
        """``(status, parsed JSON or None)`` of ``method path``; LabelStudioError for other statuses."""
        try:
            r = self._session.request(method, self.url + path, params=params, json=json, timeout=self.timeout)
        except self._requests.RequestException as e:
            raise LabelStudioError(self._clean(f"{type(e).__name__}: {e}"), method=method, path=path) from None
        if r.status_code not in ok:
            raise LabelStudioError(self._message(r), method=method, path=path, status=r.status_code)
        if r.status_code == 204 or not r.content:
            return r.status_code, None
        try:
            return r.status_code, r.json()
        except ValueError:
            raise LabelStudioError(
                self._clean(f"the answer is not JSON: {r.text[:300]!r}"), method=method, path=path, status=r.status_code
            ) from None

    def _message(self, r) -> str:
        try:
            body = r.json()
        except ValueError:
            body = None
        if isinstance(body, Mapping):
            parts = [str(body.get("detail") or "").strip()]
            if body.get("validation_errors"):
                parts.append(f"validation errors: {body['validation_errors']}")
            text = "; ".join(p for p in parts if p) or str(body)[:1000]
        else:
            text = (r.text or r.reason or "").strip()[:1000] or "(no message)"
        return self._clean(text)

    def _clean(self, text: str) -> str:
        return text.replace(self._token, "<token>") if self._token else text

    # -----------------------------------------------------------------------------------------------------------
    # The server and its projects

    def health(self) -> bool:
        """Whether the server answers ``GET /health`` with ``{"status": "UP"}`` (no token needed; never raises)."""
        try:
            r = self._session.get(self.url + "/health", timeout=min(self.timeout, 10.0))
            return r.status_code == 200 and r.json().get("status") == "UP"
        except (self._requests.RequestException, ValueError, AttributeError):
            return False

    def create_project(
        self,
        title: str,
        label_config: str,
        sampling: str = "Uncertainty sampling",
        model_version: str | None = None,
        maximum_annotations: int = 1,
        **fields: Any,
    ) -> int:
        """Create a project; returns its id.

        Args:
            title: 3 to 50 characters.
            label_config: the labelling config XML (:func:`hoi.review.tasks.label_config`).
            sampling: one of :data:`SAMPLINGS`; with "Uncertainty sampling" the next task is the one whose
                prediction of the project's ``model_version`` has the lowest ``score``.
            model_version: the predictions that count (and are shown); ``None``: the first imported predictions'.
            maximum_annotations: annotations a task needs to be done (1: one reviewer a frame).
            **fields: further project fields (e.g. ``description``, ``show_skip_button``).
        """
        if sampling not in SAMPLINGS:
            raise LabelStudioError(f"sampling must be one of {SAMPLINGS}, got {sampling!r}")
        body = {"title": title, "label_config": label_config, "sampling": sampling}
        body["maximum_annotations"] = int(maximum_annotations)
        if model_version is not None:
            body["model_version"] = model_version
        body.update(fields)
        return int(self._request("POST", "/api/projects/", json=body)[1]["id"])

    def project(self, project_id: int) -> dict:
        """The project's fields (``GET /api/projects/{id}/``)."""
        return self._request("GET", f"/api/projects/{int(project_id)}/")[1]

    def update_project(self, project_id: int, **fields: Any) -> dict:
        """Change project fields (``PATCH``), e.g. ``model_version`` for the next round's predictions."""
        return self._request("PATCH", f"/api/projects/{int(project_id)}/", json=fields)[1]

    def add_local_storage(self, project_id: int, path: str | os.PathLike, title: str = "frames") -> int:
        """Connect a folder of this server's machine (a Local Files storage) so that the tasks' images at
        ``/data/local-files/?d=<path relative to LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT>`` are served for the
        project. ``path``: absolute, a sub-folder of the document root (the server refuses the root itself).
        Returns the storage's id."""
        body = {"project": int(project_id), "path": os.fspath(path), "title": title, "use_blob_urls": True}
        return int(self._request("POST", "/api/storages/localfiles/", json=body)[1]["id"])

    # -----------------------------------------------------------------------------------------------------------
    # Tasks and predictions

    def import_tasks(self, project_id: int, tasks: Sequence[Mapping]) -> list[int]:
        """Import tasks (``{"data": ..., "predictions": [...]}``, predictions inline) into a project.

        Returns:
            The new tasks' ids, in the order of ``tasks``.
        """
        tasks = list(tasks)
        if not tasks:
            return []
        path = f"/api/projects/{int(project_id)}/import"
        _, body = self._request("POST", path, params={"return_task_ids": "true"}, json=tasks)
        ids = [int(i) for i in body.get("task_ids") or ()]
        if len(ids) != len(tasks):
            raise LabelStudioError(f"imported {len(tasks)} tasks, the server returned {len(ids)} ids", path=path)
        return ids

    def import_round(self, project_id: int, items: Iterable[ReviewItem], part_names: Sequence[str]) -> list[int]:
        """Import a review round (:func:`hoi.review.tasks.round_tasks`); returns the task ids in item order."""
        return self.import_tasks(project_id, round_tasks(items, part_names))

    def add_prediction(self, task_id: int, result: Sequence[Mapping], score: float, model_version: str) -> int:
        """Add a prediction to an existing task (e.g. a later model's); returns its id."""
        body = {"task": int(task_id), "result": list(result), "score": float(score), "model_version": model_version}
        return int(self._request("POST", "/api/predictions/", json=body)[1]["id"])

    def task(self, task_id: int) -> dict:
        """One task with its annotations and predictions (``GET /api/tasks/{id}/``)."""
        return self._request("GET", f"/api/tasks/{int(task_id)}/")[1]

    def tasks(self, project_id: int, page_size: int = 100) -> list[dict]:
        """Every task of a project, with its annotations and predictions (``GET /api/tasks/``, page by page)."""
        out: list[dict] = []
        page = 1
        while True:
            params = {"project": int(project_id), "page": page, "page_size": int(page_size), "fields": "all"}
            _, body = self._request("GET", "/api/tasks/", params=params)
            batch = body.get("tasks") or []
            out += batch
            if not batch or len(out) >= int(body.get("total", 0)):
                return out
            page += 1

    def next_task(self, project_id: int) -> dict | None:
        """The task the server hands this user next (``GET /api/projects/{id}/next/``: with "Uncertainty
        sampling", the lowest-scoring prediction of the project's model version first; the task is locked for this
        user for a while); ``None`` when no task is left."""
        path = f"/api/projects/{int(project_id)}/next/"
        try:
            return self._request("GET", path)[1]
        except LabelStudioError as e:
            if e.status == 404 and "no tasks" in e.detail.lower():
                return None
            raise

    # -----------------------------------------------------------------------------------------------------------
    # Annotations and exports

    def annotate(
        self,
        task_id: int,
        result: Sequence[Mapping],
        *,
        lead_time: float | None = None,
        was_cancelled: bool = False,
        parent_prediction: int | None = None,
    ) -> int:
        """Submit an annotation of a task as this user; returns its id.

        Args:
            task_id: the task.
            result: the result items (:func:`hoi.review.tasks.keypoint_item`, :func:`~hoi.review.tasks.choice_item`;
                accepting a prediction: its ``result`` plus the verdict).
            lead_time: seconds the annotator spent.
            was_cancelled: a skip (the task is done for this user, with no answer).
            parent_prediction: the id of the prediction the annotation started from.
        """
        body: dict[str, Any] = {"result": list(result), "was_cancelled": bool(was_cancelled)}
        if lead_time is not None:
            body["lead_time"] = float(lead_time)
        if parent_prediction is not None:
            body["parent_prediction"] = int(parent_prediction)
        return int(self._request("POST", f"/api/tasks/{int(task_id)}/annotations/", json=body)[1]["id"])

    def export(self, project_id: int, all_tasks: bool = False) -> list[dict]:
        """The project's JSON export (``GET /api/projects/{id}/export?exportType=JSON``): a list of tasks
        ``{id, data, annotations: [{id, result, was_cancelled, completed_by, created_at, updated_at, ...}],
        predictions: [ids], ...}``, for :func:`hoi.review.tasks.read_export`. ``all_tasks``: also the tasks without
        annotations (the server's default leaves them out)."""
        params = {"exportType": "JSON", "download_all_tasks": "true" if all_tasks else "false"}
        params["download_resources"] = "false"
        path = f"/api/projects/{int(project_id)}/export"
        body = self._request("GET", path, params=params)[1]
        if not isinstance(body, list):
            raise LabelStudioError(f"the JSON export is not a list: {str(body)[:300]}", method="GET", path=path)
        return body


def client_from_env(timeout: float = 30) -> LabelStudioClient:
    """A client of the server at ``$LABEL_STUDIO_URL`` with the token ``$LABEL_STUDIO_API_KEY``; LabelStudioError
    naming the variable that is missing or empty."""
    values = {}
    for name in ("LABEL_STUDIO_URL", "LABEL_STUDIO_API_KEY"):
        values[name] = os.environ.get(name, "").strip()
        if not values[name]:
            raise LabelStudioError(
                f"{name} is not set: export LABEL_STUDIO_URL (e.g. http://127.0.0.1:8080) and LABEL_STUDIO_API_KEY "
                "(the legacy API token of your Label Studio user)"
            )
    return LabelStudioClient(values["LABEL_STUDIO_URL"], values["LABEL_STUDIO_API_KEY"], timeout=timeout)
