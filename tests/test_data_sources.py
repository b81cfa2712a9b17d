"""The dataset's producer (hoi.data.sources): its checks, and the data-scale ablation's train subsets."""

from pathlib import Path

import pytest

from hoi.config import load_config_file
from hoi.data.sources import check_source, run_dataset, source_videos, train_subset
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


def test_the_runs_dataset_of_the_synthetic_world_points_at_the_producers_outputs(tmp_path):
    """run_dataset: every video of source_videos, at the paths PRODUCED names (written out again here); train
    videos have their split's truth table on the synthetic world; the manifest's queries follow the entries."""
    config = _config()
    ds = run_dataset(config, tmp_path)
    for c in config["categories"]:
        split = source_videos(config, c)
        assert ds[c] == split and ds.videos(c) == list(split) and ds.splits(c) == list(split.values())
        for v, s in split.items():
            e = ds.entry(c, v)
            assert e.path == str(tmp_path / "world" / c / "videos" / f"{v}.mp4")
            assert e.detections == str(tmp_path / "world" / c / f"{s}.detections.parquet")
            assert e.truth == str(tmp_path / "world" / c / f"{s}.truth.parquet")
    test = ds.videos("cello", "test")
    assert test and all(split == "test" for v, split in ds["cello"].items() if v in test)
    assert ds.has_videos("cello") and ds.has_detections("cello") and ds.has_truth("cello")
    assert ds.truth("cello", test, "x") == [ds.entry("cello", v).truth for v in test]
    assert ds.detections("cello", test[:1]) == [ds.entry("cello", test[0]).detections]
    assert not ds.has_truth("sofa") and ds.videos("sofa") == [] and not ds.has_detections("sofa")


def test_the_manifests_queries_name_the_videos_without_truth(tmp_path):
    """A user's manifest: its queries say which videos lack truth or detections; truth() names why it was asked."""
    (tmp_path / "a.mp4").write_bytes(b"")
    (tmp_path / "b.mp4").write_bytes(b"")
    (tmp_path / "m.csv").write_text(
        "category,video,path,split,detections,truth\n"
        "cello,a,a.mp4,train,d.parquet,\n"
        "cello,b,b.mp4,test,d.parquet,t.parquet\n"
    )
    ds = run_dataset(_config(source="manifest", manifest=str(tmp_path / "m.csv")), tmp_path / "results")
    assert ds.videos("cello") == ["a", "b"] and ds.splits("cello") == ["train", "test"]
    assert ds.has_truth("cello") and not ds.has_truth("cello", ["a", "b"]) and ds.has_detections("cello")
    assert ds.truth("cello", ["b"], "the metrics") == [str(tmp_path / "t.parquet")]
    with pytest.raises(ValueError, match=r"the metrics needs truth tables, and cello videos \['a'\] have none"):
        ds.truth("cello", ["a", "b"], "the metrics")
