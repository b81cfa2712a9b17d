"""Post-optimisation of test frames with the learned 2D prior (paper: "Human-Object Reconstruction with 2D Prior").

- :mod:`hoi.fit.losses`: L_J, L_coor, L_norm, L_prior, L_contact and PHOSA's coarse/fine interaction and ordinal
  depth losses, each ``(B,)`` per frame;
- :mod:`hoi.fit.optimize`: the parameterisation, the two phases and :func:`fit_frames`;
- :mod:`hoi.fit.stage`: the DAG stage ``fit/{method}/{category}.parquet``.

Methods (``isolation``, ``contact``, ``prior``, ``ours``, ``phosa`` and the ablations) are config entries of
one code path: :class:`FitSettings` values (:mod:`hoi.settings.fit`, torch-free, with the rules derived from a
method's settings). The torch modules load on first use of a name below, so that ``import hoi.fit`` stays light.
"""

import importlib

_NAMES = {
    "FitInputs": "hoi.fit.optimize",
    "FitResult": "hoi.fit.optimize",
    "FitSettings": "hoi.settings.fit",
    "category_fit": "hoi.fit.stage",
    "fit_frames": "hoi.fit.optimize",
    "load_fit_inputs": "hoi.fit.stage",
    "relative_object_pose": "hoi.fit.optimize",
}
__all__ = sorted(_NAMES)


def __getattr__(name: str):
    if name in _NAMES:
        return getattr(importlib.import_module(_NAMES[name]), name)
    raise AttributeError(f"module 'hoi.fit' has no attribute {name!r}")
