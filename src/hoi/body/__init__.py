"""Body models behind one interface (:class:`BodyModel`): the embedded Anny body and licensed SMPL, SMPL+H
(BEHAVE's) and SMPL-X.

>>> body = build_body_model("anny")                       # no download; first build ~45 s, then cached
>>> out = body(betas, body_pose, global_orient, transl)    # (B, V, 3) vertices, (B, 22, 3) joints
"""

from __future__ import annotations

import functools
import os

from hoi.body.base import PART_RULES, BodyModel, BodyOutput, vertex_normals
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS, SMPL_JOINT_NAMES, SMPL_PARENTS

KINDS = ("anny", "smpl", "smplh", "smplx")


@functools.lru_cache(maxsize=8)
def _build(kind: str, model_path: str | None, cache_dir: str | None, num_betas: int) -> BodyModel:
    if kind == "anny":
        from hoi.body.anny_body import AnnyBody

        return AnnyBody(cache_dir=cache_dir)
    if model_path is None:
        raise ValueError(f"body model {kind!r} needs body.model_path: the licensed {kind.upper()} model file")
    from hoi.body.smpl_body import SMPLBody

    return SMPLBody(model_path, kind=kind, num_betas=num_betas)


def build_body_model(
    kind: str = "anny",
    model_path: str | os.PathLike | None = None,
    cache_dir: str | os.PathLike | None = None,
    num_betas: int = 10,
) -> BodyModel:
    """Build (once per process and arguments) a body model.

    Args:
        kind: ``"anny"`` (embedded default), ``"smpl"``, ``"smplh"`` or ``"smplx"``.
        model_path: the licensed model file, for SMPL/SMPL+H/SMPL-X.
        cache_dir: Anny's asset cache (default ``$ANNY_CACHE_DIR`` or ``~/.cache/hoi/anny``).
        num_betas: shape parameters for SMPL/SMPL-X (Anny has 6 phenotype parameters).
    """
    if kind not in KINDS:
        raise ValueError(f"unknown body model {kind!r}; expected one of {KINDS}")
    return _build(
        kind,
        None if model_path is None else os.fspath(model_path),
        None if cache_dir is None else os.fspath(cache_dir),
        int(num_betas),
    )


def job_body_model(job) -> BodyModel:
    """The body model of a Snakemake job (its ``snakemake`` object): the kind in its ``params.body``, its
    ``body_model`` input where the config names a licensed model file, and the config's ``body.cache_dir``."""
    return build_body_model(
        job.params.body["kind"], getattr(job.input, "body_model", None), job.config["body"]["cache_dir"]
    )


__all__ = [
    "KINDS",
    "NUM_BODY_POSE",
    "NUM_JOINTS",
    "PART_RULES",
    "SMPL_JOINT_NAMES",
    "SMPL_PARENTS",
    "BodyModel",
    "BodyOutput",
    "build_body_model",
    "job_body_model",
    "vertex_normals",
]
