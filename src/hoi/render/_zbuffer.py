"""Scanline z-buffer: the per-triangle setup, the rows and the samples in numba kernels (the default backend).

Input: triangles already clipped against the near plane, as screen coordinates
and camera-frame depths. Output: for every pixel the index of the nearest
triangle covering its centre. There is no Python loop over pixels or triangles;
the only loop is over blocks of ``_TRI_BLOCK`` triangles; step 1 runs in
:func:`_triangle_rows` (with the roundings of the numpy expressions it replaced, 5-10x
less time a call on random scenes of 300 and 3,000 triangles), steps 2 and 3 in :func:`_scan`, which makes
no temporaries.

1. Per triangle (float64): sort the vertices by ``(v, u)`` into A, B, C (top to
   bottom), keep the rows ``i`` whose centre line ``v = i + 0.5`` lies in
   ``[v_A, v_C]``, and write the inverse depth ``1/z`` (affine in screen space)
   as ``q(u, v) = q_A + a (u - u_A) + b (v - v_A)``.
2. Per (triangle, row): the covered pixel centres form the closed interval
   between the crossing of the long edge A-C and that of A-B (above ``v_B``) or
   B-C (below). An edge's crossing is always computed from its endpoints in
   ``(v, u)`` order, so two triangles sharing an edge compute bit-identical
   crossings: closed spans leave no gap along shared edges, and a centre exactly
   on a shared edge is covered by both (the depth test decides).
3. Per sample (pixel of a span): pack ``(depth rank, triangle index)`` into one
   int64 key, the rank being derived from the float32 bits of ``q`` (larger
   ``q`` = nearer = smaller key), and keep the minimum per pixel. Exact ties go
   to the lower triangle index, so the result is deterministic (and independent
   of the order of the samples).

The cost is proportional to the number of triangles, rows and covered samples,
not to bounding-box areas, so long thin triangles (CAD meshes, capsules) and
huge ones (close-ups) cost no more than their rows and pixels.

numpy and numba rather than torch: they run single-threaded, and torch's intra-op thread
pool was measured to slow down by up to 10x when the cores are shared (parallel
Snakemake jobs), for no gain at these array sizes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_TRI_BLOCK = 4096  # triangles per block
_EMPTY = np.iinfo(np.int64).max
_INF_BITS = 0x7F800000  # float32 +inf bit pattern

# columns of the per-triangle table
_VA, _UA, _SAC, _VB, _UB, _SAB, _SBC, _QA, _DQU, _DQV, _I0, _TRI = range(12)
_NCOL = 12


@njit(cache=True, error_model="numpy")
def _nan_min(a, b):
    """``np.minimum`` of two floats: NaN if either is, else the smaller, ``b`` where they are equal (as numpy
    gives ``np.minimum(0.0, -0.0) == -0.0``)."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a < b else b


@njit(cache=True, error_model="numpy")
def _nan_max(a, b):
    """``np.maximum`` of two floats, as :func:`_nan_min` (``np.maximum(-0.0, 0.0) == 0.0``)."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a > b else b


@njit(cache=True, error_model="numpy")
def _slope(u0, v0, u1, v1):
    dv = v1 - v0
    return (u1 - u0) / dv if dv > 0 else 0.0


@njit(cache=True, error_model="numpy")
def _triangle_rows(u, v, z, width, height):
    """Step 1 for the triangles ``u, v, z (3, M)`` float64 (C-contiguous): the ``(_NCOL, n)`` table of the ``n``
    triangles that may cover a pixel centre (in their order) and their rows ``(n,)`` int64.

    Every value is rounded after each operation as the vectorised numpy expressions it replaced
    (``tests/test_render.py`` keeps them as its reference): the inverse depths ``q = 1 / z``, the edges
    ``e = p_k - p_0``, ``area2 = e1u e2v - e1v e2u``, the row range ``ceil(v_min - 0.5) .. floor(v_max - 0.5)``
    clamped to the image, the test ``|area2| > 1e-12 scale^2`` (``scale`` the edges' L1 sum), the vertices sorted
    by ``(v, u)`` with the same three compare-and-swaps, the edge slopes (0 for a flat edge), and
    ``dq/du = (e1q e2v - e1v e2q) / area2``, ``dq/dv = (e1u e2q - e1q e2u) / area2``,
    ``q_A = q_0 + dq/du (u_A - u_0) + dq/dv (v_A - v_0)``.
    """
    m = u.shape[1]
    tab = np.empty((_NCOL, m), dtype=np.float64)  # the kept triangles first, cut to their number at the end
    ny = np.empty(m, dtype=np.int64)
    k = 0
    for t in range(m):
        u0, u1, u2 = u[0, t], u[1, t], u[2, t]
        v0, v1, v2 = v[0, t], v[1, t], v[2, t]
        e1u, e1v = u1 - u0, v1 - v0
        e2u, e2v = u2 - u0, v2 - v0
        area2 = e1u * e2v - e1v * e2u
        umin = _nan_min(_nan_min(u0, u1), u2)
        umax = _nan_max(_nan_max(u0, u1), u2)
        vmin = _nan_min(_nan_min(v0, v1), v2)
        vmax = _nan_max(_nan_max(v0, v1), v2)
        i0 = _nan_max(np.ceil(vmin - 0.5), 0.0)
        i1 = _nan_min(np.floor(vmax - 0.5), height - 1.0)
        scale = abs(e1u) + abs(e1v) + abs(e2u) + abs(e2v)
        if not (i1 >= i0 and umax >= 0.5 and umin <= width - 0.5 and abs(area2) > 1e-12 * scale * scale):
            continue
        q0 = 1.0 / z[0, t]
        e1q, e2q = 1.0 / z[1, t] - q0, 1.0 / z[2, t] - q0
        # the sorting network on (v, u): A, B, C top to bottom
        ua, va, ub, vb, uc, vc = u0, v0, u1, v1, u2, v2
        if vb < va or (vb == va and ub < ua):
            ua, va, ub, vb = ub, vb, ua, va
        if vc < vb or (vc == vb and uc < ub):
            ub, vb, uc, vc = uc, vc, ub, vb
        if vb < va or (vb == va and ub < ua):
            ua, va, ub, vb = ub, vb, ua, va
        inv = 1.0 / area2
        dqu = (e1q * e2v - e1v * e2q) * inv
        dqv = (e1u * e2q - e1q * e2u) * inv
        tab[_VA, k] = va
        tab[_UA, k] = ua
        tab[_SAC, k] = _slope(ua, va, uc, vc)
        tab[_VB, k] = vb
        tab[_UB, k] = ub
        tab[_SAB, k] = _slope(ua, va, ub, vb)
        tab[_SBC, k] = _slope(ub, vb, uc, vc)
        tab[_QA, k] = q0 + dqu * (ua - u0) + dqv * (va - v0)
        tab[_DQU, k] = dqu
        tab[_DQV, k] = dqv
        tab[_I0, k] = i0
        tab[_TRI, k] = t
        ny[k] = np.int64(i1 - i0 + 1.0)
        k += 1
    return np.ascontiguousarray(tab[:, :k]), ny[:k].copy()


def _triangle_table(u: np.ndarray, v: np.ndarray, z: np.ndarray, width: int, height: int):
    """Per-triangle table for the rows pass.

    u, v, z: (3, M) float64 screen coordinates and depths of the vertices.
    Returns the (_NCOL, n) float64 table of the triangles that may cover a pixel
    centre, the total number of rows and the rows per triangle (n,) int64.
    """
    c = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731 - one signature for the kernel
    tab, ny = _triangle_rows(c(u), c(v), c(z), int(width), int(height))
    return tab, int(ny.sum()), ny


@njit(cache=True, error_model="numpy")
def _scan(tab, ny, width, buf):
    """Steps 2 and 3 for the triangles of ``tab (_NCOL, n)`` (``ny (n,)`` rows each): per (triangle, row) the
    covered span, then per sample its key, kept if below ``buf (H * W,)`` int64 at the pixel (in place).

    Every value is rounded after each operation as in the elementwise numpy expressions it replaces (the
    span ends ``xl = u_A + (v - v_A) s_AC`` and the A-B / B-C crossing, ``j_l = max(ceil(min(xl, xs) - 0.5),
    0)``, ``j_r = min(floor(max(xl, xs) - 0.5), W - 1)``, ``q_0 = q_A + dq_u (j_l + 0.5 - u_A) + dq_v (v - v_A)``,
    ``q = q_0 + dq_u k``; NaNs propagate through min / max and a NaN span is empty), and the per-pixel minimum
    key does not depend on the order of the samples.
    """
    wf = np.float64(width)
    bits = np.empty(1, dtype=np.float32)
    ibits = bits.view(np.int32)
    q_floor = np.float32(1e-30)
    for ti in range(tab.shape[1]):
        va, ua, sac = tab[_VA, ti], tab[_UA, ti], tab[_SAC, ti]
        vb, ub, sab, sbc = tab[_VB, ti], tab[_UB, ti], tab[_SAB, ti], tab[_SBC, ti]
        qa, dqu, dqv, i0 = tab[_QA, ti], tab[_DQU, ti], tab[_DQV, ti], tab[_I0, ti]
        tri = np.int64(tab[_TRI, ti])
        for dy in range(ny[ti]):
            vc = i0 + np.float64(dy) + 0.5
            dva = vc - va
            xl = ua + dva * sac
            xs = ua + dva * sab if vc < vb else ub + (vc - vb) * sbc
            if xl != xl or xs != xs:
                continue  # NaN crossing: no samples
            xmin = min(xl, xs)
            xmax = max(xl, xs)
            jl = max(np.ceil(xmin - 0.5), 0.0)
            jr = min(np.floor(xmax - 0.5), wf - 1.0)
            c = min(max(jr - jl + 1.0, 0.0), wf)
            cnt = np.int64(c)
            if cnt == 0:
                continue
            jl = min(jl, wf - 1.0)
            q0 = qa + dqu * (jl + 0.5 - ua) + dqv * dva
            base = np.int64((vc - 0.5) * wf + jl)
            for k in range(cnt):
                q = np.float32(q0 + dqu * np.float64(k))
                if q < q_floor:
                    q = q_floor
                bits[0] = q
                key = ((_INF_BITS - np.int64(ibits[0])) << 32) | tri
                pix = base + k
                if key < buf[pix]:
                    buf[pix] = key


def zbuffer(u: np.ndarray, v: np.ndarray, z: np.ndarray, width: int, height: int):
    """Nearest triangle per pixel.

    u, v, z: (3, M) float64 screen coordinates and depths (> 0) of the vertices of
    M triangles. Returns (pixels, triangles): the flat indices ``i * width + j`` of
    the covered pixels (ascending) and the index of the nearest triangle of each.
    """
    buf = np.full(height * width, _EMPTY, dtype=np.int64)
    m = u.shape[1]
    # blocks of triangles keep the temporaries small (cache-resident, and below
    # the sizes at which malloc hands memory back to the OS between calls)
    for a0 in range(0, m, _TRI_BLOCK):
        a1 = min(m, a0 + _TRI_BLOCK)
        tab, nrows, ny = _triangle_table(u[:, a0:a1], v[:, a0:a1], z[:, a0:a1], width, height)
        if nrows == 0:
            continue
        tab[_TRI] += a0
        _scan(tab, ny, width, buf)
    pix = np.flatnonzero(buf != _EMPTY)
    return pix, buf[pix] & 0xFFFFFFFF
