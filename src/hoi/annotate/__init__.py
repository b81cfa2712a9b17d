"""The annotation stage, step by step (each a function a test can call alone):

1. :func:`~hoi.annotate.interaction.interaction_filter` — person/object box IoU;
2. :func:`~hoi.annotate.body_fit.refit_body` — the body estimate refit to the 2D keypoints (or
   :func:`~hoi.annotate.body_fit.refit_bodies`, several videos in one batch, bit for bit the same fits: the
   category's job batches them);
3. :func:`~hoi.objpose.clicks.solve_object_poses` — object 6D pose from part-labelled clicks;
4. :func:`~hoi.annotate.pipeline.annotate_video` — all of it for one video, with the 2D human-object keypoints
   and their 2.5D items (table layout in :mod:`hoi.tables.annotations`); split at the refit into
   :func:`~hoi.annotate.pipeline.prepare_video` and :func:`~hoi.annotate.pipeline.finish_video` so that the
   category's job (:mod:`hoi.annotate.stage`) can refit several videos at once.
"""
