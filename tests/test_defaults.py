"""One source of defaults: the config schema's. Every other place that states a default (the embedded
``config/config.yaml``, the settings dataclasses, the stage functions' keyword arguments) must agree with it; a
default defined twice with different values fails here."""

import dataclasses
import inspect
from pathlib import Path

import pytest
import yaml

from hoi.config import deep_merge, load_schema, validate_config

ROOT = Path(__file__).resolve().parents[1]
SCHEMA_PATH = ROOT / "workflow/schemas/config.schema.yaml"
SCHEMA = load_schema(SCHEMA_PATH)
CONFIG = yaml.safe_load((ROOT / "config/config.yaml").read_text())


def _resolve(node: dict) -> dict:
    while "$ref" in node:
        ref = node["$ref"].removeprefix("#/")
        target = SCHEMA
        for part in ref.split("/"):
            target = target[part]
        node = {**target, **{k: v for k, v in node.items() if k != "$ref"}}
    return node


def leaf_defaults(node: dict, prefix: tuple = ()) -> dict[tuple, object]:
    """``{path: default}`` of every property with a non-object default under a schema node."""
    node = _resolve(node)
    out = {}
    for key, sub in (node.get("properties") or {}).items():
        sub = _resolve(sub)
        if "default" in sub and not isinstance(sub["default"], dict):
            out[prefix + (key,)] = sub["default"]
        out.update(leaf_defaults(sub, prefix + (key,)))
    return out


def _at(d, path):
    for p in path:
        if not isinstance(d, dict) or p not in d:
            raise KeyError(path)
        d = d[p]
    return d


def test_the_embedded_config_states_the_schema_defaults():
    found, disagree = 0, []
    for path, default in leaf_defaults(SCHEMA).items():
        try:
            value = _at(CONFIG, path)
        except KeyError:
            continue
        found += 1
        if value != default:
            disagree.append(f"{'.'.join(path)}: config.yaml {value!r}, schema {default!r}")
    assert found > 80, found  # the walk reached the stage settings
    assert not disagree, "\n".join(disagree)


def test_the_schema_fills_what_the_embedded_config_leaves_out():
    """A config with only the required keys gets the embedded config's stage settings."""
    minimal = {"results": "r", "seed": 0, "categories": ["cello"]}
    filled = validate_config(minimal, SCHEMA_PATH)
    for stage in ("world", "annotate", "knn", "flow", "fit"):
        # the schema may fill more than the embedded config lists (e.g. flow.camera_noise), never other values
        assert deep_merge(filled[stage]["defaults"], CONFIG[stage]["defaults"]) == filled[stage]["defaults"], stage


def _dataclass_disagreements(cls, defaults: dict) -> list[str]:
    out = []
    for f in dataclasses.fields(cls):
        if f.name not in defaults:
            continue
        mine = f.default if f.default is not dataclasses.MISSING else dataclasses.MISSING
        if mine is dataclasses.MISSING:
            continue  # no default of its own: nothing to disagree
        if mine != defaults[f.name]:
            out.append(f"{cls.__name__}.{f.name} = {mine!r}, schema {defaults[f.name]!r}")
    return out


@pytest.mark.parametrize("section", ["flow_settings", "fit_settings"])
def test_settings_dataclasses_default_to_the_schema(section):
    from hoi.fit.optimize import FitSettings
    from hoi.flow.model import FlowConfig
    from hoi.flow.train import TrainConfig

    defaults = {p[0]: v for p, v in leaf_defaults(SCHEMA["$defs"][section]).items() if len(p) == 1}
    classes = {"flow_settings": (FlowConfig, TrainConfig), "fit_settings": (FitSettings,)}[section]
    covered = {f.name for c in classes for f in dataclasses.fields(c)} & set(defaults)
    assert len(covered) >= 10, covered
    bad = [m for c in classes for m in _dataclass_disagreements(c, defaults)]
    assert not bad, "\n".join(bad)


def test_the_body_refit_defaults_to_the_schema():
    """A keyword default of a configured setting is a second home for it: it must agree. (The object pose solver is
    a general-purpose routine with defaults of its own; the annotation stage passes it every configured setting,
    tests/test_workflow.py checks that.)"""
    from hoi.annotate.body_fit import refit_body

    settings = {p[1]: v for p, v in leaf_defaults(SCHEMA["$defs"]["annotate_settings"]).items() if p[0] == "body"}
    params = inspect.signature(refit_body).parameters
    assert set(settings) <= set(params), sorted(set(settings) - set(params))
    doubled = [f"{n}: {params[n].default!r} vs {settings[n]!r}" for n in settings if params[n].default != settings[n]]
    assert not doubled, doubled


def test_a_per_category_override_changes_only_its_key():
    from hoi.config import stage_settings

    cfg = validate_config(
        {"results": "r", "seed": 0, "categories": ["cello"], "flow": {"per_category": {"cello": {"depth": 2}}}},
        SCHEMA_PATH,
    )
    s = stage_settings(cfg, "flow", "cello")
    assert s == {**cfg["flow"]["defaults"], "depth": 2} and cfg["flow"]["defaults"]["depth"] == 4
    assert stage_settings(cfg, "flow", "violin")["depth"] == 4
