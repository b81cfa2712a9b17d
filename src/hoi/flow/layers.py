"""Invertible building blocks of the conditional flow (Glow steps on a flat vector).

Every layer maps rows ``x (N, D)`` to ``y (N, D)`` in the *data -> latent* direction and returns the
log-determinant of its Jacobian ``log|det dy/dx|`` of shape ``(N,)``; ``inverse`` maps back and returns the same
forward log-determinant evaluated at the recovered input, so a density can be computed on either path. The
condition ``h (N, C)`` (one feature row per data row; ``None`` when the flow is unconditional) is seen by the
coupling networks and, optionally, by the actnorm (a condition-dependent scale/shift drift, as in the authors'
code).
"""

from __future__ import annotations

import math

import torch
from torch import nn

#: actnorm's data-dependent initialisation divides by the per-dimension std plus this.
ACTNORM_EPS = 1e-6


def _mlp(n_in: int, width: int, n_out: int, hidden_layers: int) -> nn.Sequential:
    """``n_in -> width (ReLU) x hidden_layers -> n_out``; the last layer starts at zero (identity flow step)."""
    if hidden_layers < 1:
        raise ValueError(f"hidden_layers must be >= 1, got {hidden_layers}")
    layers: list[nn.Module] = []
    d = n_in
    for _ in range(hidden_layers):
        layers += [nn.Linear(d, width), nn.ReLU()]
        d = width
    last = nn.Linear(d, n_out)
    nn.init.zeros_(last.weight)
    nn.init.zeros_(last.bias)
    layers.append(last)
    return nn.Sequential(*layers)


class ActNorm(nn.Module):
    """Per-dimension affine ``y = x * exp(s) + b`` with Glow's data-dependent initialisation.

    On the first forward pass in training mode ``s, b`` are set so that this batch comes out with zero mean and
    unit variance per dimension; the buffer ``initialized`` records it and travels in the ``state_dict``, so a
    saved-then-loaded flow never re-initialises. With ``cond_dim > 0`` a small network (zero-initialised) adds
    ``(ds(h), db(h))`` to ``(s, b)`` (``ds`` bounded as ``scale_bound * tanh(. / scale_bound)``): the
    condition-dependent drift of the authors' additive variant.

    Shapes: ``x (N, D)``, ``h (N, C)`` or ``None`` -> ``y (N, D)``, ``logdet (N,)``.
    """

    def __init__(self, dim: int, cond_dim: int = 0, width: int = 128, scale_bound: float = 2.0):
        super().__init__()
        self.dim, self.scale_bound = dim, float(scale_bound)
        self.log_scale = nn.Parameter(torch.zeros(dim))
        self.bias = nn.Parameter(torch.zeros(dim))
        self.register_buffer("initialized", torch.tensor(False))
        self.cond_net = _mlp(cond_dim, width, 2 * dim, 1) if cond_dim > 0 else None

    @torch.no_grad()
    def data_init(self, x: torch.Tensor) -> None:
        """Set ``s, b`` from the batch ``x (N, D)`` (mean 0, std 1 out) and mark the layer initialised."""
        flat = x.reshape(-1, self.dim)
        mean = flat.mean(0)
        std = flat.std(0, unbiased=False) if flat.shape[0] > 1 else torch.ones_like(mean)
        s = -torch.log(std + ACTNORM_EPS)
        self.log_scale.copy_(s)
        self.bias.copy_(-mean * torch.exp(s))
        self.initialized.fill_(True)

    def _params(self, h: torch.Tensor | None, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        s, b = self.log_scale.expand(n, -1), self.bias.expand(n, -1)
        if self.cond_net is not None:
            if h is None:
                raise ValueError("this actnorm is conditional: a condition h (N, C) is required")
            ds, db = self.cond_net(h).chunk(2, dim=-1)
            s, b = s + self.scale_bound * torch.tanh(ds / self.scale_bound), b + db
        return s, b

    def forward(self, x: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        if self.training and not bool(self.initialized):
            self.data_init(x)
        s, b = self._params(h, x.shape[0])
        return x * torch.exp(s) + b, s.sum(-1)

    def inverse(self, y: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        s, b = self._params(h, y.shape[0])
        return (y - b) * torch.exp(-s), -s.sum(-1)


class LULinear(nn.Module):
    """Invertible linear map ``y = x @ W^T`` with ``W = P L (U + diag(sign * exp(log_s)))`` (Glow's LU 1x1 conv).

    ``P`` (a permutation) and ``sign`` are fixed buffers taken from the LU decomposition of a random rotation,
    ``L`` is unit lower triangular and ``U`` strictly upper triangular (learned), so ``log|det W| = sum(log_s)``
    and the inverse is two triangular solves. No bias: the actnorm beside it has one.

    Shapes: ``x (N, D)`` -> ``y (N, D)``, ``logdet (N,)``.
    """

    def __init__(self, dim: int, generator: torch.Generator | None = None):
        super().__init__()
        self.dim = dim
        q, _ = torch.linalg.qr(torch.randn(dim, dim, generator=generator, dtype=torch.float64))
        p, lower, upper = torch.linalg.lu(q)
        diag = torch.diagonal(upper)
        self.register_buffer("perm", p.to(torch.get_default_dtype()))
        self.register_buffer("sign", torch.sign(diag).to(torch.get_default_dtype()))
        self.register_buffer("lower_mask", torch.tril(torch.ones(dim, dim), -1))
        self.lower = nn.Parameter(torch.tril(lower, -1).to(torch.get_default_dtype()))
        self.upper = nn.Parameter(torch.triu(upper, 1).to(torch.get_default_dtype()))
        self.log_s = nn.Parameter(torch.log(diag.abs()).to(torch.get_default_dtype()))

    def _factors(self) -> tuple[torch.Tensor, torch.Tensor]:
        eye = torch.eye(self.dim, dtype=self.lower.dtype, device=self.lower.device)
        lower = self.lower * self.lower_mask + eye
        upper = self.upper * self.lower_mask.T + torch.diag(self.sign * torch.exp(self.log_s))
        return lower, upper

    def weight(self) -> torch.Tensor:
        """``W (D, D)``."""
        lower, upper = self._factors()
        return self.perm @ lower @ upper

    def forward(self, x: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        y = x @ self.weight().T
        return y, self.log_s.sum().expand(x.shape[0])

    def inverse(self, y: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        lower, upper = self._factors()
        # x = U^-1 L^-1 P^T y, on columns.
        t = self.perm.T @ y.T
        t = torch.linalg.solve_triangular(lower, t, upper=False, unitriangular=True)
        x = torch.linalg.solve_triangular(upper, t, upper=True).T
        return x, -self.log_s.sum().expand(y.shape[0])


class Coupling(nn.Module):
    """Conditional coupling layer: half of the vector passes through, the other half is transformed by a network
    that sees the untouched half and the condition.

    ``mode="affine"`` (the paper): ``y_b = x_b * exp(log_s) + t`` with the log-scale bounded,
    ``log_s = bound * tanh(raw / bound)`` (so one layer scales by at most ``exp(±bound)``).
    ``mode="additive"`` (the authors' code, NICE): ``y_b = x_b + t``, log-determinant 0.
    ``parity`` picks which half is transformed (alternate it between steps).

    Shapes: ``x (N, D)``, ``h (N, C)`` or ``None`` -> ``y (N, D)``, ``logdet (N,)``.
    """

    def __init__(
        self,
        dim: int,
        cond_dim: int,
        width: int,
        hidden_layers: int = 2,
        mode: str = "affine",
        scale_bound: float = 2.0,
        parity: int = 0,
    ):
        super().__init__()
        if mode not in ("affine", "additive"):
            raise ValueError(f"coupling must be 'affine' or 'additive', got {mode!r}")
        if dim < 2:
            raise ValueError(f"a coupling layer needs dim >= 2, got {dim}")
        if not scale_bound > 0:
            raise ValueError(f"scale_bound must be > 0, got {scale_bound}")
        self.dim, self.cond_dim, self.mode, self.scale_bound = dim, cond_dim, mode, float(scale_bound)
        half = dim // 2
        idx = torch.arange(dim)
        a, b = (idx[:half], idx[half:]) if parity % 2 == 0 else (idx[dim - half :], idx[: dim - half])
        self.register_buffer("keep_idx", a, persistent=False)
        self.register_buffer("change_idx", b, persistent=False)
        n_out = len(b) * (2 if mode == "affine" else 1)
        self.net = _mlp(len(a) + cond_dim, width, n_out, hidden_layers)

    def _shift_logscale(self, xa: torch.Tensor, h: torch.Tensor | None):
        if self.cond_dim > 0:
            if h is None:
                raise ValueError("this coupling layer is conditional: a condition h (N, C) is required")
            xa = torch.cat([xa, h], -1)
        out = self.net(xa)
        if self.mode == "additive":
            return out, None
        t, raw = out.chunk(2, dim=-1)
        return t, self.scale_bound * torch.tanh(raw / self.scale_bound)

    def _merge(self, xa: torch.Tensor, yb: torch.Tensor) -> torch.Tensor:
        y = torch.empty(xa.shape[0], self.dim, dtype=xa.dtype, device=xa.device)
        y[:, self.keep_idx] = xa
        y[:, self.change_idx] = yb
        return y

    def forward(self, x: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        xa, xb = x[:, self.keep_idx], x[:, self.change_idx]
        t, log_s = self._shift_logscale(xa, h)
        if log_s is None:
            return self._merge(xa, xb + t), x.new_zeros(x.shape[0])
        return self._merge(xa, xb * torch.exp(log_s) + t), log_s.sum(-1)

    def inverse(self, y: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        ya, yb = y[:, self.keep_idx], y[:, self.change_idx]
        t, log_s = self._shift_logscale(ya, h)
        if log_s is None:
            return self._merge(ya, yb - t), y.new_zeros(y.shape[0])
        return self._merge(ya, (yb - t) * torch.exp(-log_s)), -log_s.sum(-1)


class DiagGaussian(nn.Module):
    """Learned diagonal Gaussian base ``N(mean, diag(exp(log_std))^2)``, starting at the standard normal.

    Shapes: ``log_prob(z (N, D)) -> (N,)``; ``sample(n) -> (n, D)``.
    """

    def __init__(self, dim: int):
        super().__init__()
        self.dim = dim
        self.mean = nn.Parameter(torch.zeros(dim))
        self.log_std = nn.Parameter(torch.zeros(dim))

    def log_prob(self, z: torch.Tensor) -> torch.Tensor:
        u = (z - self.mean) * torch.exp(-self.log_std)
        return -0.5 * (u * u).sum(-1) - self.log_std.sum() - 0.5 * self.dim * math.log(2 * math.pi)

    def sample(self, n: int, generator: torch.Generator | None = None, temperature: float = 1.0) -> torch.Tensor:
        eps = torch.randn(n, self.dim, generator=generator, dtype=self.mean.dtype)
        eps = eps.to(self.mean.device)
        return self.mean + temperature * torch.exp(self.log_std) * eps


class FlowStep(nn.Module):
    """One Glow step: actnorm -> invertible linear (LU) -> coupling. Shapes as the layers."""

    def __init__(
        self,
        dim: int,
        cond_dim: int,
        width: int,
        hidden_layers: int,
        coupling: str,
        scale_bound: float,
        parity: int,
        conditional_actnorm: bool,
        generator: torch.Generator | None = None,
    ):
        super().__init__()
        self.actnorm = ActNorm(dim, cond_dim if conditional_actnorm else 0, min(width, 256), scale_bound)
        self.linear = LULinear(dim, generator)
        self.coupling = Coupling(dim, cond_dim, width, hidden_layers, coupling, scale_bound, parity)

    def forward(self, x, h=None):
        x, l1 = self.actnorm(x, h)
        x, l2 = self.linear(x)
        x, l3 = self.coupling(x, h)
        return x, l1 + l2 + l3

    def inverse(self, y, h=None):
        y, l3 = self.coupling.inverse(y, h)
        y, l2 = self.linear.inverse(y)
        y, l1 = self.actnorm.inverse(y, h)
        return y, l1 + l2 + l3


class ConditionalFlow(nn.Module):
    """A stack of :class:`FlowStep` on flat vectors with a learned Gaussian base, conditioned on features.

    Shapes: ``forward(x (N, D), h (N, C) | None) -> z (N, D), logdet (N,)`` (``log|det dz/dx|``);
    ``inverse(z, h) -> x (N, D), logdet (N,)`` (``log|det dx/dz|``, the inverse map's own, as nflows and normflows
    return it: minus the forward log-determinant at ``x``); ``log_prob(x, h) -> (N,)``.
    """

    def __init__(
        self,
        dim: int,
        cond_dim: int = 0,
        depth: int = 8,
        width: int = 512,
        hidden_layers: int = 2,
        coupling: str = "affine",
        scale_bound: float = 2.0,
        conditional_actnorm: bool = False,
        generator: torch.Generator | None = None,
    ):
        super().__init__()
        if depth < 1:
            raise ValueError(f"depth must be >= 1, got {depth}")
        self.dim, self.cond_dim = dim, cond_dim
        self.steps = nn.ModuleList(
            FlowStep(
                dim,
                cond_dim,
                width,
                hidden_layers,
                coupling,
                scale_bound,
                i,
                conditional_actnorm and cond_dim > 0,
                generator,
            )
            for i in range(depth)
        )
        self.base = DiagGaussian(dim)

    def forward(self, x: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        logdet = x.new_zeros(x.shape[0])
        for step in self.steps:
            x, ld = step(x, h)
            logdet = logdet + ld
        return x, logdet

    def inverse(self, z: torch.Tensor, h: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        logdet = z.new_zeros(z.shape[0])
        for step in reversed(self.steps):
            z, ld = step.inverse(z, h)
            logdet = logdet + ld
        return z, logdet

    def log_prob(self, x: torch.Tensor, h: torch.Tensor | None = None) -> torch.Tensor:
        z, logdet = self.forward(x, h)
        return self.base.log_prob(z) + logdet
