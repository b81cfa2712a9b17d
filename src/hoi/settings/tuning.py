"""One tuning budget per method (``fit.tuning``), torch-free: which weights a method's grid may vary, the grids'
checks, and a method's choice merged into its settings.

With ``fit.tuning.enabled`` every method of ``fit.tuning.grids`` is fitted on the default flow's held-out train
videos (the validation fits, :mod:`hoi.fit.validation`: never a test video) once per setting of its grid; a
setting is a few of the method's interaction weights (the regularisation weights stay shared by every method).
:mod:`hoi.fit.tuning` chooses the setting with the lowest mean over categories and writes ``tuning/{method}.json``
(the choice), which the method's test fits and their metrics read as an input (:func:`tuned_settings`). A method
whose interaction has no weight of its own (isolation: neither prior nor contact) has no grid.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

#: the weights a grid may set, per interaction: the paper's prior and contact, PHOSA's coarse, fine and depth terms
TUNABLE: dict[str, tuple[str, ...]] = {
    "wildhoi": ("lambda_prior", "lambda_contact"),
    "phosa": ("lambda_coarse", "lambda_fine", "lambda_depth"),
}

__all__ = ["TUNABLE", "check_budget", "check_grid", "read_choice", "tuned_settings"]


def check_grid(method: str, settings: Mapping[str, Any], grid: Sequence[Mapping[str, float]]) -> None:
    """ValueError unless every setting of ``grid`` (``[{weight: value}]``) is distinct and sets only weights that
    the method's interaction has and uses (> 0 in ``settings``, the method's merged settings), each to a finite
    value > 0: a setting changes how strongly a term pulls, never which terms the method has."""
    where = f"config: fit.tuning.grids.{method}"
    if not grid:
        raise ValueError(f"{where}: an empty grid")
    allowed = [k for k in TUNABLE.get(settings["interaction"], ()) if settings[k] > 0]
    if not allowed:
        raise ValueError(
            f"{where}: the method has no weight of its own to tune (interaction {settings['interaction']!r} with "
            f"none of {list(TUNABLE.get(settings['interaction'], ()))} above 0); give it no grid"
        )
    seen = []
    for i, setting in enumerate(grid):
        if not setting:
            raise ValueError(f"{where}[{i}]: an empty setting")
        bad = sorted(k for k in setting if k not in allowed)
        if bad:
            raise ValueError(f"{where}[{i}]: sets {bad}; the method's own weights are {allowed}")
        for k, v in setting.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"{where}[{i}].{k}: must be a finite number > 0, got {v!r}")
        full = {k: float(setting.get(k, settings[k])) for k in allowed}
        if full in seen:
            raise ValueError(f"{where}[{i}]: the same weights as setting {seen.index(full)} ({full})")
        seen.append(full)


def check_budget(grids: Mapping[str, Sequence]) -> None:
    """ValueError unless every method's grid has the same number of settings (one budget for every method)."""
    sizes = {m: len(g) for m, g in grids.items()}
    if len(set(sizes.values())) > 1:
        raise ValueError(f"config: fit.tuning.grids must give every method the same number of settings, got {sizes}")


def read_choice(path: str | os.PathLike, method: str) -> dict:
    """A choice file ``tuning/{method}.json`` (:func:`hoi.fit.tuning.choose_setting`'s record), checked to be
    ``method``'s: ValueError naming the file otherwise."""
    try:
        with open(path) as f:
            choice = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable tuning choice ({e})") from None
    chosen = choice.get("chosen") if isinstance(choice, dict) else None
    if not isinstance(chosen, dict) or not isinstance(chosen.get("overrides"), dict) or "index" not in chosen:
        raise ValueError(f"{path}: a tuning choice needs 'chosen' with 'index' and 'overrides'")
    if choice.get("method") != method:
        raise ValueError(f"{path}: the choice of method {choice.get('method')!r}, not {method!r}")
    return choice


def tuned_settings(
    settings: Mapping[str, Any], choice_path: str | os.PathLike | None, method: str
) -> tuple[dict, dict[str, str]]:
    """A job's settings with its method's chosen weights merged in, and the tags its MLflow run gets
    (``tuning_setting``: the chosen index). ``choice_path`` None (tuning off, or a method without a grid):
    the settings unchanged and no tag. Only the weights ``settings`` holds are merged (a metric record's settings
    hold the prior and contact weights, not PHOSA's)."""
    if choice_path is None:
        return dict(settings), {}
    chosen = read_choice(choice_path, method)["chosen"]
    out = {**settings, **{k: v for k, v in chosen["overrides"].items() if k in settings}}
    return out, {"tuning_setting": str(chosen["index"])}
