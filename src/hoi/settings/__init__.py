"""Typed, torch-free settings of the stages and the rules derived from them (the workflow reads them while it
parses the rules; the stages and the tables call them, so each rule is written once).

- :mod:`hoi.settings.run`: :class:`~hoi.settings.run.RunSettings`, a run's settings built once from the validated
  config: ``knn``, ``flow`` and ``fit`` jobs (:class:`~hoi.settings.run.KnnJob`, :class:`~hoi.settings.run.FlowJob`,
  :class:`~hoi.settings.run.FitJob`), each with ``needs()``, the tables it reads.
- :mod:`hoi.settings.fit`: :class:`~hoi.settings.fit.FitSettings`, ``uses_prior``, ``uses_contact``, ``fit_needs``,
  ``table_settings``, ``rung_label``.
- :mod:`hoi.settings.flow`: supervisions, variants, ``supervision_needs``, ``split_settings``.
- :mod:`hoi.settings.knn`: the oracle groupings' variants, ``knn_settings``, ``knn_needs``.
- :mod:`hoi.settings.tuning`: one tuning budget per method (``fit.tuning``): the weights a grid may set, the grids'
  checks, a method's choice merged into a job's settings (``tuned_settings``).
"""
