"""Foreign layouts (GOT-10k, LSOTB-TIR/PTB-TIR, RGBT234, DepthTrack) → the same Sequence.

Each layout is built as a tiny fake folder; the real RGBT234 "diamond" sequence must load too.
JPEG is lossy, so image content is compared with a tolerance; boxes and depth are exact.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io import DatasetError
from tirdtrack.io.dataset import open_sequence, summarize_sequence
from tirdtrack.io.foreign import (
    numbered_images,
    read_depthtrack,
    read_got10k,
    read_lsotb,
    read_rgbt234,
)
from tirdtrack.io.images import write_image
from tirdtrack.io.sequence_folder import read_sequence, write_sequence

W, H, N = 24, 16, 4
BOXES = "1,2,5,6\n2,3,5,6\n3,4,5,6\n4,5,5,6\n"


def _smooth(i: int, channels: int = 0) -> np.ndarray:
    # Smooth images survive JPEG almost unchanged, so content checks can be tight.
    yy, xx = np.mgrid[0:H, 0:W]
    g = (40 + 5 * xx + 3 * yy + 10 * i).astype(np.uint8)
    return np.repeat(g[..., None], channels, 2) if channels else g


def _write_frames(folder: Path, pattern: str, channels: int, start: int = 1) -> None:
    folder.mkdir(parents=True)
    for i in range(N):
        write_image(folder / pattern.format(i + start), _smooth(i, channels))


def test_got10k_with_labels_and_meta_info(tmp_path: Path) -> None:
    root = tmp_path / "GOT-10k_Train_000001"
    _write_frames(root, "{:08d}.jpg", 3)
    (root / "groundtruth.txt").write_text(BOXES)
    (root / "absence.label").write_text("0\n0\n1\n0\n")
    (root / "cover.label").write_text("8\n5\n0\n3\n")
    (root / "cut_by_image.label").write_text("0\n1\n0\n0\n")
    (root / "meta_info.ini").write_text(
        "[METAINFO]\nurl: https://example.org/v\nanno_fps: 10Hz\nobject_class: person\n"
        "resolution: (24, 16)\n"
    )
    seq = read_got10k(root)
    assert seq.modalities == ("rgb",) and seq.meta.tir is None
    assert (seq.meta.width, seq.meta.height, len(seq)) == (W, H, N)
    assert seq.meta.fps == 10.0 and seq.meta.attributes["object_class"] == "person"
    np.testing.assert_array_equal(seq.absent, [False, False, True, False])
    np.testing.assert_array_equal(seq.gt_xywh[3], [4, 5, 5, 6])
    np.testing.assert_array_equal(seq.per_frame["cover"], [8, 5, 0, 3])
    np.testing.assert_array_equal(seq.per_frame["cut_by_image"], [False, True, False, False])
    rgb = seq.load("rgb", 1)
    assert rgb.shape == (H, W, 3) and np.abs(rgb.astype(int) - _smooth(1, 3)).max() <= 3


def test_got10k_test_split_has_only_the_first_box(tmp_path: Path) -> None:
    root = tmp_path / "GOT-10k_Test_000001"
    _write_frames(root, "{:08d}.jpg", 3)
    (root / "groundtruth.txt").write_text("1,2,5,6\n")
    seq = read_got10k(root)
    assert seq.meta.extra["groundtruth"] == "first_frame_only"
    np.testing.assert_array_equal(seq.gt_xywh[0], [1, 2, 5, 6])
    assert seq.absent[1:].all()


def test_got10k_label_count_mismatch_names_file(tmp_path: Path) -> None:
    root = tmp_path / "g"
    _write_frames(root, "{:08d}.jpg", 3)
    (root / "groundtruth.txt").write_text(BOXES)
    (root / "absence.label").write_text("0\n0\n")
    with pytest.raises(DatasetError, match=r"absence\.label: 2 labels for 4 frames"):
        read_got10k(root)


def test_lsotb_grey_jpegs_tab_separated_boxes_and_zero_box(tmp_path: Path) -> None:
    root = tmp_path / "person_S_001"
    _write_frames(root / "img", "{:04d}.jpg", 3)
    (root / "groundtruth_rect.txt").write_text("1\t2\t5\t6\n0\t0\t0\t0\n3\t4\t5\t6\n4\t5\t5\t6\n")
    seq = read_lsotb(root)
    assert seq.modalities == ("tir",) and seq.meta.tir.bit_depth == 8 and seq.meta.tir.kind == "agc"
    tir = seq.load("tir", 2)
    assert tir.shape == (H, W) and tir.dtype == np.uint8
    assert np.abs(tir.astype(int) - _smooth(2)).max() <= 3
    np.testing.assert_array_equal(seq.absent, [False, True, False, False])
    shifted = read_lsotb(root, one_based=True)
    np.testing.assert_array_equal(shifted.gt_xywh[0], [0, 1, 5, 6])


def test_lsotb_16bit_png_is_raw_counts(tmp_path: Path) -> None:
    root = tmp_path / "raw"
    (root / "img").mkdir(parents=True)
    frames = [np.full((H, W), 30000 + i, dtype=np.uint16) for i in range(N)]
    for i, f in enumerate(frames):
        write_image(root / "img" / f"{i + 1:04d}.png", f)
    (root / "groundtruth_rect.txt").write_text(BOXES)
    seq = read_lsotb(root)
    assert seq.meta.tir.bit_depth == 16 and seq.meta.tir.kind == "raw"
    np.testing.assert_array_equal(seq.load("tir", 3), frames[3])


def test_rgbt234_fake_folder(tmp_path: Path) -> None:
    root = tmp_path / "walking"
    _write_frames(root / "infrared", "{:05d}i.jpg", 3)
    _write_frames(root / "visible", "{:05d}v.jpg", 3)
    (root / "infrared.txt").write_text(BOXES)
    (root / "visible.txt").write_text(BOXES.replace("1,2", "9,9"))
    seq = read_rgbt234(root)
    assert seq.modalities == ("tir", "rgb")
    assert seq.load("tir", 0).shape == (H, W) and seq.load("rgb", 0).shape == (H, W, 3)
    np.testing.assert_array_equal(seq.per_frame["visible_xywh"][0], [9, 9, 5, 6])
    np.testing.assert_array_equal(seq.gt_xywh[0], [1, 2, 5, 6])


def test_rgbt234_sizes_must_agree_unless_rgb_is_skipped(tmp_path: Path) -> None:
    root = tmp_path / "walking"
    _write_frames(root / "infrared", "{:05d}i.jpg", 3)
    (root / "visible").mkdir()
    for i in range(N):
        write_image(root / "visible" / f"{i + 1:05d}v.jpg", np.zeros((H * 2, W * 2, 3), np.uint8))
    (root / "infrared.txt").write_text(BOXES)
    with pytest.raises(DatasetError, match=r"tir 24x16, rgb 48x32\); modalities must be co-reg"):
        read_rgbt234(root)
    assert read_rgbt234(root, with_rgb=False).modalities == ("tir",)


def test_rgbt234_counts_must_agree(tmp_path: Path) -> None:
    root = tmp_path / "walking"
    _write_frames(root / "infrared", "{:05d}i.jpg", 3)
    _write_frames(root / "visible", "{:05d}v.jpg", 3)
    (root / "visible" / "00004v.jpg").unlink()
    (root / "infrared.txt").write_text(BOXES)
    with pytest.raises(DatasetError, match=r"frame counts differ.*'tir': 4, 'rgb': 3"):
        read_rgbt234(root)


def test_real_rgbt234_diamond(shared_data: Path) -> None:
    seq = open_sequence(shared_data / "rgbt234_diamond")
    assert seq.name == "rgbt234_diamond" and seq.meta.provenance["layout"] == "rgbt234"
    assert (len(seq), seq.meta.width, seq.meta.height) == (454, 630, 460)
    assert seq.modalities == ("tir", "rgb") and seq.load("depth", 0) is None
    assert (seq.meta.tir.bit_depth, seq.meta.tir.kind) == (8, "agc")
    tir = seq.load("tir", 453)
    assert tir.shape == (460, 630) and tir.dtype == np.uint8 and tir.std() > 10
    assert seq.load("rgb", 0).shape == (460, 630, 3)
    np.testing.assert_array_equal(seq.gt_xywh[0], [173, 66, 14, 35])
    assert not seq.absent.any() and seq.per_frame["visible_xywh"].shape == (454, 4)


def test_depthtrack_fake_folder(tmp_path: Path) -> None:
    root = tmp_path / "adapter01_indoor"
    _write_frames(root / "color", "{:08d}.jpg", 3)
    (root / "depth").mkdir()
    depth_mm = [np.full((H, W), 1000 * (i + 1), dtype=np.uint16) for i in range(N)]
    depth_mm[0][0, :5] = 0
    for i, d in enumerate(depth_mm):
        write_image(root / "depth" / f"{i + 1:08d}.png", d)
    (root / "groundtruth.txt").write_text("1,2,5,6\nnan,nan,nan,nan\n3,4,5,6\n4,5,5,6\n")
    seq = read_depthtrack(root)
    assert seq.modalities == ("depth", "rgb") and seq.meta.tir is None
    assert seq.load("tir", 0) is None and seq.meta.depth_kind == "dense"
    d0 = seq.load("depth", 0)
    assert d0.dtype == np.float32 and d0[0, 0] == 0 and d0[5, 5] == np.float32(1.0)
    assert seq.load("depth", 3)[0, 0] == np.float32(4.0)
    np.testing.assert_array_equal(seq.absent, [False, True, False, False])


def test_depthtrack_8bit_depth_is_refused(tmp_path: Path) -> None:
    root = tmp_path / "d"
    _write_frames(root / "color", "{:08d}.jpg", 3)
    _write_frames(root / "depth", "{:08d}.png", 0)
    (root / "groundtruth.txt").write_text(BOXES)
    with pytest.raises(DatasetError, match=r"00000001\.png: depth frame 0 is uint8"):
        read_depthtrack(root)


def test_gap_in_numbering_names_the_missing_file(tmp_path: Path) -> None:
    root = tmp_path / "img"
    _write_frames(root, "{:04d}.jpg", 0)
    (root / "0003.jpg").unlink()
    with pytest.raises(
        DatasetError, match=r"img/0003\.jpg: frame 2 missing \(3 files numbered 1\.\.4\)"
    ):
        numbered_images(root)


def test_frame_of_another_size_is_refused_when_loaded(tmp_path: Path) -> None:
    root = tmp_path / "s"
    _write_frames(root / "img", "{:04d}.jpg", 0)
    write_image(root / "img" / "0003.jpg", np.zeros((H, W + 8), dtype=np.uint8))
    (root / "groundtruth_rect.txt").write_text(BOXES)
    seq = read_lsotb(root)
    with pytest.raises(DatasetError, match=r"0003\.jpg: tir frame 2 has shape \(16, 32\)"):
        seq.load("tir", 2)


def test_foreign_to_project_format_round_trip(shared_data: Path, tmp_path: Path) -> None:
    # Convert the first frames of the real RGBT234 sequence and read them back unchanged.
    src = open_sequence(shared_data / "rgbt234_diamond")
    k = 3
    meta = dataclasses.replace(src.meta, n_frames=k)
    out = write_sequence(
        tmp_path / "diamond",
        meta,
        src.gt_xywh[:k],
        (src.load("tir", i) for i in range(k)),
        rgb=(src.load("rgb", i) for i in range(k)),
        per_frame={key: v[:k] for key, v in src.per_frame.items()},
    )
    back = read_sequence(out)
    assert back.modalities == ("tir", "rgb") and back.meta.provenance == src.meta.provenance
    # Provenance still names the source layout; the summary reports the on-disk one.
    assert summarize_sequence(back).layout == "tirdtrack"
    for i in range(k):
        np.testing.assert_array_equal(back.load("tir", i), src.load("tir", i))
        np.testing.assert_array_equal(back.load("rgb", i), src.load("rgb", i))
    np.testing.assert_array_equal(back.gt_xywh, src.gt_xywh[:k])
    np.testing.assert_array_equal(back.per_frame["visible_xywh"], src.per_frame["visible_xywh"][:k])


def _fake_got10k(root: Path) -> None:
    _write_frames(root, "{:08d}.jpg", 3)
    (root / "groundtruth.txt").write_text(BOXES)
    (root / "absence.label").write_text("0\n1\n0\n0\n")
    (root / "cover.label").write_text("8\n0\n3\n8\n")
    (root / "meta_info.ini").write_text("[METAINFO]\nanno_fps: 10Hz\nobject_class: person\n")


def _fake_lsotb(root: Path) -> None:
    _write_frames(root / "img", "{:04d}.jpg", 0)
    (root / "groundtruth_rect.txt").write_text(BOXES.replace(",", "\t"))


def _fake_rgbt234(root: Path) -> None:
    _write_frames(root / "infrared", "{:05d}i.jpg", 3)
    _write_frames(root / "visible", "{:05d}v.jpg", 3)
    (root / "infrared.txt").write_text(BOXES)
    (root / "visible.txt").write_text(BOXES)


def _fake_depthtrack(root: Path) -> None:
    _write_frames(root / "color", "{:08d}.jpg", 3)
    (root / "depth").mkdir()
    for i in range(N):
        write_image(root / "depth" / f"{i + 1:08d}.png", np.full((H, W), 750 * i, np.uint16))
    (root / "groundtruth.txt").write_text(BOXES)


@pytest.mark.parametrize(
    ("layout", "build"),
    [
        ("got10k", _fake_got10k),
        ("lsotb", _fake_lsotb),
        ("rgbt234", _fake_rgbt234),
        ("depthtrack", _fake_depthtrack),
    ],
)
def test_each_layout_converts_to_the_project_format_exactly(
    tmp_path: Path, layout: str, build
) -> None:
    build(tmp_path / "src")
    src = open_sequence(tmp_path / "src")
    assert src.meta.provenance["layout"] == layout
    frames = {m: [src.load(m, i) for i in range(len(src))] for m in src.modalities}
    out = write_sequence(
        tmp_path / "out",
        src.meta,
        src.gt_xywh,
        frames.get("tir"),
        frames.get("depth"),
        frames.get("rgb"),
        per_frame=src.per_frame,
    )
    back = open_sequence(out)
    assert back.modalities == src.modalities and back.meta.attributes == src.meta.attributes
    np.testing.assert_array_equal(back.gt_xywh, src.gt_xywh)
    for m, fs in frames.items():
        for i, f in enumerate(fs):
            np.testing.assert_array_equal(back.load(m, i), f)
    assert set(back.per_frame) == set(src.per_frame)
    for k, v in src.per_frame.items():
        assert back.per_frame[k].dtype == v.dtype
        np.testing.assert_array_equal(back.per_frame[k], v)
