"""The synthetic WildHOI-like world: archetypes (data), videos, ground truth, simulated detectors, split.

One producer of the input contract (:mod:`hoi.tables`) beside the dataset readers (:mod:`hoi.data`): no stage
imports it; the synthetic-only oracles of the prior diagnosis read its archetype list through
:func:`load_archetypes`.
"""

import importlib

#: the public names and their modules, imported on first use (PEP 562): the workflow's rule files import
#: :mod:`hoi.synth.split` when they parse, which must not pay for torch (the archetypes need the body's joints)
_EXPORTS = {"Archetype": "archetypes", "ArchetypeError": "archetypes", "load_archetypes": "archetypes"}
_EXPORTS["synthetic_videos"] = "split"


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"hoi.synth.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'hoi.synth' has no attribute {name!r}")


__all__ = ["Archetype", "ArchetypeError", "load_archetypes", "synthetic_videos"]
