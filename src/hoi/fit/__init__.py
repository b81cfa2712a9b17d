"""Post-optimisation of test frames with the learned 2D prior (paper: "Human-Object Reconstruction with 2D Prior").

- :mod:`hoi.fit.losses`: L_J, L_coor, L_norm, L_prior, L_contact and PHOSA's coarse/fine interaction and ordinal
  depth losses, each ``(B,)`` per frame;
- :mod:`hoi.fit.optimize`: the parameterisation, the two phases and :func:`fit_frames`;
- :mod:`hoi.fit.stage`: the DAG stage ``fit/{method}/{category}.parquet``.

Methods (``isolation``, ``contact``, ``prior``, ``ours``, ``phosa`` and the ablations) are config entries of
one code path: :class:`FitSettings` values.
"""

from hoi.fit.optimize import FitInputs, FitResult, FitSettings, fit_frames, relative_object_pose
from hoi.fit.stage import category_fit, load_fit_inputs, read_fit_table

__all__ = [
    "FitInputs",
    "FitResult",
    "FitSettings",
    "category_fit",
    "fit_frames",
    "load_fit_inputs",
    "read_fit_table",
    "relative_object_pose",
]
