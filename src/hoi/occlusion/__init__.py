"""Occlusion maps and mean occlusion maps (paper: "Contact Loss"; supplementary "Mean Occlusion Map").

The contact map between a person and an object is approximated by where they occlude each other in the
image. For every annotated frame we compute a binary *occlusion map* per vertex of the fitted body
(``c_h``) and of the fitted object (``c_o``); their per-category averages over the training frames are the
*mean occlusion maps* ``c̄_h, c̄_o``; at fitting time the contact candidates of a test frame are
``C = {i | c_i * c̄_i > eta}`` with weights ``c_i * c̄_i``.

Rules of :func:`occlusion_bits` (our precise reading of the supplementary text)
-------------------------------------------------------------------------------
1. **Silhouettes are amodal and rendered.** The fitted body and the fitted object are rasterised
   *separately* (:func:`hoi.render.rasterize`, OpenCV pinhole, pixel centres at ``+0.5``), so each
   silhouette is the mesh's full projection, not cut by the other mesh. The **occlusion region** is the set
   of pixels covered by both silhouettes. (The observed masks play no part in the region.)
2. **A vertex's pixel** is ``(floor(v), floor(u))`` of its projection ``u = fx X/Z + cx, v = fy Y/Z + cy``.
   Vertices with ``Z < near`` or projecting outside ``[0, width) x [0, height)`` are **never occluded**
   (their bit is 0). A vertex is *in the occlusion region* when its pixel is.
3. **Front or back surface.** "Front" = close to the image plane = the vertex is visible in its *own*
   mesh's render (the other mesh is ignored: it is what may occlude it). Default ``visibility="pixel"``:
   front iff ``Z <= D_self(pixel) + depth_tol``, with ``D_self`` the depth of the mesh rendered alone at the
   vertex's pixel centre and ``depth_tol = 0.01`` m; otherwise back (the mesh itself hides the vertex there).
   A vertex whose pixel centre misses its own silhouette counts as front (nothing of its mesh is in front
   of it), but then it is not in the occlusion region either. ``visibility="ray"`` instead casts the exact
   ray from the camera to the vertex (Embree): front iff no face of the same mesh crosses it at a depth
   below ``Z - depth_tol`` (independent of the pixel grid; slower, see benchmarks/bench_occlusion.py).
4. **Bits.** For the body with the observed person mask ``P`` at the vertex's pixel:
   ``c_h = in_region and ((front and P == 0) or (back and P == 1))`` — a front vertex inside the region
   that the person mask does not show is hidden by the object; a back vertex inside the region where the
   person *is* seen means the body is in front of the object there, i.e. its back side faces the object.
   The object uses the object mask the same way. Equivalently ``bit = in_region and (front != mask)``.
   Masks are the modal (visible) detector masks of the image, at the render's resolution.

Files
-----
* ``occlusion/{category}/{video}.parquet`` — schema ``"occlusion"`` version 1, one row per frame: ``video``,
  ``frame_id``, ``body_bits`` and ``object_bits`` (packed with :func:`hoi.tables.pack_mask`, ``(V + 7) // 8``
  bytes), ``n_body_occluded``, ``n_object_occluded``; metadata ``num_body_vertices``,
  ``num_object_vertices``, ``category`` and the settings (``depth_tol``, ``visibility``, ``near``).
  :func:`write_occlusion_table` / :func:`read_occlusion_table`.
* ``occlusion/{category}.mean.npz`` — ``np.savez`` arrays ``body``, ``object`` (float64 in [0, 1]),
  ``n_frames``, ``category``, ``schema``, ``version`` (no pickles). :func:`save_mean_occlusion` /
  :func:`load_mean_occlusion`.
* The figure ``mean_occlusion_figure`` (white -> red heat on the body and the object, two views each).

API
---
``occlusion_bits(body_verts_cam, body_faces, obj_verts_cam, obj_faces, K, width, height, person_mask,
object_mask, *, depth_tol=0.01, visibility="pixel", near=1e-3, backend="auto") -> (body_bits, obj_bits)``
``occlusion_detail(...)`` -> :class:`OcclusionDetail` (the same plus silhouettes, depths, front flags, pixels)
``occlusion_for_frames(body_verts, body_faces, obj_verts, obj_faces, K, width, height, person_masks,
object_masks, *, cam_R=None, cam_T=None, ...)`` -> :class:`FrameOcclusion` (packed bits per frame)
``write_occlusion_table(path, video, frame_ids, occ, category)``; ``read_occlusion_table(path, category=None)``
-> :class:`OcclusionTable`
``mean_occlusion(tables, *, allow_empty=False)`` -> :class:`MeanOcclusion`; ``save_mean_occlusion``,
``load_mean_occlusion``
``mean_occlusion_figure(mean, body_vertices, body_faces, obj_vertices, obj_faces)`` -> RGB image;
``write_mean_occlusion_figure(path, ...)``
``contact_candidates(frame_bits, mean_map, eta)`` -> ``(indices, weights)``
"""

from .bits import DEFAULT_DEPTH_TOL, VISIBILITY_MODES, MeshOcclusion, OcclusionDetail, occlusion_bits, occlusion_detail
from .contact import contact_candidates
from .figure import mean_occlusion_figure, write_mean_occlusion_figure
from .mean import MEAN_SCHEMA, MEAN_VERSION, MeanOcclusion, load_mean_occlusion, mean_occlusion, save_mean_occlusion
from .video import (
    SCHEMA,
    VERSION,
    FrameOcclusion,
    OcclusionTable,
    occlusion_for_frames,
    pack_bits,
    read_occlusion_table,
    unpack_bits,
    write_occlusion_table,
)

__all__ = [
    "DEFAULT_DEPTH_TOL",
    "MEAN_SCHEMA",
    "MEAN_VERSION",
    "SCHEMA",
    "VERSION",
    "VISIBILITY_MODES",
    "FrameOcclusion",
    "MeanOcclusion",
    "MeshOcclusion",
    "OcclusionDetail",
    "OcclusionTable",
    "contact_candidates",
    "load_mean_occlusion",
    "mean_occlusion",
    "mean_occlusion_figure",
    "occlusion_bits",
    "occlusion_detail",
    "occlusion_for_frames",
    "pack_bits",
    "read_occlusion_table",
    "save_mean_occlusion",
    "unpack_bits",
    "write_mean_occlusion_figure",
    "write_occlusion_table",
]
