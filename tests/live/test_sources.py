"""Live sources: arrival times, lazy decoding, LiDAR depth from the latest earlier sweep."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.convert.build import folder_source
from tirdtrack.convert.projection import points_to_depth
from tirdtrack.io.calibration import load_calibration
from tirdtrack.io.dataset import open_sequence
from tirdtrack.live.sources import BagSource, SequenceSource, VideoSource, open_source

from .conftest import OFFSET_NS


def test_sequence_source_plays_frame_times_and_decodes_lazily(sim_crossing: Path) -> None:
    src = SequenceSource(sim_crossing)
    seq = open_sequence(sim_crossing)
    items = list(src.items())
    assert len(items) == len(seq) - src.first_visible
    # 25 fps: 40 ms apart, on the sequence's own clock
    assert np.all(np.diff([it.arrival_ns for it in items]) == 40_000_000)
    frame = items[3].load()
    np.testing.assert_array_equal(frame.tir, seq.frame(items[3].index).tir)
    np.testing.assert_array_equal(frame.depth_m, seq.frame(items[3].index).depth_m)
    np.testing.assert_array_equal(src.init_box_xywh, seq.gt_xywh[src.first_visible])


@pytest.mark.parametrize("kind", ["ros1", "ros2", "mcap"])
def test_bag_source_depth_is_the_latest_earlier_sweep_projected(
    kind: str, sim_bag, sim_crossing: Path
) -> None:
    calib = load_calibration(sim_crossing / "raw" / "calibration.yaml")
    src = open_source(sim_bag(kind), calib)
    assert isinstance(src, BagSource)
    assert src.meta.fps == pytest.approx(25.0)
    raw = folder_source(sim_crossing / "raw")
    clouds = list(raw.clouds())
    stamps = np.array([c.stamp_ns for c in clouds]) + OFFSET_NS
    frames = list(raw.frames())
    items = list(src.items())  # read them all ahead, as the loop's look-ahead may
    assert len(items) == len(frames)
    for k in (0, 7, len(items) - 1):
        frame = items[k].load()
        np.testing.assert_array_equal(frame.tir, frames[k])
        assert frame.t_ns == raw.frame_times_ns[k] + OFFSET_NS
        # the bag's receive time is the stamp; the sweep is the last one stamped at or before
        j = int(np.flatnonzero(stamps <= items[k].arrival_ns)[-1])
        want = points_to_depth(
            clouds[j].xyz, calib.camera, calib.T_cam_lidar, max_range_m=65.0, parallax_filter=True
        )
        np.testing.assert_array_equal(frame.depth_m, want)
        assert np.count_nonzero(frame.depth_m) > 100


def test_bag_source_without_calibration_has_no_depth(sim_bag) -> None:
    src = open_source(sim_bag("ros1"))
    frame = next(src.items()).load()
    assert frame.depth_m is None and frame.tir.dtype == np.uint16


def test_calibration_of_another_size_is_refused(sim_bag, sim_crossing: Path) -> None:
    from dataclasses import replace

    calib = load_calibration(sim_crossing / "raw" / "calibration.yaml")
    small = replace(calib, camera=replace(calib.camera, width=128, height=96))
    with pytest.raises(ValueError, match=r"256x192 images .* calibration's camera is 128x96"):
        BagSource(sim_bag("ros1"), small)


def test_video_source_gives_grey_frames_at_its_fps(tmp_path: Path) -> None:
    import cv2

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    for k in range(5):
        img = np.full((48, 64, 3), 40 * k, np.uint8)
        writer.write(img)
    writer.release()
    src = open_source(path)
    assert isinstance(src, VideoSource) and src.meta.fps == pytest.approx(10.0)
    items = list(src.items())
    assert [it.arrival_ns for it in items] == [k * 100_000_000 for k in range(5)]
    frame = items[2].load()
    assert frame.tir.shape == (48, 64) and frame.tir.dtype == np.uint8
    assert abs(int(frame.tir.mean()) - 80) <= 2  # MJPG is lossy
    assert src.meta.tir is not None and src.meta.tir.kind == "agc"


def test_unknown_source_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "notes.txt"
    bad.write_text("x")
    with pytest.raises(ValueError, match=r"notes\.txt: not a video"):
        open_source(bad)
    with pytest.raises(FileNotFoundError, match="not found"):
        open_source(tmp_path / "missing.bag")
