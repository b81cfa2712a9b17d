"""The tables and codecs every stage reads or writes: the input contract (manifest, detections, truth, with the
truth's readers), the annotation, KNN and fit tables, and the mask and correspondence-map codecs. At the bottom of
the library: it imports only :mod:`hoi.io` and is torch-free; the producers (:mod:`hoi.synth`, :mod:`hoi.data`,
:mod:`hoi.data.coco`) and the stages stand above it. The documentation of every table, with a worked example, is
``docs/data.md``."""

from hoi.tables import annotations, detections, fits, knn, truth
from hoi.tables.correspondence import decode_correspondence, encode_correspondence
from hoi.tables.manifest import Manifest, VideoEntry, merge_manifests, read_manifest, write_manifest
from hoi.tables.masks import pack_mask, unpack_mask
from hoi.tables.select import (
    by_video,
    concat_columns,
    gather_rows,
    read_concat,
    read_videos,
    select_rows,
    take_rows,
    video_of_table,
    video_tables,
)

__all__ = [
    "Manifest",
    "VideoEntry",
    "annotations",
    "by_video",
    "concat_columns",
    "decode_correspondence",
    "detections",
    "encode_correspondence",
    "fits",
    "gather_rows",
    "knn",
    "pack_mask",
    "read_concat",
    "read_manifest",
    "read_videos",
    "select_rows",
    "take_rows",
    "truth",
    "unpack_mask",
    "video_of_table",
    "video_tables",
    "merge_manifests",
    "write_manifest",
]
