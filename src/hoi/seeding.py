"""Reproducible randomness: one config seed, split per job and item with stable keys.

``rng(seed, "world", "bicycle", 3)`` always gives the same stream on any machine and Python (keys are hashed with
SHA-256, not Python's salted ``hash``), so reruns of a job are bit-identical.
"""

from __future__ import annotations

import hashlib

import numpy as np


def stable_key(*keys: object) -> list[int]:
    """``keys`` -> a list of 32-bit ints for :class:`numpy.random.SeedSequence`."""
    digest = hashlib.sha256("\x1f".join(map(str, keys)).encode()).digest()
    return [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]


def rng(seed: int, *keys: object) -> np.random.Generator:
    """A numpy Generator for ``(seed, *keys)``."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), *stable_key(*keys)]))
