"""Review tools: Label Studio tasks, exports and its REST API (a server of its own environment).

- :mod:`hoi.review.tasks`: server-free conversion between hoi's review records (:class:`~hoi.review.tasks.ReviewItem`,
  :class:`~hoi.review.tasks.ReviewAnswer`; clicks ``(M, 3)`` rows ``[u, v, part]`` in pixels) and Label Studio's
  import/export JSON and labelling config (stdlib and numpy only);
- :mod:`hoi.review.labelstudio`: a REST client of a Label Studio server (``requests``, imported lazily); the server
  itself runs from ``.venv-ls`` (``labelstudio.lock``; ``make test-labelstudio`` builds it and runs a round).
"""
