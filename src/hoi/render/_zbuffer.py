"""Scanline z-buffer: the per-triangle setup vectorised in numpy, the rows and samples in a numba kernel
(the default backend).

Input: triangles already clipped against the near plane, as screen coordinates
and camera-frame depths. Output: for every pixel the index of the nearest
triangle covering its centre. There is no Python loop over pixels or triangles;
the only loop is over blocks of ``_TRI_BLOCK`` triangles (step 1, which keeps the
temporaries small and cache-resident); steps 2 and 3 run in :func:`_scan`, which
makes no temporaries.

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


def _sort_vertices(u: np.ndarray, v: np.ndarray):
    """Sort the 3 vertices of each triangle by (v, u): a 3-element sorting network."""
    cols = [(u[0], v[0]), (u[1], v[1]), (u[2], v[2])]

    def cswap(i, j):
        (ui, vi), (uj, vj) = cols[i], cols[j]
        s = (vi > vj) | ((vi == vj) & (ui > uj))
        cols[i] = (np.where(s, uj, ui), np.where(s, vj, vi))
        cols[j] = (np.where(s, ui, uj), np.where(s, vi, vj))

    cswap(0, 1)
    cswap(1, 2)
    cswap(0, 1)
    return cols


def _slope(u0, v0, u1, v1):
    dv = v1 - v0
    ok = dv > 0
    return np.where(ok, (u1 - u0) / np.where(ok, dv, 1.0), 0.0)


def _triangle_table(u: np.ndarray, v: np.ndarray, z: np.ndarray, width: int, height: int):
    """Per-triangle table for the rows pass.

    u, v, z: (3, M) float64 screen coordinates and depths of the vertices.
    Returns the (_NCOL, n) float64 table of the triangles that may cover a pixel
    centre, the total number of rows and the rows per triangle (n,) int64.
    """
    q = 1.0 / z
    # gradient of the affine q(u, v) through the three vertices
    e1u, e1v, e1q = u[1] - u[0], v[1] - v[0], q[1] - q[0]
    e2u, e2v, e2q = u[2] - u[0], v[2] - v[0], q[2] - q[0]
    area2 = e1u * e2v - e1v * e2u
    umin = np.minimum(np.minimum(u[0], u[1]), u[2])
    umax = np.maximum(np.maximum(u[0], u[1]), u[2])
    vmin = np.minimum(np.minimum(v[0], v[1]), v[2])
    vmax = np.maximum(np.maximum(v[0], v[1]), v[2])
    i0 = np.maximum(np.ceil(vmin - 0.5), 0.0)
    i1 = np.minimum(np.floor(vmax - 0.5), height - 1.0)
    scale = np.abs(e1u) + np.abs(e1v) + np.abs(e2u) + np.abs(e2v)
    keep = (i1 >= i0) & (umax >= 0.5) & (umin <= width - 0.5) & (np.abs(area2) > 1e-12 * scale * scale)
    idx = np.flatnonzero(keep)
    n = len(idx)
    tab = np.empty((_NCOL, n), dtype=np.float64)  # column-major: contiguous gathers
    if n == 0:
        return tab, 0, np.zeros(0, dtype=np.int64)
    if n < len(keep):
        u, v, q = u[:, idx], v[:, idx], q[:, idx]
        e1u, e1v, e1q, e2u, e2v, e2q, area2, i0, i1 = (a[idx] for a in (e1u, e1v, e1q, e2u, e2v, e2q, area2, i0, i1))
    (ua, va), (ub, vb), (uc, vc) = _sort_vertices(u, v)
    tab[_VA] = va
    tab[_UA] = ua
    tab[_SAC] = _slope(ua, va, uc, vc)
    tab[_VB] = vb
    tab[_UB] = ub
    tab[_SAB] = _slope(ua, va, ub, vb)
    tab[_SBC] = _slope(ub, vb, uc, vc)
    inv = 1.0 / area2
    dqu = (e1q * e2v - e1v * e2q) * inv
    dqv = (e1u * e2q - e1q * e2u) * inv
    # q at the sorted vertex A (q is affine: q(A) = q0 + dqu (uA - u0) + dqv (vA - v0))
    tab[_QA] = q[0] + dqu * (ua - u[0]) + dqv * (va - v[0])
    tab[_DQU] = dqu
    tab[_DQV] = dqv
    tab[_I0] = i0
    tab[_TRI] = idx
    ny = (i1 - i0 + 1.0).astype(np.int64)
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
