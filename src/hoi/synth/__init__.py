"""The synthetic WildHOI-like world: archetypes (data), videos, ground truth, simulated detectors, split."""

from hoi.synth.archetypes import Archetype, ArchetypeError, load_archetypes
from hoi.synth.split import read_manifest, synthetic_videos

__all__ = ["Archetype", "ArchetypeError", "load_archetypes", "read_manifest", "synthetic_videos"]
