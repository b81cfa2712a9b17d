"""Vectorised torch z-buffer (the default backend of :func:`hoi.render.rasterize`).

Input: triangles already clipped against the near plane, in camera coordinates.
Output: for every pixel, the index of the nearest covering triangle (or -1).

How it works (no per-pixel or per-face Python loop):

1. Project the vertices; for each triangle compute its pixel bounding box and the
   affine screen-space functions ``l0(p), l1(p)`` (screen barycentrics) and
   ``q(p) = 1/z`` (inverse depth is affine in screen space), expressed relative to
   the bounding-box corner so that they are well conditioned in float32.
2. Bin the triangles by bounding-box size (1, 2, 4, ... ``_DENSE_MAX`` pixels).
   For each bin evaluate the three affine functions on a dense ``S x S`` grid
   per triangle by broadcasting, and keep the samples inside the triangle.
   Triangles with larger boxes are enumerated exactly (``repeat_interleave``),
   cut into row bands and chunks so that memory stays bounded.
3. Pack ``(inverse-depth rank, triangle index)`` into one int64 key per sample
   and keep the minimum per pixel with ``scatter_reduce_(..., "amin")``: the
   nearest triangle wins; exact ties go to the lower triangle index, so the
   result is deterministic.

Coverage rule: a pixel is covered when its centre lies inside the closed
triangle, with a tolerance of ``_EPS`` in barycentric units, so that centres on
an edge shared by two triangles are never lost (the depth test picks one).
"""

from __future__ import annotations

import numpy as np
import torch

_EPS = 1e-6  # barycentric tolerance of the inside test
_DENSE_MAX = 4  # largest bounding-box side handled by the dense bins (measured best)
_CHUNK = 1 << 21  # samples per chunk in the exact (large-triangle) path
_EMPTY = torch.iinfo(torch.int64).max
_INF_BITS = 0x7F800000  # float32 +inf bit pattern


def _coefficients(p: np.ndarray, z: np.ndarray, width: int, height: int):
    """Per-triangle bounding boxes and affine coefficients.

    p: (M, 3, 2) float64 screen coordinates (u, v); z: (M, 3) float64 depths.
    Returns (keep, j0, i0, nx, ny, coef) for the triangles that can cover a pixel
    centre; coef is (M', 9) float32: [A0, B0, C0, A1, B1, C1, Aq, Bq, Cq] with
    f(j0 + dx, i0 + dy) = A * dx + B * dy + C for f in (l0, l1, 1/z).
    """
    u = p[..., 0]
    v = p[..., 1]
    # pixel (i, j) has its centre at (u, v) = (j + 0.5, i + 0.5)
    # (explicit 3-way min/max: numpy's axis=1 reductions over 3 items are slow)
    j0 = np.ceil(np.minimum(np.minimum(u[:, 0], u[:, 1]), u[:, 2]) - 0.5)
    j1 = np.floor(np.maximum(np.maximum(u[:, 0], u[:, 1]), u[:, 2]) - 0.5)
    i0 = np.ceil(np.minimum(np.minimum(v[:, 0], v[:, 1]), v[:, 2]) - 0.5)
    i1 = np.floor(np.maximum(np.maximum(v[:, 0], v[:, 1]), v[:, 2]) - 0.5)
    j0 = np.maximum(j0, 0.0)
    i0 = np.maximum(i0, 0.0)
    j1 = np.minimum(j1, width - 1.0)
    i1 = np.minimum(i1, height - 1.0)
    x0, y0 = u[:, 0], v[:, 0]
    x1, y1 = u[:, 1], v[:, 1]
    x2, y2 = u[:, 2], v[:, 2]
    area2 = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    scale = np.abs(x1 - x0) + np.abs(x2 - x0) + np.abs(y1 - y0) + np.abs(y2 - y0)
    with np.errstate(invalid="ignore", over="ignore"):
        keep = (j1 >= j0) & (i1 >= i0) & (np.abs(area2) > 1e-12 * scale * scale)
    idx = np.nonzero(keep)[0]
    x0, y0, x1, y1, x2, y2 = (a[idx] for a in (x0, y0, x1, y1, x2, y2))
    inv = 1.0 / area2[idx]
    j0, i0, j1, i1 = j0[idx], i0[idx], j1[idx], i1[idx]
    ou = j0 + 0.5
    ov = i0 + 0.5
    # l0(p) = edge(p1, p2, p) / area2 ; l1(p) = edge(p2, p0, p) / area2
    a0 = -(y2 - y1) * inv
    b0 = (x2 - x1) * inv
    c0 = ((x2 - x1) * (ov - y1) - (y2 - y1) * (ou - x1)) * inv
    a1 = -(y0 - y2) * inv
    b1 = (x0 - x2) * inv
    c1 = ((x0 - x2) * (ov - y2) - (y0 - y2) * (ou - x2)) * inv
    iz = 1.0 / z[idx]
    d0 = iz[:, 0] - iz[:, 2]
    d1 = iz[:, 1] - iz[:, 2]
    aq = a0 * d0 + a1 * d1
    bq = b0 * d0 + b1 * d1
    cq = iz[:, 2] + c0 * d0 + c1 * d1
    coef = np.stack([a0, b0, c0, a1, b1, c1, aq, bq, cq], axis=1).astype(np.float32)
    nx = (j1 - j0 + 1).astype(np.int64)
    ny = (i1 - i0 + 1).astype(np.int64)
    return idx, j0.astype(np.int64), i0.astype(np.int64), nx, ny, coef


def _keys(q: torch.Tensor, tri: torch.Tensor) -> torch.Tensor:
    """int64 key ordered by depth (ascending), then triangle index."""
    qbits = q.view(torch.int32).to(torch.int64)  # monotone in q for q > 0
    return ((_INF_BITS - qbits) << 32) | tri


def _inside(l0, l1, q):
    return (l0 >= -_EPS) & (l1 >= -_EPS) & ((l0 + l1) <= 1.0 + _EPS) & (q > 0)


def _dense_bin(buf, width, S, tri, j0, i0, nx, ny, coef):
    """Triangles whose bounding box fits in S x S pixels: dense broadcast."""
    d = torch.arange(S, dtype=torch.float32)
    di = torch.arange(S, dtype=torch.int64)
    c = coef
    # shapes: (n, S, S) = (triangle, dy, dx)
    ax = c[:, 0, None] * d  # (n, S)  over dx
    byc = c[:, 1, None] * d + c[:, 2, None]  # (n, S) over dy
    l0 = byc[:, :, None] + ax[:, None, :]
    ax = c[:, 3, None] * d
    byc = c[:, 4, None] * d + c[:, 5, None]
    l1 = byc[:, :, None] + ax[:, None, :]
    ax = c[:, 6, None] * d
    byc = c[:, 7, None] * d + c[:, 8, None]
    q = byc[:, :, None] + ax[:, None, :]
    m = _inside(l0, l1, q)
    if S > 1:
        m &= (di[None, None, :] < nx[:, None, None]) & (di[None, :, None] < ny[:, None, None])
    base = i0 * width + j0  # (n,)
    off = di[:, None] * width + di[None, :]  # (S, S)
    pix = (base[:, None, None] + off[None]).masked_select(m)
    key = _keys(q.masked_select(m), tri[:, None, None].expand(-1, S, S).masked_select(m))
    buf.scatter_reduce_(0, pix, key, "amin")


def _scanline(buf, width, height, tri, p, j0, i0, ny, coef):
    """Larger triangles: exact per-row spans (cost ~ covered area + rows).

    For every (triangle, row) the span of covered pixel centres is the interval
    between the crossings of the row's centre line with the triangle's edges. The
    crossing of an edge is computed from its endpoints ordered by (v, u), so two
    triangles sharing an edge compute bit-identical crossings: closed spans then
    leave no gap along shared edges.
    """
    n = len(tri)
    item = torch.repeat_interleave(torch.arange(n), ny)
    first = torch.cumsum(ny, 0) - ny
    dy = torch.arange(len(item)) - first[item]
    row = i0[item] + dy
    vc = row.to(torch.float64) + 0.5
    pt = p[item]  # (R, 3, 2) float64
    xmin = torch.full((len(item),), float("inf"), dtype=torch.float64)
    xmax = torch.full((len(item),), -float("inf"), dtype=torch.float64)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ua, va = pt[:, a, 0], pt[:, a, 1]
        ub, vb = pt[:, b, 0], pt[:, b, 1]
        swap = (va > vb) | ((va == vb) & (ua > ub))
        u0 = torch.where(swap, ub, ua)
        v0 = torch.where(swap, vb, va)
        u1 = torch.where(swap, ua, ub)
        v1 = torch.where(swap, va, vb)
        dv = v1 - v0
        ok = (v0 <= vc) & (vc <= v1) & (dv > 0)
        x = u0 + (vc - v0) * ((u1 - u0) / torch.where(dv > 0, dv, 1.0))
        xmin = torch.where(ok, torch.minimum(xmin, x), xmin)
        xmax = torch.where(ok, torch.maximum(xmax, x), xmax)
    jl = torch.clamp(torch.ceil(xmin - 0.5), min=0.0)
    jr = torch.clamp(torch.floor(xmax - 0.5), max=width - 1.0)
    cnt = torch.clamp(jr - jl + 1.0, min=0.0)
    cnt = torch.nan_to_num(cnt, nan=0.0, posinf=0.0, neginf=0.0).to(torch.int64)
    keep = cnt > 0
    item, row, dy, jl, cnt = item[keep], row[keep], dy[keep], jl[keep], cnt[keep]
    if len(item) == 0:
        return
    c = coef[item].to(torch.float64)
    jli = jl.to(torch.int64)
    # inverse depth at the first pixel of the span, and its step per pixel
    q0 = c[:, 8] + c[:, 7] * dy.to(torch.float64) + c[:, 6] * (jli - j0[item]).to(torch.float64)
    q0 = q0.to(torch.float32)
    dq = c[:, 6].to(torch.float32)
    base = row * width + jli
    rtri = tri[item]
    csum = torch.cumsum(cnt, 0)
    total = int(csum[-1])
    # chunks of whole rows (each row has at most `width` samples)
    starts = [0]
    edge = _CHUNK
    while edge < total:
        s = int(torch.searchsorted(csum, torch.tensor(edge), right=False))
        s = max(s, starts[-1] + 1)
        if s >= len(item):
            break
        starts.append(s)
        edge = int(csum[s - 1]) + _CHUNK
    starts.append(len(item))
    for a, b in zip(starts[:-1], starts[1:]):
        cc = cnt[a:b]
        r = torch.repeat_interleave(torch.arange(a, b), cc)
        k = torch.arange(len(r)) - (csum[a:b] - cc)[r - a] if a == 0 else \
            torch.arange(len(r)) - (csum[a:b] - cc - (csum[a - 1]))[r - a]
        q = q0[r] + dq[r] * k.to(torch.float32)
        q = torch.clamp(q, min=1e-30)
        key = _keys(q, rtri[r])
        buf.scatter_reduce_(0, base[r] + k, key, "amin")


def zbuffer(p: np.ndarray, z: np.ndarray, width: int, height: int, dense_max: int = _DENSE_MAX) -> np.ndarray:
    """Nearest triangle per pixel.

    p: (M, 3, 2) float64 screen coordinates; z: (M, 3) float64 depths (> 0).
    Returns (height, width) int64 triangle indices into the M triangles, -1 empty.
    Triangles whose bounding box side is at most ``dense_max`` pixels use the
    dense bins, the others the scanline path.
    """
    buf = torch.full((height * width,), _EMPTY, dtype=torch.int64)
    if len(p):
        idx, j0, i0, nx, ny, coef = _coefficients(p, z, width, height)
        if len(idx):
            side = np.maximum(nx, ny)
            cls = np.ceil(np.log2(side)).astype(np.int64)
            nclass = int(np.log2(dense_max)) + 1 if dense_max >= 1 else 0
            cls = np.minimum(cls, nclass)
            order = np.argsort(cls, kind="stable")
            bounds = np.searchsorted(cls[order], np.arange(nclass + 2)).tolist()
            t = lambda a: torch.from_numpy(np.ascontiguousarray(a))  # noqa: E731
            for k in range(nclass + 1):
                a, b = bounds[k], bounds[k + 1]
                if b <= a:
                    continue
                sel = order[a:b]
                tri = t(idx[sel].astype(np.int64))
                if k < nclass:
                    _dense_bin(buf, width, 1 << k, tri, t(j0[sel]), t(i0[sel]),
                               t(nx[sel]), t(ny[sel]), t(coef[sel]))
                else:
                    _scanline(buf, width, height, tri, t(p[idx[sel]]), t(j0[sel]), t(i0[sel]),
                              t(ny[sel]), t(coef[sel]))
    out = buf.numpy()
    res = np.full(height * width, -1, dtype=np.int64)
    hit = out != _EMPTY
    res[hit] = out[hit] & 0xFFFFFFFF
    return res.reshape(height, width)
