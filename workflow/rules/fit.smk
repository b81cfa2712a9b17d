# Post-optimisation of the test frames, one job per (method, category): isolation, contact, prior, ours, PHOSA and
# the ablations are entries of config fit.methods (one code path, different weights).

FIT = config["fit"]
_unknown = [m for m in FIT["run"] + [m for ms in FIT["ablations"].values() for m in ms] if m not in FIT["methods"]]
if "init" in FIT["methods"]:
    raise ValueError("config: fit.methods may not name a method 'init' (metrics/init/ holds the initial estimate)")
if _unknown:
    raise ValueError(f"config: fit.run / fit.ablations name methods not in fit.methods: {sorted(set(_unknown))}")


wildcard_constraints:
    method="|".join(FIT["methods"]),


def fit_settings(method, category):
    """A method's settings for one category: fit.defaults, the category's overrides, then the method's entry."""
    return hoi.config.deep_merge(stage_settings("fit", category), FIT["methods"][method])


def _fit_settings_without_flow(wc):
    s = fit_settings(wc.method, wc.category)
    s.pop("flow")
    return s


def method_flow(method, category):
    """The flow a method's prior uses: flow/{category}.pt, or a variant's flow/{variant}/{category}.pt."""
    variant = fit_settings(method, category)["flow"]
    return R(f"flow/{category}.pt") if variant is None else R(f"flow/{variant}/{category}.pt")


def method_flow_supervision(method, category):
    """The supervision of the flow a method uses (for the tables)."""
    variant = fit_settings(method, category)["flow"]
    flow = stage_settings("flow", category)
    if variant is not None:
        flow = hoi.config.deep_merge(flow, config["flow"].get("variants", {}).get(variant, {}))
    return flow["supervision"]


def fit_inputs(wc):
    s = fit_settings(wc.method, wc.category)
    c = wc.category
    inputs = {
        "annotations": [R(f"annotations/{c}/{v}.parquet") for v in videos(c, "test")],
        "detections": R(f"world/{c}/detections.parquet"),
    }
    if s["lambda_prior"] > 0 and s["interaction"] == "wildhoi":
        inputs["flow"] = method_flow(wc.method, c)
        inputs["frames"] = [R(f"frames/{c}/{v}.parquet") for v in videos(c, "test")]
    if s["lambda_contact"] > 0 and s["interaction"] == "wildhoi":
        inputs["mean"] = R(f"occlusion/{c}.mean.npz")
    return inputs


rule fit:
    input:
        unpack(fit_inputs),
    output:
        R("fit/{method}/{category}.parquet"),
    params:
        settings=_fit_settings_without_flow,
        frames_dir=lambda wc: R(f"frames/{wc.category}"),
        body=config["body"],
        seed=config["seed"],
        tracking=TRACKING,
    log:
        R("logs/fit/{method}/{category}.log"),
    threads: 1
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/fit.py"


def fits(methods):
    return [R(f"fit/{m}/{c}.parquet") for m in methods for c in CATEGORIES]


rule fits:
    input:
        fits(FIT["run"]),
