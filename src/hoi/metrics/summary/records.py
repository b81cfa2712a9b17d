"""The per-(method, category) metric records that every summary table reads: their format and their checks.

A record (``metrics/{method}/{category}.json``)::

    {"method": "ours", "category": "bicycle", "frames": 24,
     "settings": {"lambda_prior": 0.1, "lambda_contact": 1.0, "interaction": "wildhoi",
                  "virtual_cameras": 8, "flow_supervision": "2d-knn"},
     "metrics": {six keys of hoi.metrics.METRIC_KEYS}, "init_metrics": {the same six}}

``interaction`` is ``"wildhoi"`` (the paper's prior/contact losses), ``"phosa"`` (PHOSA's interaction losses
instead) or ``"oracle"`` (the true layout as a fixed target: the prior diagnosis only, in no paper table);
``flow_supervision`` is ``"3d"``, ``"2d-gt"`` or ``"2d-knn"``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from hoi.settings.fit import INTERACTIONS, SETTING_KEYS
from hoi.settings.flow import SUPERVISIONS

from ..evaluate import METRIC_KEYS

_TOP_KEYS = ("method", "category", "frames", "settings", "metrics", "init_metrics")
#: the category of each method's mean row (reserved: no record may use it)
MEAN = "mean"


def validate_record(record, source: str | os.PathLike | None = None) -> dict:
    """Check one metric record (see the module docstring); returns it.

    Raises:
        ValueError: a missing key or a wrong type, naming ``source`` (a file name) when given.
    """
    where = f"{source}: " if source is not None else ""
    if not isinstance(record, dict):
        raise ValueError(f"{where}a metric record must be a JSON object, got {type(record).__name__}")
    missing = [k for k in _TOP_KEYS if k not in record]
    if missing:
        raise ValueError(f"{where}metric record is missing keys {missing}")
    for k in ("method", "category"):
        if not isinstance(record[k], str) or not record[k]:
            raise ValueError(f"{where}{k!r} must be a non-empty string, got {record[k]!r}")
    if record["category"] == MEAN:
        raise ValueError(f"{where}category {MEAN!r} is reserved for the per-method means")
    if not _is_int(record["frames"]) or record["frames"] < 0:
        raise ValueError(f"{where}'frames' must be a non-negative integer, got {record['frames']!r}")
    settings = record["settings"]
    if not isinstance(settings, dict):
        raise ValueError(f"{where}'settings' must be an object")
    missing = [k for k in SETTING_KEYS if k not in settings]
    if missing:
        raise ValueError(f"{where}'settings' is missing keys {missing}")
    for k in ("lambda_prior", "lambda_contact"):
        if not _is_number(settings[k]):
            raise ValueError(f"{where}settings.{k} must be a finite number, got {settings[k]!r}")
    if settings["interaction"] not in INTERACTIONS:
        raise ValueError(f"{where}settings.interaction must be one of {INTERACTIONS}, got {settings['interaction']!r}")
    if not _is_int(settings["virtual_cameras"]) or settings["virtual_cameras"] < 1:
        raise ValueError(
            f"{where}settings.virtual_cameras must be a positive integer, got {settings['virtual_cameras']!r}"
        )
    if settings["flow_supervision"] not in SUPERVISIONS:  # hoi.settings.flow's
        raise ValueError(
            f"{where}settings.flow_supervision must be one of {SUPERVISIONS}, got {settings['flow_supervision']!r}"
        )
    for group in ("metrics", "init_metrics"):
        m = record[group]
        if not isinstance(m, dict):
            raise ValueError(f"{where}{group!r} must be an object")
        missing = [k for k in METRIC_KEYS if k not in m]
        if missing:
            raise ValueError(f"{where}{group!r} is missing keys {missing}")
        bad = [k for k in METRIC_KEYS if not _is_number(m[k])]
        if bad:
            raise ValueError(f"{where}{group}: {bad} must be finite numbers")
    return record


def read_metric_records(paths: Iterable[str | os.PathLike]) -> list[dict]:
    """Read and validate metric JSON files.

    Args:
        paths: the ``metrics/{method}/{category}.json`` files.

    Returns:
        The records, in the order of ``paths``.

    Raises:
        FileNotFoundError: a missing file (named).
        ValueError: a file that is not valid JSON or misses keys (named).
    """
    records = []
    for p in paths:
        path = Path(p)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such metrics file")
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: not valid JSON ({e})") from None
        records.append(validate_record(record, source=path))
    return records


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _checked(records: Sequence[dict], by_train_videos: bool = False) -> list[dict]:
    """Validated records, one per (method, category) (and, with ``by_train_videos``, per train-video count)."""
    records = [
        validate_record(
            r, source=f"record {i} ({r.get('method')}/{r.get('category')})" if isinstance(r, dict) else f"record {i}"
        )
        for i, r in enumerate(records)
    ]
    seen: dict[tuple, int] = {}
    settings: dict[str, dict] = {}
    for i, r in enumerate(records):
        if by_train_videos and "train_videos" not in r["settings"]:
            raise ValueError(f"record {i} ({r['method']}/{r['category']}): settings.train_videos is missing")
        key = (r["method"], r["category"]) + ((r["settings"]["train_videos"],) if by_train_videos else ())
        if key in seen:
            raise ValueError(
                f"records {seen[key]} and {i}: two records for method {key[0]!r}, category {key[1]!r}"
                + (f", {key[2]} train videos" if by_train_videos else "")
            )
        seen[key] = i
        s = {k: r["settings"][k] for k in SETTING_KEYS}
        if settings.setdefault(r["method"], s) != s:
            raise ValueError(
                f"method {r['method']!r} has different settings across categories: "
                f"{settings[r['method']]} vs {s} ({r['category']})"
            )
    return records
