"""The synthetic WildHOI-like world: archetypes (data), videos, ground truth, simulated detectors, split.

One producer of the input contract (:mod:`hoi.tables`) beside the dataset readers (:mod:`hoi.data`): no stage
imports it; the synthetic-only oracles of the prior diagnosis read its archetype list through
:func:`load_archetypes`.
"""

from hoi.synth.archetypes import Archetype, ArchetypeError, load_archetypes
from hoi.synth.split import synthetic_videos

__all__ = ["Archetype", "ArchetypeError", "load_archetypes", "synthetic_videos"]
