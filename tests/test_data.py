"""Training loader: batches from real files, target dims, splits, balancing, cache, workers."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from torch.utils.data import DataLoader

import robonet
from robonet.catalog import Catalog
from robonet.data import BalancedSampler, FrameCache, LoaderConfig, RoboNetDataset, split, split_of


@pytest.fixture
def sample_catalog(sample_copy) -> Catalog:
    return Catalog.build(sample_copy, progress=False)


def test_batch_from_real_samples_has_documented_layout(sample_catalog):
    ds = RoboNetDataset(sample_catalog, LoaderConfig(load_T=15))
    loader = DataLoader(ds, batch_size=6)
    batch = next(iter(loader))
    assert batch["images"].shape == (6, 15, 1, 3, 48, 64) and batch["images"].dtype == torch.uint8
    assert batch["actions"].shape == (6, 14, 4) and batch["actions"].dtype == torch.float32
    assert batch["states"].shape == (6, 15, 5) and batch["states"].dtype == torch.float32
    assert sorted(batch["robot"]) == ["baxter", "fetch", "franka", "kuka", "sawyer", "widowx"]
    assert list(batch["file"]) == list(sample_catalog.index)
    multi = sample_catalog.query("ncam >= 3")
    floats = RoboNetDataset(multi, LoaderConfig(cams=[0, 2], image_dtype="float32", load_T=10))[0]["images"]
    assert floats.shape == (10, 2, 3, 48, 64) and floats.dtype == torch.float32 and floats.max() <= 1


def test_fetch_is_rgb_and_padded(sample_catalog):
    ds = RoboNetDataset(sample_catalog, LoaderConfig(load_T=15, cams=[0]))
    i = list(sample_catalog.index).index("stanford_fetch_traj464.hdf5")
    item = ds[i]
    with robonet.open(sample_catalog.frame.iloc[i]["path"]) as f:
        expected = f.frames(0, size=(48, 64))  # the reader's RGB, checked against BGR in test_format_read
        raw_actions, raw_states = f.actions, f.states
    images = item["images"][:, 0].permute(0, 2, 3, 1).numpy()
    np.testing.assert_array_equal(images, expected)
    assert images[..., 0].mean() > images[..., 2].mean()  # warm arena: red above blue
    np.testing.assert_allclose(item["actions"][:, :2], raw_actions, rtol=1e-6)
    assert torch.all(item["actions"][:, 2:] == 0)
    np.testing.assert_allclose(item["states"][:, :3], raw_states, rtol=1e-6)
    assert torch.all(item["states"][:, 3:] == 0)


def test_autograsp_column_imputed_by_hand(sample_catalog):
    key = "berkeley_sawyer_cornoise_traj1.hdf5"
    sub = sample_catalog[sample_catalog.frame.index == key]
    ds = RoboNetDataset(sub, LoaderConfig(load_T=31, target_adim=5, cams=[0]))
    item = ds[0]
    traj = robonet.read(sub.files[0], cams=[])
    low, high = traj.metadata["low_bound"][-1], traj.metadata["high_bound"][-1]
    assert (low, high) == (-1.0, 1.0)
    expected = [high if traj.states[t + 1, -1] > (low + high) / 2 else low for t in range(30)]
    np.testing.assert_array_equal(item["actions"][:, 4].numpy(), np.array(expected, np.float32))
    np.testing.assert_allclose(item["actions"][:, :4].numpy(), traj.actions, rtol=1e-6)
    assert 0 < sum(v == high for v in expected) < 30  # the gripper closed and opened


def test_unfittable_file_gives_a_clear_error(sample_catalog):
    with pytest.raises(robonet.FormatError, match=r"stanford_fetch_traj464.hdf5: actions have 2 columns, "
                                                  r"the target is 4, and padding is not allowed"):
        RoboNetDataset(sample_catalog, LoaderConfig(pad_actions=False))
    with pytest.raises(robonet.FormatError, match="states have 5 columns, the target is 3, and truncation"):
        RoboNetDataset(sample_catalog, LoaderConfig(target_sdim=3))
    truncated = RoboNetDataset(sample_catalog, LoaderConfig(target_sdim=3, truncate_states=True))
    assert truncated[0]["states"].shape == (15, 3)
    with pytest.raises(robonet.FormatError, match="only 15 usable frames"):
        RoboNetDataset(sample_catalog, LoaderConfig(load_T=20))


def test_random_starts_are_seeded_and_change_with_epoch(sample_catalog):
    ds = RoboNetDataset(sample_catalog, LoaderConfig(load_T=5))
    first = [ds[i]["start"] for i in range(6)]
    assert first == [ds[i]["start"] for i in range(6)]
    ds.set_epoch(1)
    assert first != [ds[i]["start"] for i in range(6)]
    item = ds[0]
    with robonet.open(sample_catalog.files[0]) as f:
        window = f.frames(int(item["cams"][0]), item["start"], item["start"] + 5, size=(48, 64))
    np.testing.assert_array_equal(item["images"][:, 0].permute(0, 2, 3, 1).numpy(), window)


def _ids(n: int, salt: str) -> list[str]:
    return [hashlib.sha256(f"{salt}{i}".encode()).hexdigest() for i in range(n)]


def test_splits_are_stable_and_proportional():
    ids = _ids(1000, "a")
    before = {i: split_of(i) for i in ids}
    counts = pd.Series(before).value_counts(normalize=True)
    assert abs(counts["train"] - 0.9) < 0.03 and abs(counts["val"] - 0.05) < 0.02
    assert abs(counts["test"] - 0.05) < 0.02
    grown = ids + _ids(100, "b")
    assert {i: split_of(i) for i in grown if i in before} == before
    assert split_of(ids[0], seed=1) in ("train", "val", "test")
    with pytest.raises(ValueError, match="sum to 1"):
        split_of(ids[0], (0.5, 0.2, 0.2))


def test_split_of_a_catalog_partitions_it(sample_catalog):
    parts = split(sample_catalog, (0.5, 0.25, 0.25))
    assert sum(len(p) for p in parts.values()) == 6
    assert set().union(*(set(p.index) for p in parts.values())) == set(sample_catalog.index)


def _fake_catalog(counts: dict[str, int]) -> Catalog:
    rows = []
    for robot, n in counts.items():
        for i in range(n):
            rows.append({"path": f"/nowhere/{robot}{i}.hdf5", "sha256": f"{robot}{i}", "robot": robot,
                         "state_T": 31, "img_T": 31, "action_T": 30, "ncam": 1, "adim": 4, "sdim": 5,
                         "primitives": "none", "low_bound": None, "high_bound": None})
    return Catalog(pd.DataFrame(rows, index=[r["sha256"] for r in rows]))


def test_balancing_gives_requested_proportions():
    cat = _fake_catalog({"sawyer": 1000, "widowx": 100, "franka": 50})
    ds = RoboNetDataset(cat, LoaderConfig())
    robots = cat["robot"].to_numpy()
    drawn = robots[list(BalancedSampler(ds, num_samples=6000, seed=3))]
    share = pd.Series(drawn).value_counts(normalize=True)
    for robot in ("sawyer", "widowx", "franka"):
        assert abs(share[robot] - 1 / 3) < 0.03
    weighted = robots[list(BalancedSampler(ds, weights={"sawyer": 2, "widowx": 1, "franka": 1}, num_samples=6000))]
    assert abs((weighted == "sawyer").mean() - 0.5) < 0.03
    # Distributed: ranks draw different streams of equal length.
    r0 = list(BalancedSampler(ds, rank=0, world_size=2))
    r1 = list(BalancedSampler(ds, rank=1, world_size=2))
    assert len(r0) == len(r1) == 575 and r0 != r1
    by_two = BalancedSampler(ds, by=["robot", "primitives"], num_samples=10)
    assert by_two.sources == [("franka", "none"), ("sawyer", "none"), ("widowx", "none")]


def test_cache_gives_the_same_frames_as_decoding(sample_catalog, tmp_path):
    cache = FrameCache.build(sample_catalog, (48, 64), tmp_path / "cache", workers=1, progress=False)
    assert len(cache) == sum(sample_catalog["ncam"])
    config = LoaderConfig(load_T=12, cams=[0])
    direct, cached = RoboNetDataset(sample_catalog, config), RoboNetDataset(sample_catalog, config, cache=cache)
    for i in range(len(direct)):
        a, b = direct[i], cached[i]
        assert a["start"] == b["start"]
        torch.testing.assert_close(a["images"], b["images"], rtol=0, atol=0)
        torch.testing.assert_close(a["actions"], b["actions"], rtol=0, atol=0)
        torch.testing.assert_close(a["states"], b["states"], rtol=0, atol=0)
    # A cached sample reads no trajectory file at all.
    expected = cached[3]
    for path in sample_catalog.files:
        Path(path).unlink()
    torch.testing.assert_close(RoboNetDataset(sample_catalog, config, cache=cache)[3]["images"], expected["images"])
    with pytest.raises(ValueError, match="cache holds"):
        RoboNetDataset(sample_catalog, LoaderConfig(img_size=(24, 32)), cache=cache)


def test_workers_load_after_the_parent_decoded(sample_catalog):
    ds = RoboNetDataset(sample_catalog, LoaderConfig(load_T=8))
    ds[0]  # decoding in the parent before forking once deadlocked every worker
    sampler = BalancedSampler(ds, num_samples=12)
    loader = DataLoader(ds, batch_size=4, sampler=sampler, num_workers=2, timeout=60)
    batches = list(loader)
    assert len(batches) == 3 and all(b["images"].shape == (4, 8, 1, 3, 48, 64) for b in batches)


def test_normalisation_stats_are_stored_and_reused(sample_catalog):
    config = LoaderConfig(load_T=31, cams=[0], normalize=True)
    sub = sample_catalog.query("robot != 'fetch'")
    ds = RoboNetDataset(sub, config)
    stored = list((Path(sub.root) / ".robonet").glob("stats-*.json"))
    assert len(stored) == 1
    actions = torch.cat([ds[i]["actions"] for i in range(len(ds))]).numpy()
    np.testing.assert_allclose(actions.mean(0), 0, atol=1e-5)
    np.testing.assert_allclose(actions.std(0), 1, atol=1e-4)
    again = RoboNetDataset(sub, config)
    np.testing.assert_array_equal(again.stats["action_std"], ds.stats["action_std"])


def test_color_augmentation_is_one_draw_per_clip(sample_catalog):
    plain = RoboNetDataset(sample_catalog, LoaderConfig(cams=[0]))[0]["images"].float()
    jittered = RoboNetDataset(sample_catalog, LoaderConfig(cams=[0], color_augment=0.4))[0]["images"].float()
    assert not torch.equal(plain, jittered)
    ratio = jittered.mean(dim=(1, 2, 3, 4)) / plain.mean(dim=(1, 2, 3, 4))
    assert ratio.std() < 0.05  # the same brightness for every frame
