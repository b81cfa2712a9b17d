"""The KNN table: ``knn/{category}.parquet`` (schema ``knn``, version 1), written by the KNN stage
(:func:`hoi.knn.stage.category_knn`) and read by the flow stage: a category's train items (with flips and
symmetric relabellings) and each item's nearest neighbours.

=====================  ==================  =====================================================================
name                   shape / type        meaning
=====================  ==================  =====================================================================
item                   int                 the row's index
video, frame_id        str, int            the source frame
kind                   str                 ``orig``, ``perm{g}``, ``flip`` or ``flip+perm{g}``
                                           (:func:`hoi.items.augment.augment`)
source_item            int                 the index of the source frame among the train items
x25d                   (n + 1, 3) float32  the (relabelled / mirrored) 2.5D item
neighbours             (k,) int            the rows of the item's neighbours, nearest first (-1: none)
distances              (k,) float          their ray distances, metres (NaN where there is no neighbour)
=====================  ==================  =====================================================================

Metadata: ``category``, ``mode`` (``paper``, ``plain`` or ``gt``), ``k``, ``settings`` (the KNN settings),
``update_rate`` (the search's per-iteration update rates) and ``keypoint_names``.
"""

from __future__ import annotations

from hoi.io import read_table

SCHEMA, VERSION = "knn", 1


def read_knn(path) -> tuple[dict, dict]:
    """The KNN table's columns and metadata."""
    return read_table(path, SCHEMA, VERSION)
