"""The prior stage of the DAG (the paper's "Prior Learning with Normalizing Flow"): a category's train items, their
neighbours (the KNN table, or virtual views of the true layouts), the flow trained on them and saved,
``flow/{category}.pt`` (:func:`hoi.prior.stage.category_flow`). The model it trains is :mod:`hoi.flow`'s; its
settings are :mod:`hoi.settings.flow`'s.
"""
