"""Body-model timing: a batch of 32 forward+backward passes, Anny (embedded) against SMPL through smplx.

The SMPL peer uses a model file of the official size (6,890 vertices, 24 joints) written here with random
arrays, since the licensed file is not on this machine; its timing does not depend on the values.
Run: ``python benchmarks/bench_body.py``.
"""

from __future__ import annotations

import pickle
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from hoi.body import SMPL_PARENTS, build_body_model  # noqa: E402

BATCH, REPEATS = 32, 10


def write_smpl_sized_model(path: Path) -> None:
    rng = np.random.default_rng(0)
    V = 6890
    parents = list(SMPL_PARENTS) + [20, 21]
    reg = sp.random(24, V, density=0.002, random_state=0, format="csc")
    model = {
        "v_template": rng.standard_normal((V, 3)) * 0.3,
        "shapedirs": 0.01 * rng.standard_normal((V, 3, 10)),
        "posedirs": 0.005 * rng.standard_normal((V, 3, 207)),
        "J_regressor": reg.multiply(1.0 / np.maximum(reg.sum(1), 1e-9)).tocsc(),
        "kintree_table": np.array([[4294967295] + parents[1:], list(range(24))], dtype=np.int64),
        "weights": rng.dirichlet(np.full(24, 0.1), V),
        "f": rng.integers(0, V, (13776, 3)).astype(np.uint32),
    }
    path.write_bytes(pickle.dumps(model, protocol=2))


def time_forward_backward(body, num_betas: int) -> float:
    g = torch.Generator().manual_seed(0)
    betas = (0.3 * torch.randn(BATCH, num_betas, generator=g)).requires_grad_(True)
    pose = (0.3 * torch.randn(BATCH, 21, 3, generator=g)).requires_grad_(True)
    w = torch.randn(body.num_vertices, 3, generator=g)

    def step():
        out = body(betas, pose)
        ((out.vertices * w).sum() + out.joints.sum()).backward()

    step()  # warm-up
    t = time.perf_counter()
    for _ in range(REPEATS):
        step()
    return (time.perf_counter() - t) / REPEATS


def main() -> None:
    torch.set_num_threads(2)
    anny = build_body_model("anny")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "SMPL_NEUTRAL.pkl"
        write_smpl_sized_model(path)
        smpl = build_body_model("smpl", model_path=path)
    t_anny = time_forward_backward(anny, anny.num_betas)
    t_smpl = time_forward_backward(smpl, 10)
    print(f"body model, batch {BATCH} forward+backward, {torch.get_num_threads()} threads:")
    print(f"  anny  ({anny.num_vertices:>6} vertices): {1000 * t_anny:8.1f} ms")
    print(f"  smplx ({smpl.num_vertices:>6} vertices): {1000 * t_smpl:8.1f} ms   (peer)")
    print(
        f"  ratio anny / smplx: {t_anny / t_smpl:.2f}  "
        f"(per vertex: {(t_anny / anny.num_vertices) / (t_smpl / smpl.num_vertices):.2f})"
    )


if __name__ == "__main__":
    main()
