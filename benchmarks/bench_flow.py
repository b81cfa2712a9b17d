"""Benchmark of hoi.flow: training steps per second of our flow against the same architecture built from normflows.

Run: ``python benchmarks/bench_flow.py [--dim 111] [--depth 8] [--width 512] [--batch 544] [--steps 20]
[--threads 2]``.

Both flows are unconditional (normflows' ``AffineCouplingBlock`` takes no context) with the paper's size: ``depth``
Glow steps of actnorm (data-dependent init), an LU-parameterised invertible linear (normflows:
``LULinearPermute``), and an affine coupling whose MLP has two hidden layers of ``width`` (normflows:
``nets.MLP([D/2, width, width, D], init_zeros=True)``), on a learned diagonal Gaussian base. Our coupling bounds
the log-scale with a tanh, normflows' uses a plain ``exp`` (one elementwise op of difference). One step: NLL of a
batch of ``batch`` rows of dimension ``dim`` (544 = 32 anchors x (1 + 16 neighbours)), backward, gradient clipping
at 1, Adam. The two are timed in alternation (ABAB...) in this process and the median of the repeats is reported.

Extra lines time our full training step with the image condition (64 px crops, small CNN, 32 anchors with 16
neighbours each) through :func:`hoi.flow.train_flow`, and the DAG's default flow job (the architecture and batch of
``config/config.yaml`` ``flow.defaults``); they have no peer.
"""

from __future__ import annotations

import argparse
import statistics
import time

import normflows as nf
import numpy as np
import torch

from hoi.flow import FlowConfig, FlowData, HOIFlow, TrainConfig, train_flow
from hoi.geometry import points_to_25d


def items(n: int, dim: int, seed: int = 0) -> torch.Tensor:
    """``(n, dim)`` noisy 2.5D items of a jittered keypoint set seen from random camera centres."""
    rng = np.random.default_rng(seed)
    k = dim // 3 - 1
    pts = rng.normal(size=(k, 3)) * 0.4 + 0.03 * rng.normal(size=(n, k, 3))
    az = rng.uniform(-np.pi, np.pi, n)
    t = np.stack([3 * np.sin(az), 0.3 * rng.normal(size=n), 3 * np.cos(az)], 1)
    x = points_to_25d(torch.as_tensor(pts), torch.as_tensor(t)).reshape(n, -1).float()
    return x + 1e-3 * torch.randn(x.shape, generator=torch.Generator().manual_seed(seed))


def ours(dim: int, depth: int, width: int):
    model = HOIFlow(FlowConfig(dim=dim, condition="none", coupling="affine", depth=depth, width=width, hidden_layers=2))
    return model, lambda x: -model.log_prob(x).mean()


def peer(dim: int, depth: int, width: int):
    flows = []
    for _ in range(depth):
        # listed base -> data; log_prob runs them backwards (data -> base): actnorm, linear, coupling.
        param_map = nf.nets.MLP([(dim + 1) // 2, width, width, 2 * (dim // 2)], init_zeros=True)
        flows += [nf.flows.AffineCouplingBlock(param_map), nf.flows.LULinearPermute(dim), nf.flows.ActNorm(dim)]
    model = nf.NormalizingFlow(nf.distributions.DiagGaussian(dim), flows)
    return model, lambda x: model.forward_kld(x)


def timed_steps(model, loss_fn, x: torch.Tensor, steps: int, opt) -> float:
    t = time.perf_counter()
    for _ in range(steps):
        opt.zero_grad(set_to_none=True)
        loss = loss_fn(x)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
    return steps / (time.perf_counter() - t)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dim", type=int, default=111)
    ap.add_argument("--depth", type=int, default=8)
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--batch", type=int, default=544)
    ap.add_argument("--steps", type=int, default=20, help="steps per timed repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-e2e", action="store_true", help="skip the image-conditioned end-to-end line")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    x = items(args.batch, args.dim)

    runs = {}
    for name, build in (("hoi.flow", ours), ("normflows", peer)):
        model, loss_fn = build(args.dim, args.depth, args.width)
        model.train()
        with torch.no_grad():
            first = float(loss_fn(x))  # also does the data-dependent actnorm init
        opt = torch.optim.Adam(model.parameters(), lr=1e-4)
        timed_steps(model, loss_fn, x, 3, opt)  # warm-up
        n_params = sum(p.numel() for p in model.parameters())
        runs[name] = dict(model=model, loss_fn=loss_fn, opt=opt, rates=[], first=first, params=n_params)
    for _ in range(args.repeats):
        for r in runs.values():
            r["rates"].append(timed_steps(r["model"], r["loss_fn"], x, args.steps, r["opt"]))

    print(
        f"flow training step, D={args.dim}, depth={args.depth}, width={args.width}, batch={args.batch} rows, "
        f"{args.threads} thread(s), torch {torch.__version__}, median of {args.repeats} x {args.steps} steps"
    )
    for name, r in runs.items():
        print(
            f"  {name:10s} {statistics.median(r['rates']):8.2f} steps/s   ({r['params'] / 1e6:.2f} M params, "
            f"NLL at init {r['first'] / args.dim:+.3f} nats/dim, repeats "
            + ", ".join(f"{v:.2f}" for v in r["rates"])
            + ")"
        )
    ratio = statistics.median(runs["hoi.flow"]["rates"]) / statistics.median(runs["normflows"]["rates"])
    print(f"  ratio hoi.flow / normflows: {ratio:.2f}x")

    if not args.no_e2e:
        n, k, s = 256, 16, 64
        rng = np.random.default_rng(1)
        xs = items(n, args.dim, seed=1).numpy()
        data = FlowData(
            xs,
            rng.integers(0, 256, (n, s, s, 3), dtype=np.uint8),
            np.stack([rng.permutation(n)[:k] for _ in range(n)]),
            rng.uniform(0, 0.08, (n, k)).astype(np.float32),
        )
        steps = max(4, args.steps // 2)
        res = train_flow(
            data,
            None,
            FlowConfig(dim=args.dim, depth=args.depth, width=args.width, image_size=s),
            TrainConfig(batch_size=32, max_steps=steps, log_every=10**6, patience=None),
            num_threads=args.threads,
            device="cpu",
        )
        print(
            f"  end to end (train_flow, image condition {s} px, 32 anchors x 17 rows): {res.steps_per_s:.2f} steps/s"
            f" over {res.steps} steps, including set-up and the data-dependent init (no peer)"
        )
        # the DAG's default flow job (config/config.yaml flow.defaults): its architecture and batch, same items
        from pathlib import Path

        from hoi.config import load_config_file
        from hoi.settings.flow import split_settings

        root = Path(__file__).resolve().parents[1]
        cfg = load_config_file(root / "config/config.yaml", root / "workflow/schemas/config.schema.yaml")
        model_kw, train_kw = split_settings(cfg["flow"]["defaults"])
        s = model_kw["image_size"]
        data = FlowData(xs, rng.integers(0, 256, (n, s, s, 3), dtype=np.uint8), data.neighbours, data.distances)
        train_kw.update(max_steps=4 * steps, log_every=10**6, patience=None)
        res = train_flow(
            data,
            None,
            FlowConfig(dim=args.dim, **model_kw),
            TrainConfig(**train_kw),
            num_threads=args.threads,
            device="cpu",
        )
        print(
            f"  the DAG's default flow job (depth {model_kw['depth']}, width {model_kw['width']}, {s} px, "
            f"{train_kw['batch_size']} anchors x {1 + train_kw['neighbours_per_anchor']} rows): "
            f"{res.steps_per_s:.2f} steps/s over {res.steps} steps (no peer)"
        )


if __name__ == "__main__":
    main()
