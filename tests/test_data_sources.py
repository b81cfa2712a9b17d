"""The dataset's producer (hoi.data.sources): its checks, and the data-scale ablation's train subsets."""

from pathlib import Path

import pytest

from hoi.config import load_config_file
from hoi.data.sources import check_source, source_videos, train_subset
from hoi.synth.split import synthetic_videos

ROOT = Path(__file__).resolve().parents[1]


def _config(**data):
    config = load_config_file(ROOT / "config/config.yaml", ROOT / "workflow/schemas/config.schema.yaml")
    config["data"] = {**config["data"], **data}
    return config


def test_check_source_names_the_missing_setting_and_the_unknown_category():
    assert check_source(_config()) == "synthetic"
    with pytest.raises(ValueError, match="data.source is 'manifest' but data.manifest is not set"):
        check_source(_config(source="manifest", manifest=None))
    with pytest.raises(ValueError, match="data.source is 'wildhoi' but data.wildhoi_root is not set"):
        check_source(_config(source="wildhoi", wildhoi_root=None))
    bad = {**_config(), "categories": ["cello", "sofa"]}
    with pytest.raises(ValueError, match=r"categories \['sofa'\] have no packaged template"):
        check_source(bad)
    with pytest.raises(ValueError, match="has no object"):
        check_source({**_config(source="behave", behave_root="/x"), "categories": ["cello"]})


def test_source_videos_of_the_synthetic_world_are_its_split():
    config = _config()
    counts = config["world"]["defaults"]["videos"]
    assert source_videos(config, "cello") == synthetic_videos(counts, config["seed"], "cello")
    with pytest.raises(ValueError, match="lists its videos itself"):
        source_videos(_config(source="manifest", manifest="m.csv"), "cello")


def test_train_subsets_are_nested_seeded_and_bounded():
    train = [f"v{i:03d}" for i in range(32)]
    subsets = {n: train_subset(train, n, 0, "cello") for n in (4, 8, 16, 32)}
    for small, big in ((4, 8), (8, 16), (16, 32)):
        assert set(subsets[small]) < set(subsets[big])  # nested: a larger subset holds every smaller one
    assert subsets[32] == train and all(s == sorted(s) for s in subsets.values())
    assert train_subset(train, 8, 0, "cello") == subsets[8]  # seeded
    assert train_subset(train, 8, 0, "violin") != subsets[8]  # per category (C(32, 8) subsets: never by chance)
    assert train_subset(train, 8, 1, "cello") != subsets[8]  # and per seed
    with pytest.raises(ValueError, match="fewer than the 33 asked for"):
        train_subset(train, 33, 0, "cello")
