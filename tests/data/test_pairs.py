"""Pair dataset: shapes, box targets matching the pixels, alignment, determinism over workers."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from tirdtrack.config.schema import AugmentConfig, DataConfig, JitterConfig
from tirdtrack.core.modality import InputEncoding
from tirdtrack.data import (
    CropGeometry,
    PairDataset,
    PairSampler,
    build_loader,
    build_pair_dataset,
    synthetic_dataset,
)

GEOM = CropGeometry(template_size=32, search_size=64, template_factor=2.0, search_factor=4.0)
ENC = InputEncoding(
    tir_mode="range", tir_min=15000, tir_max=40000, depth_min_m=0.5, depth_max_m=10.0
)


def _dataset(samples: int = 16, **kw: object) -> PairDataset:
    seqs = synthetic_dataset(3, n_frames=30)
    return build_pair_dataset(
        DataConfig(**kw), [seqs], [1.0], GEOM, ("tir", "depth"), ENC, samples=samples, seed=7
    )


def test_item_shapes_and_types() -> None:
    item = _dataset()[0]
    assert item["template"]["tir"].shape == (1, 32, 32)
    assert item["template"]["depth"].shape == (1, 32, 32)
    assert item["search"]["tir"].shape == (1, 64, 64)
    assert item["search_mask"].shape == (64, 64) and item["search_mask"].dtype == torch.bool
    assert item["search_box"].shape == (4,) and item["label"].item() == 1.0
    for x in (*item["template"].values(), *item["search"].values()):
        assert x.dtype == torch.float32 and x.min() >= 0.0 and x.max() <= 1.0


def test_multi_template_stacks() -> None:
    seqs = synthetic_dataset(2, n_frames=30)
    geom = CropGeometry(32, 64, 2.0, 4.0, num_templates=2)
    ds = build_pair_dataset(DataConfig(), [seqs], [1.0], geom, ("tir",), ENC, samples=4, seed=0)
    item = ds[1]
    assert item["template"]["tir"].shape == (2, 1, 32, 32)
    assert item["template_mask"].shape == (2, 32, 32)


def test_search_box_matches_rendered_target() -> None:
    # no augmentation; the warm ellipse's extent in the TIR crop must agree with the box target
    seqs = synthetic_dataset(2, n_frames=30)
    sampler = PairSampler([seqs])
    ds = PairDataset(
        sampler,
        GEOM,
        ("tir", "depth"),
        ENC,
        20,
        seed=3,
        search_jitter=JitterConfig(1.0, 0.1),
        augment=None,
    )
    for i in range(20):
        item = ds[i]
        tir = item["search"]["tir"][0].numpy()
        x, y, w, h = item["search_box"].numpy() * 64
        hot = tir > 0.32  # person 25000 counts → 0.4; background ≤ ~0.28
        ys, xs = np.nonzero(hot)
        if len(xs) == 0:
            continue
        cx, cy = (xs.mean() + 0.5), (ys.mean() + 0.5)
        assert abs(cx - (x + w / 2)) < 1.5 and abs(cy - (y + h / 2)) < 1.5
        # depth of the person (2–4 m) appears only where TIR is hot: crops are aligned
        depth = item["search"]["depth"][0].numpy()
        near = depth > 1.0 - 0.9 * (4.0 - 0.5) / 9.5 - 1e-6
        # bilinear TIR blurs the ellipse edge by up to a pixel; nearest depth does not blend
        hot_grown = cv2.dilate(hot.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        assert near.any() and hot_grown[near].all()


def test_flip_mirrors_box_and_pixels() -> None:
    seqs = synthetic_dataset(1, n_frames=20)
    base = dict(
        geometry=GEOM,
        modalities=("tir",),
        encoding=ENC,
        samples_per_epoch=8,
        seed=11,
        search_jitter=JitterConfig(2.0, 0.2),
    )
    off = AugmentConfig(
        flip_prob=0.0, tir_gain=0, tir_offset=0, tir_noise_std=0, tir_blur_prob=0, tir_gamma=0
    )
    on = AugmentConfig(
        flip_prob=1.0, tir_gain=0, tir_offset=0, tir_noise_std=0, tir_blur_prob=0, tir_gamma=0
    )
    plain = PairDataset(PairSampler([seqs]), augment=off, **base)  # type: ignore[arg-type]
    flipped = PairDataset(PairSampler([seqs]), augment=on, **base)  # type: ignore[arg-type]
    lopsided = 0
    for i in range(len(plain)):
        a, b = plain[i], flipped[i]
        torch.testing.assert_close(b["search"]["tir"], a["search"]["tir"].flip(-1))
        torch.testing.assert_close(b["search_mask"], a["search_mask"].flip(-1))
        xa, _, wa, _ = a["search_box"].tolist()
        assert b["search_box"][0].item() == pytest.approx(1.0 - xa - wa, abs=1e-6)
        lopsided += not torch.equal(a["search_mask"], a["search_mask"].flip(-1))
    # the mask check can fail only where the padding is on one side: make sure some samples are
    assert lopsided > 0


def test_deterministic_per_index_and_epoch() -> None:
    ds = _dataset()
    a, b = ds[5], ds[5]
    torch.testing.assert_close(a["search"]["tir"], b["search"]["tir"])
    ds.set_epoch(1)
    c = ds[5]
    assert not torch.equal(a["search"]["tir"], c["search"]["tir"])


def _collect(num_workers: int, world: int = 1, rank: int = 0) -> list[torch.Tensor]:
    ds = _dataset(samples=12)
    ds.set_epoch(2)
    loader = build_loader(ds, batch_size=2, num_workers=num_workers, rank=rank, world_size=world)
    return [b["search"]["depth"] for b in loader], [b["index"] for b in loader]


def test_identical_across_worker_counts() -> None:
    ref, idx0 = _collect(0)
    for workers in (1, 2):
        got, idx = _collect(workers)
        assert len(got) == len(ref)
        for x, y, i, j in zip(got, ref, idx, idx0, strict=True):
            assert torch.equal(i, j) and torch.equal(x, y)


def test_shards_partition_the_epoch() -> None:
    _, full = _collect(0)
    _, r0 = _collect(0, world=2, rank=0)
    _, r1 = _collect(0, world=2, rank=1)
    seen = sorted(int(i) for b in (*r0, *r1) for i in b)
    assert seen == sorted(int(i) for b in full for i in b)
    # global batch k = rank-0 batch k ∪ rank-1 batch k, whatever the process count
    assert [int(i) for i in r0[0]] == [0, 2] and [int(i) for i in r1[0]] == [1, 3]


def test_missing_modality_is_reported() -> None:
    seqs = synthetic_dataset(1, modalities=("tir",))
    with pytest.raises(ValueError, match="lacks modalities"):
        PairDataset(PairSampler([seqs]), GEOM, ("tir", "depth"), ENC, 4)


def test_agc_share_encodes_whole_samples_per_crop() -> None:
    # with tir_agc_prob = 1 every sample's thermal crops are stretched per crop (max 1 inside the
    # image), as an 8-bit AGC camera's frames would be read; with 0 they stay radiometric
    seqs = synthetic_dataset(2, n_frames=20)
    enc = InputEncoding(tir_mode="range", tir_min=0, tir_max=65535, tir_agc_mode="per_crop")
    off = AugmentConfig(
        flip_prob=0.0,
        tir_gain=0.0,
        tir_offset=0.0,
        tir_noise_std=0.0,
        tir_blur_prob=0.0,
        tir_gamma=0.0,
    )

    def tir_max(prob: float) -> float:
        aug = AugmentConfig(**{**off.__dict__, "tir_agc_prob": prob})
        ds = build_pair_dataset(
            DataConfig(augment=aug), [seqs], [1.0], GEOM, ("tir",), enc, samples=4, seed=3
        )
        return max(
            float(ds[i][part]["tir"].max()) for i in range(4) for part in ("template", "search")
        )

    assert tir_max(1.0) == pytest.approx(1.0)
    assert tir_max(0.0) < 0.9  # raw counts over the full 16-bit window


def test_optional_depth_thermal_only_sequences_and_dropout() -> None:
    from tirdtrack.core.modality import encode

    thermal = synthetic_dataset(2, n_frames=30, modalities=("tir",))
    full = synthetic_dataset(2, seed=10, n_frames=30)
    mods = ("tir", "depth")
    # without the optional flag a thermal-only sequence is refused, naming the modality
    with pytest.raises(ValueError, match=r"lacks modalities \['depth'\]"):
        build_pair_dataset(DataConfig(), [thermal], [1.0], GEOM, mods, ENC, samples=4, seed=0)
    ds = build_pair_dataset(
        DataConfig(), [thermal], [1.0], GEOM, mods, ENC, samples=8, seed=0, optional=("depth",)
    )
    blank = encode("depth", np.zeros((64, 64), np.float32), ENC, None)[0]
    for i in range(len(ds)):
        item = ds[i]
        assert not item["search_present"]["depth"] and not item["template_present"]["depth"]
        assert item["search_present"]["tir"]
        assert torch.equal(item["search"]["depth"], blank)  # a crop without returns
    # dropout on full sequences: about p of the crops flagged absent, and only those blank
    cfg = DataConfig(augment=AugmentConfig(modality_dropout={"depth": 0.5}))
    ds = build_pair_dataset(
        cfg, [full], [1.0], GEOM, mods, ENC, samples=64, seed=3, optional=("depth",)
    )
    flags = []
    for i in range(len(ds)):
        item = ds[i]
        here = bool(item["search_present"]["depth"])
        flags.append(here)
        if not here:
            assert torch.equal(item["search"]["depth"], blank)
    assert 16 <= sum(flags) <= 48
    # without dropout configured the flags are all present and samples match a plain dataset
    plain = build_pair_dataset(DataConfig(), [full], [1.0], GEOM, mods, ENC, samples=4, seed=3)
    flagged = build_pair_dataset(
        DataConfig(), [full], [1.0], GEOM, mods, ENC, samples=4, seed=3, optional=("depth",)
    )
    for i in range(4):
        a, b = plain[i], flagged[i]
        assert "search_present" not in a and bool(b["search_present"]["depth"])
        assert torch.equal(a["search"]["depth"], b["search"]["depth"])
        assert torch.equal(a["search"]["tir"], b["search"]["tir"])
    with pytest.raises(ValueError, match=r"model cannot do without"):
        build_pair_dataset(cfg, [full], [1.0], GEOM, mods, ENC, samples=4, seed=3)
    with pytest.raises(ValueError, match=r"modality_dropout\.depth must be in"):
        AugmentConfig(modality_dropout={"depth": 1.5})


def test_off_centre_crop_labels_the_target() -> None:
    # a crop built around another box: the label is the target where it lies in that crop, and a
    # crop the target is not in is rejected (redrawn), never labelled with a box outside it
    from tirdtrack.data.pairs import SampleRejectedError
    from tirdtrack.data.sampler import SampleSpec

    seqs = synthetic_dataset(1, n_frames=10)
    seq = seqs[0]
    ds = PairDataset(
        PairSampler([seqs]),
        GEOM,
        ("tir",),
        ENC,
        4,
        seed=0,
        search_jitter=JitterConfig(0.0, 0.0),
        augment=None,
    )
    gt = seq.gt_xywh[3]
    side = np.sqrt(gt[2] * gt[3])
    near = tuple(float(v) for v in np.add(gt, [0.8 * side, 0.0, 0.0, 0.0]))
    item = ds.process(SampleSpec(0, 0, (0,), 0, 0, 3, near, 1.0), np.random.default_rng(0))
    x, y, w, h = item["search_box"].numpy()
    # the crop (factor 4 of the same-sized box) is centred 0.8 sides right of the target: its
    # centre sits 0.8 / 4 = 0.2 of the crop left of the middle, at the middle's height
    assert x + w / 2 == pytest.approx(0.5 - 0.2, abs=0.01)  # crops start on whole pixels
    assert y + h / 2 == pytest.approx(0.5, abs=0.01)
    tir = item["search"]["tir"][0].numpy()
    xs = np.nonzero(tir > 0.32)[1]  # the warm ellipse is where the label says
    assert abs((xs.mean() + 0.5) / 64 - (x + w / 2)) < 1.5 / 64
    far = tuple(float(v) for v in np.add(gt, [2.0 * side, 0.0, 0.0, 0.0]))  # the crop's edge
    with pytest.raises(SampleRejectedError, match="outside the distractor pair's crop"):
        ds.process(SampleSpec(0, 0, (0,), 0, 0, 3, far, 1.0), np.random.default_rng(0))
