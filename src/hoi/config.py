"""Pipeline configuration: JSON-schema validation with defaults, and per-category settings.

Validation happens before any job runs (the Snakefile calls :func:`validate_config`); a bad config raises
:class:`ConfigError` with the schema's message and the path of the offending key. Per-category overrides
(``world.per_category.<name>``) are merged over ``world.defaults`` by :func:`world_settings`, so changing one
category's entry changes only that category's job parameters.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """The configuration does not match the schema."""


def _resolve(schema: dict, root: dict) -> dict:
    ref = schema.get("$ref")
    if ref and ref.startswith("#/"):
        node: Any = root
        for part in ref[2:].split("/"):
            node = node[part]
        merged = {**node, **{k: v for k, v in schema.items() if k != "$ref"}}
        return _resolve(merged, root) if "$ref" in node else merged
    return schema


def _fill_defaults(instance: Any, schema: dict, root: dict, skip: tuple[str, ...] = ("per_category",)) -> None:
    schema = _resolve(schema, root)
    if not isinstance(instance, dict):
        return
    for key, sub in schema.get("properties", {}).items():
        sub_r = _resolve(sub, root)
        if key not in instance and "default" in sub_r:
            instance[key] = copy.deepcopy(sub_r["default"])
        if key in instance and key not in skip:
            _fill_defaults(instance[key], sub_r, root, skip)


def load_schema(path: str | os.PathLike) -> dict:
    with open(path) as f:
        return yaml.safe_load(f)


def validate_config(config: Mapping[str, Any], schema_path: str | os.PathLike) -> dict:
    """Validate ``config`` against the schema at ``schema_path`` and return a copy with defaults filled in.

    Overrides in ``world.per_category`` are validated but not filled, so they only hold what the user set.
    """
    import jsonschema

    schema = load_schema(schema_path)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(dict(config)), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"  {'.'.join(map(str, e.absolute_path)) or '<top>'}: {e.message}" for e in errors[:10]]
        raise ConfigError(
            f"invalid configuration ({len(errors)} problem{'s' * (len(errors) > 1)}):\n" + "\n".join(lines)
        )
    out = copy.deepcopy(dict(config))
    _fill_defaults(out, schema, schema)
    return out


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict:
    """Recursive dict merge: values in ``override`` win; nested mappings merge."""
    out = copy.deepcopy(dict(base))
    for k, v in override.items():
        out[k] = (
            deep_merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else copy.deepcopy(v)
        )
    return out


def stage_settings(config: Mapping[str, Any], stage: str, category: str) -> dict:
    """One stage's settings for one category: ``<stage>.defaults`` with its ``per_category`` entry on top."""
    section = config[stage]
    return deep_merge(section["defaults"], section.get("per_category", {}).get(category, {}))


def world_settings(config: Mapping[str, Any], category: str) -> dict:
    """The synthetic-world settings of one category (see :func:`stage_settings`), with the click protocol its
    simulated annotator follows (``config["clicks"]``, :mod:`hoi.objpose.protocol`; absent from a config that has
    no ``clicks`` block: the outline protocol)."""
    settings = stage_settings(config, "world", category)
    if "clicks" in config:
        settings = {**settings, "clicks": dict(config["clicks"])}
    return settings


def load_config_file(
    path: str | os.PathLike, schema_path: str | os.PathLike, overlays: Sequence[str | os.PathLike] = ()
) -> dict:
    """Read a YAML config file, deep-merge ``overlays`` over it in order (as Snakemake merges ``--configfile``
    files over the workflow's config) and validate the result (for scripts and tests outside Snakemake)."""
    paths = [path, *overlays]
    raw: dict = {}
    for p in paths:
        with open(p) as f:
            raw = deep_merge(raw, yaml.safe_load(f) or {})
    try:
        return validate_config(raw, schema_path)
    except ConfigError as e:
        raise ConfigError(f"{' + '.join(str(Path(p)) for p in paths)}: {e}") from None


def dataclass_from_dict(cls, d: Mapping[str, Any], what: str):
    """``cls(**d)`` for a settings dataclass; keys that are not fields raise ValueError naming ``what``."""
    import dataclasses

    known = {f.name for f in dataclasses.fields(cls)}
    extra = set(d) - known
    if extra:
        raise ValueError(f"unknown {what} keys: {sorted(extra)} (known: {sorted(known)})")
    return cls(**d)
