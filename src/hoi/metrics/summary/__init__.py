"""The paper's result tables from the per-(method, category) metric JSON records, one module per report.

- :mod:`~hoi.metrics.summary.records`: the record format (``metrics/{method}/{category}.json``), its checks, reading;
- :mod:`~hoi.metrics.summary.comparison`: ``metrics/summary.{csv,md}``: the CSV table, the main comparison and the
  per-category table, with the ablations' sections;
- :mod:`~hoi.metrics.summary.ablations`: the loss, virtual-camera and supervision ablations;
- :mod:`~hoi.metrics.summary.prior_diagnosis`: the prior diagnosis: oracle ladder, flow measures, reference rungs;
- :mod:`~hoi.metrics.summary.data_scale`: the data-scale table and figure;
- :mod:`~hoi.metrics.summary.behave`: the BEHAVE table;
- :mod:`~hoi.metrics.summary.unseen`: the unseen-interaction probe's table (from the per-frame errors; imported
  where it is used, as it builds on :mod:`hoi.metrics.evidence`);
- :mod:`~hoi.metrics.summary.methods` and :mod:`~hoi.metrics.summary.markdown`: what those share (the per-method
  view of the records and the row selection; Markdown tables and number formats).

Every table reads the records' headline means, over the ordinary test frames (a record's ``unseen_metrics``, the
unseen-interaction probe's frames, are in the probe's table only). Method means are unweighted means over the
categories the method has records for (the paper's per-category tables average categories the same way). Tables
select rows by *settings*, never by method name:

- main comparison: every ``interaction == "phosa"`` method and every *full* method (``interaction ==
  "wildhoi"``, ``lambda_prior > 0``, ``lambda_contact > 0`` and the reference ``virtual_cameras`` and
  ``flow_supervision``); WildHOI-protocol columns, a BEHAVE-protocol table, and a per-category translation table of
  every method (methods as rows, categories as columns, as the paper's supplementary per-category table);
- loss ablation: wildhoi methods at the reference ``m`` and supervision (``reference``: the config's; the paper's
  ``m = 8``, 2d-knn by default), rows by (prior on/off, contact on/off);
- virtual cameras: wildhoi methods with prior and contact on, 2d-knn, sorted by ``m``;
- supervision: wildhoi methods with prior and contact on, the reference ``m``, ordered 3d, 2d-gt, 2d-knn.

Every table starts with an ``init`` row: the initial estimate's means (all methods share the init; per category
the record of the alphabetically first method is used), over the categories the table's rows cover.
"""

from hoi.settings.fit import SETTING_KEYS

from .ablations import PAPER_LOSS_ABLATION, PAPER_VIRTUAL_CAMERAS, loss_ordering
from .behave import PAPER_BEHAVE, behave_markdown
from .comparison import summary_markdown, summary_table, test_frames_note, write_summary
from .data_scale import data_scale_figure, data_scale_markdown
from .methods import PAPER_REFERENCE, SUPERVISION_LABELS
from .prior_diagnosis import prior_diagnosis_markdown, references_markdown
from .records import MEAN, read_metric_records, validate_record

__all__ = [
    "MEAN",
    "PAPER_BEHAVE",
    "PAPER_LOSS_ABLATION",
    "PAPER_REFERENCE",
    "PAPER_VIRTUAL_CAMERAS",
    "SETTING_KEYS",
    "SUPERVISION_LABELS",
    "behave_markdown",
    "data_scale_figure",
    "data_scale_markdown",
    "loss_ordering",
    "prior_diagnosis_markdown",
    "read_metric_records",
    "references_markdown",
    "summary_markdown",
    "summary_table",
    "test_frames_note",
    "validate_record",
    "write_summary",
]
