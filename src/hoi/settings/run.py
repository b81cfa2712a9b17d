"""The stages' settings of one run, typed and torch-free: built once from the validated config, each job's settings
with the category's entry and the variant or method merged, and what the job reads (``needs()``).

The workflow builds one :class:`RunSettings` and turns each ``needs()`` into paths; the rules it derives (whether a
method uses the prior, the flow a method's prior uses, a metric record's table settings, a rung's label) are the
library's (:mod:`hoi.settings.fit`, :mod:`hoi.settings.flow`, :mod:`hoi.settings.knn`), called here, never restated.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hoi.config import deep_merge, stage_settings
from hoi.settings.fit import fit_needs, rung_label, table_settings, uses_prior
from hoi.settings.flow import supervision_needs, variant_settings
from hoi.settings.knn import knn_needs, knn_settings
from hoi.settings.tuning import check_budget, check_grid


@dataclass(frozen=True)
class KnnJob:
    """A KNN grouping's settings: ``knn/{category}.parquet`` (``variant`` None) or ``knn/{variant}/...``."""

    category: str
    variant: str | None
    settings: dict[str, Any]

    def needs(self) -> dict[str, bool]:
        """``{"truth": bool}``: whether the job reads the train videos' truth (:func:`~hoi.settings.knn.knn_needs`)."""
        return knn_needs(self.settings)


@dataclass(frozen=True)
class FlowJob:
    """A flow's settings: ``flow/{category}.pt`` (``variant`` None) or ``flow/{variant}/{category}.pt``."""

    category: str
    variant: str | None
    settings: dict[str, Any]

    @property
    def supervision(self) -> str:
        return self.settings["supervision"]

    def needs(self) -> dict[str, Any]:
        """``{"knn": None | "gt" | "oracle", "truth": [reasons]}``: the KNN grouping it trains on besides the
        default, and why it reads the train videos' truth (:func:`~hoi.settings.flow.supervision_needs`)."""
        return supervision_needs(self.settings)


@dataclass(frozen=True)
class FitJob:
    """A method's fit of a category: ``fit.defaults``, the category's entry, then the method's; ``flow`` the flow
    its prior uses (its ``settings["flow"]``: a flow variant's name, or None for the default flow)."""

    method: str
    category: str
    settings: dict[str, Any]
    flow: FlowJob

    @property
    def params(self) -> dict[str, Any]:
        """The fit job's settings (without the flow's name: the flow is an input)."""
        return {k: v for k, v in self.settings.items() if k != "flow"}

    @property
    def uses_prior(self) -> bool:
        return uses_prior(self.settings)

    def needs(self) -> dict[str, bool]:
        """``{"flow", "frames", "mean", "truth": bool}`` besides the test videos' annotations and detections
        (:func:`~hoi.settings.fit.fit_needs`)."""
        return fit_needs(self.settings, self.flow.settings)

    def table_settings(self, train_videos: int | None = None) -> dict[str, Any]:
        """What the tables select the job's metric record by (:func:`~hoi.settings.fit.table_settings`)."""
        return table_settings(self.settings, self.flow.supervision, train_videos)


@dataclass
class RunSettings:
    """Every stage's settings of one validated config (:func:`hoi.config.validate_config`), built once.

    Raises (at construction) ValueError for a method named ``init`` (``metrics/init/`` holds the initial estimate)
    or a ``fit.run`` / ``fit.ablations`` entry that ``fit.methods`` does not define; each job's settings raise on
    an unknown variant or supervision when asked for.
    """

    config: Mapping[str, Any]
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        fit = self.config["fit"]
        if "init" in fit["methods"]:
            raise ValueError(
                "config: fit.methods may not name a method 'init' (metrics/init/ holds the initial estimate)"
            )
        named = fit["run"] + fit.get("validation", []) + [m for ms in fit["ablations"].values() for m in ms]
        if unknown := sorted({m for m in named if m not in fit["methods"]}):
            raise ValueError(
                f"config: fit.run / fit.validation / fit.ablations name methods not in fit.methods: {unknown}"
            )
        if self.tuning_enabled:
            grids = fit["tuning"]["grids"]
            if unknown := sorted(m for m in grids if m not in fit["methods"]):
                raise ValueError(f"config: fit.tuning.grids name methods not in fit.methods: {unknown}")
            check_budget(grids)
            for m, grid in grids.items():
                for c in self.config["categories"]:
                    check_grid(m, self.fit(m, c).settings, grid)

    def _cached(self, key: tuple, build):
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    def stage(self, stage: str, category: str) -> dict[str, Any]:
        """A stage's section for one category: its defaults with the category's overrides (a job's params). With
        ``data.object_annotation: loop`` the annotation takes the loop's object poses as given
        (``object_pose: given``) instead of solving the producer's clicks."""
        settings = stage_settings(self.config, stage, category)
        if stage == "annotate":
            settings = {**settings, "object_pose": "given" if self.object_annotation == "loop" else "clicks"}
            if settings["object_pose"] == "clicks":  # what the clicks are (hoi.objpose.protocol)
                settings["clicks"] = dict(self.config["clicks"])
        return settings

    @property
    def object_annotation(self) -> str:
        """``clicks`` (the producer's) or ``loop`` (the human-in-the-loop annotation's)."""
        return self.config.get("data", {}).get("object_annotation", "clicks")

    def loop(self, category: str) -> dict[str, Any]:
        """The loop stage's settings (:class:`hoi.loop.stage.LoopSettings` fields): ``config["loop"]`` without
        who answers (the annotator's), with the annotation camera's field of view, and the model's crop size for
        both its training and its prediction."""
        c = self.config["loop"]
        keys = (
            "seed_fraction",
            "review_share",
            "max_rounds",
            "stop_flagged_share",
            "test_maps",
            "solver",
            "train_on_accepted",
        )
        crop = c["train"]["crop_size"]
        return {
            **{k: c[k] for k in keys},
            "fov_deg": self.stage("annotate", category)["fov_deg"],
            "clicks": dict(self.config["clicks"]),
            "train": dict(c["train"]),
            "predict": {**c["predict"], "crop_size": crop},
        }

    def knn(self, category: str, variant: str | None = None) -> KnnJob:
        return self._cached(
            ("knn", category, variant), lambda: KnnJob(category, variant, knn_settings(self.config, category, variant))
        )

    def flow(self, category: str, variant: str | None = None) -> FlowJob:
        return self._cached(
            ("flow", category, variant),
            lambda: FlowJob(category, variant, variant_settings(self.config, category, variant)),
        )

    def fit(self, method: str, category: str) -> FitJob:
        def build() -> FitJob:
            settings = deep_merge(self.stage("fit", category), self.config["fit"]["methods"][method])
            return FitJob(method, category, settings, self.flow(category, settings["flow"]))

        if method not in self.config["fit"]["methods"]:
            raise ValueError(
                f"config: no fit method {method!r} in fit.methods: {sorted(self.config['fit']['methods'])}"
            )
        return self._cached(("fit", method, category), build)

    @property
    def tuning_enabled(self) -> bool:
        """Whether the tuned methods fit with their choice on held-out train videos (``fit.tuning.enabled``)."""
        return bool(self.config["fit"].get("tuning", {}).get("enabled", False))

    def tuned_methods(self, methods: list[str] | None = None) -> list[str]:
        """The methods with a grid (``fit.tuning.grids``; of ``methods`` only, in their order, where given), with
        tuning on; none with it off."""
        if not self.tuning_enabled:
            return []
        grids = self.config["fit"]["tuning"]["grids"]
        return [m for m in (grids if methods is None else methods) if m in grids]

    def tuning_grid(self, method: str) -> list[dict[str, float]]:
        """A tuned method's settings to try, in order (a setting's index is its place here)."""
        if method not in self.tuned_methods():
            raise ValueError(f"config: method {method!r} has no grid in fit.tuning.grids (or tuning is off)")
        return [dict(s) for s in self.config["fit"]["tuning"]["grids"][method]]

    def tuning_fit(self, method: str, index: int, category: str) -> FitJob:
        """A tuning fit's job: the method's fit of the category with setting ``index`` of its grid merged over the
        method's settings (the same flow: a setting changes weights only)."""
        grid = self.tuning_grid(method)
        if not 0 <= index < len(grid):
            raise ValueError(f"config: fit.tuning.grids.{method} has {len(grid)} settings, no setting {index}")

        def build() -> FitJob:
            job = self.fit(method, category)
            return FitJob(method, category, deep_merge(job.settings, grid[index]), job.flow)

        return self._cached(("tuning_fit", method, index, category), build)

    def methods(self, ablation: str | None = None) -> list[str]:
        """The methods of ``fit.run`` (``ablation`` None), or of ``fit.run`` and one ablation, in order, once each."""
        fit = self.config["fit"]
        return list(dict.fromkeys(fit["run"] + (fit["ablations"].get(ablation, []) if ablation else [])))

    def summary_reference(self) -> dict[str, Any]:
        """The full method the tables compare against: the configured m (``fit.defaults.virtual_cameras``) and the
        default flow's supervision (``flow.defaults.supervision``); the tiny test config has its own."""
        return {
            "virtual_cameras": self.config["fit"]["defaults"]["virtual_cameras"],
            "flow_supervision": self.config["flow"]["defaults"]["supervision"],
        }

    def diagnosis_flows(self, category: str) -> dict[str, str | None]:
        """``{label: flow variant or None}`` of the flows the prior-diagnosis ladder's methods use with the prior
        (``default``: the default flow)."""
        out = {}
        for m in self.config["fit"]["ablations"].get("prior_diagnosis", []):
            job = self.fit(m, category)
            if job.uses_prior:
                out[job.flow.variant or "default"] = job.flow.variant
        return out

    def diagnosis_landscape(self, category: str) -> dict[str, Any]:
        """The prior diagnosis's landscape settings: ``metrics.prior_diagnosis`` with the fit's m and reduction."""
        fit = self.stage("fit", category)
        return {
            **self.config["metrics"]["prior_diagnosis"],
            "virtual_cameras": fit["virtual_cameras"],
            "reduction": fit["prior_reduction"],
        }

    def rung_label(self, method: str) -> str:
        """What a method changes against the default fit, for the prior diagnosis's table
        (:func:`~hoi.settings.fit.rung_label`)."""
        fit = self.config["fit"]
        settings = deep_merge(fit["defaults"], fit["methods"][method])
        variant = (
            (self.config["flow"].get("variants") or {}).get(settings.get("flow")) if settings.get("flow") else None
        )
        return rung_label(fit["defaults"], settings, variant)
