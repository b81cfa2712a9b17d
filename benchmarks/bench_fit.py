"""Fitting cost: seconds per test frame of ``ours`` (prior + contact) fitted batched over a category's frames,
against the same fit run one frame at a time (the per-image loop of the authors' scripts), in the same run.

The flow is a freshly initialised one of the default size (timing only); the scene is exactly observed.
Run: ``python benchmarks/bench_fit.py [--frames 24] [--threads 2]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch

from hoi.body import build_body_model
from hoi.fit import FitInputs, FitSettings, fit_frames
from hoi.fit.synthetic import exact_observations
from hoi.flow import FlowConfig, HOIFlow
from hoi.flow.model import item_dim
from hoi.objects import load_template
from hoi.occlusion.mean import MeanOcclusion


def subset(inp: FitInputs, i: int) -> FitInputs:
    """Frame ``i`` alone."""
    kw = {}
    for f in dataclasses.fields(inp):
        v = getattr(inp, f.name)
        kw[f.name] = v if f.name in ("width", "height") or v is None else v[i : i + 1]
    return FitInputs(**kw)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--category", default="bicycle")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    body, template = build_body_model("anny"), load_template(a.category)
    inp, _ = exact_observations(body, template, B=a.frames)
    inp.crops = np.random.default_rng(0).integers(0, 256, (a.frames, 64, 64, 3), dtype=np.uint8)
    flow = HOIFlow(FlowConfig(dim=item_dim(template.num_keypoints), depth=4, width=128, image_size=64)).eval()
    rng = np.random.default_rng(1)  # a mean map like the default world's: a few percent of the vertices light up
    mean = MeanOcclusion(
        body=0.5 * (rng.random(body.num_vertices) < 0.03),
        object=0.5 * (rng.random(template.num_vertices) < 0.1),
        n_frames=1,
    )
    cfg = FitSettings(steps_object=150, steps_all=120)
    t0 = time.perf_counter()
    fit_frames(inp, body, template, cfg, flow=flow, mean_map=mean)
    batched = (time.perf_counter() - t0) / a.frames
    n_loop = min(4, a.frames)
    t0 = time.perf_counter()
    for i in range(n_loop):
        fit_frames(subset(inp, i), body, template, cfg, flow=flow, mean_map=mean)
    looped = (time.perf_counter() - t0) / n_loop
    print(
        f"ours, {a.category}, {a.frames} frames, {cfg.steps_object}+{cfg.steps_all} steps, m={cfg.virtual_cameras}, "
        f"{a.threads} threads"
    )
    print(f"  batched over frames : {batched:.3f} s/frame")
    print(f"  one frame at a time : {looped:.3f} s/frame  ({n_loop} frames)")
    print(f"  speed-up            : {looped / batched:.2f}x")


if __name__ == "__main__":
    main()
