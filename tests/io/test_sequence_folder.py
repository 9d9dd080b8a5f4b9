"""Sequence folders: exact write/read round trip, ground-truth text, and every bad input."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tirdtrack.core.sequence import TirEncoding
from tirdtrack.io import DatasetError
from tirdtrack.io.images import write_image
from tirdtrack.io.sequence_folder import (
    read_groundtruth,
    read_sequence,
    write_groundtruth,
    write_sequence,
)

from .tinyseq import H, N, W, tiny_data, tiny_meta

Make = Callable[..., Path]


def test_round_trip_is_exact(tiny_sequence: Make) -> None:
    d = tiny_data()
    seq = read_sequence(tiny_sequence())
    assert len(seq) == N and seq.modalities == ("tir", "depth", "rgb")
    np.testing.assert_array_equal(seq.gt_xywh, d["gt_xywh"])  # nan == nan for array_equal rows
    for i in range(N):
        f = seq.frame(i)
        assert f.tir.dtype == np.uint16 and f.depth_m.dtype == np.float32
        np.testing.assert_array_equal(f.tir, d["tir"][i])
        np.testing.assert_array_equal(f.depth_m, d["depth_m"][i])  # mm grid: bit-exact float32
        np.testing.assert_array_equal(f.rgb, d["rgb"][i])
        assert f.t_ns == tiny_meta().t_ns[i]
    for k, v in d["per_frame"].items():
        assert seq.per_frame[k].dtype == v.dtype
        np.testing.assert_array_equal(seq.per_frame[k], v)
    assert seq.meta.tags == ("indoor", "dark")


def test_groundtruth_text_is_exact_and_readable(tmp_path: Path) -> None:
    gt = np.array([[1.5, 2.0, 3.0, 4.0], [np.nan] * 4, [0.1, 0.2, 0.1 + 0.2, 1e-7]])
    p = write_groundtruth(tmp_path / "groundtruth.txt", gt)
    assert p.read_text().splitlines() == [
        "1.5,2,3,4",
        "nan,nan,nan,nan",
        "0.1,0.2,0.30000000000000004,0.0000001",
    ]
    np.testing.assert_array_equal(read_groundtruth(p), gt)


def test_groundtruth_accepts_comma_tab_and_space(tmp_path: Path) -> None:
    p = tmp_path / "g.txt"
    p.write_text("1,2,3,4\n5\t6\t7\t8\n9 10 11 12\n13, 14,\t15  16\nNaN NaN NaN NaN\n\n")
    gt = read_groundtruth(p, n_frames=5)
    np.testing.assert_array_equal(gt[:4], np.arange(1, 17, dtype=float).reshape(4, 4))
    assert np.isnan(gt[4]).all()


def test_foreign_absent_conventions_become_nan(tmp_path: Path) -> None:
    p = tmp_path / "g.txt"
    p.write_text("1,2,3,4\n0,0,0,0\n5,6,-1,-1\nnan,nan,nan,nan\n")
    gt = read_groundtruth(p, strict=False)
    assert np.isfinite(gt[0]).all() and np.isnan(gt[1:]).all()
    with pytest.raises(DatasetError, match=r"g\.txt: line 2 \(frame 1\): box 0,0,0,0"):
        read_groundtruth(p)


def test_sequence_without_depth_or_rgb_says_so(tiny_sequence: Make) -> None:
    seq = read_sequence(tiny_sequence(no_depth=True, no_rgb=True, no_per_frame=True))
    assert seq.modalities == ("tir",)
    assert seq.load("depth", 0) is None and seq.frame(0).rgb is None
    assert seq.per_frame == {}
    assert not (seq.path and (Path(seq.path) / "depth").exists())


def test_uint8_agc_thermal_round_trip(tmp_path: Path) -> None:
    meta = tiny_meta(tir=TirEncoding(8, "agc"))
    tir = [np.full((H, W), i * 40, dtype=np.uint8) for i in range(N)]
    seq = read_sequence(write_sequence(tmp_path / "s", meta, tiny_data()["gt_xywh"], tir))
    assert seq.load("tir", 3).dtype == np.uint8 and seq.load("tir", 3)[0, 0] == 120


def test_rgb_only_sequence(tmp_path: Path) -> None:
    d = tiny_data()
    p = write_sequence(tmp_path / "s", tiny_meta(tir=None), d["gt_xywh"], None, rgb=d["rgb"])
    seq = read_sequence(p)
    assert seq.modalities == ("rgb",) and seq.meta.tir is None
    np.testing.assert_array_equal(seq.load("rgb", 4), d["rgb"][4])


# -- bad input on read: each message names the file and the line or frame -------------------
def test_missing_frame(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    (p / "depth" / "000002.png").unlink()
    with pytest.raises(DatasetError, match=r"depth/000002\.png: frame 2 missing"):
        read_sequence(p)


def test_depth_map_of_the_wrong_size(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    write_image(p / "depth" / "000003.png", np.ones((H, W + 1), dtype=np.uint16))
    seq = read_sequence(p)  # frame 3 is checked when it is loaded, not on open
    with pytest.raises(DatasetError, match=r"000003\.png: depth frame 3 has shape \(12, 17\)"):
        seq.load("depth", 3)
    write_image(p / "depth" / "000000.png", np.ones((H + 2, W), dtype=np.uint16))
    with pytest.raises(DatasetError, match=r"000000\.png: depth frame 0 has shape \(14, 16\)"):
        read_sequence(p)  # frame 0 is checked eagerly


def test_depth_of_the_wrong_dtype(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    write_image(p / "depth" / "000000.png", np.ones((H, W), dtype=np.uint8))
    with pytest.raises(DatasetError, match=r"depth/000000\.png: depth frame 0 is uint8.*uint16"):
        read_sequence(p)


def test_negative_width_box(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    lines = (p / "groundtruth.txt").read_text().splitlines()
    lines[2] = "3,4,-1,5"
    (p / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DatasetError, match=r"groundtruth\.txt: line 3 \(frame 2\): box 3,4,-1,5 has a non-positive"
    ):
        read_sequence(p)


def test_partly_nan_box_and_bad_line(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    gt = p / "groundtruth.txt"
    lines = gt.read_text().splitlines()
    gt.write_text("\n".join([*lines[:4], "1,nan,3,4"]) + "\n")
    with pytest.raises(DatasetError, match=r"line 5 \(frame 4\): box 1,nan,3,4 mixes nan"):
        read_sequence(p)
    gt.write_text("\n".join([*lines[:4], "1,2,3"]) + "\n")
    with pytest.raises(DatasetError, match=r"groundtruth\.txt: line 5: expected 4 values"):
        read_sequence(p)
    gt.write_text("\n".join([*lines[:4], "1,2,3,four"]) + "\n")
    with pytest.raises(DatasetError, match=r"groundtruth\.txt: line 5: not a number"):
        read_sequence(p)


def test_truncated_png(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    f = p / "tir" / "000004.png"
    f.write_bytes(f.read_bytes()[:100])
    seq = read_sequence(p)
    with pytest.raises(DatasetError, match=r"tir/000004\.png: truncated PNG"):
        seq.load("tir", 4)
    with pytest.raises(DatasetError, match=r"tir/000004\.png: truncated PNG"):
        read_sequence(p, check_all_frames=True)


def test_mismatched_counts(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    lines = (p / "groundtruth.txt").read_text().splitlines()
    (p / "groundtruth.txt").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(DatasetError, match=r"groundtruth\.txt: 4 boxes for 5 frames"):
        read_sequence(p)
    (p / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    write_image(p / "rgb" / "000005.png", np.zeros((H, W, 3), dtype=np.uint8))
    with pytest.raises(DatasetError, match=r"rgb/000005\.png: frame 5 beyond the 5 frames"):
        read_sequence(p)


def test_frame_names_must_be_exact(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    write_image(p / "tir" / "2.png", np.zeros((H, W), dtype=np.uint16))
    with pytest.raises(
        DatasetError, match=r"tir/2\.png: not a frame name \(frame 2 is 000002\.png\)"
    ):
        read_sequence(p)


def test_malformed_meta_json(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    text = (p / "meta.json").read_text()
    (p / "meta.json").write_text(text.replace('"fps": 12.5,', '"fps": 12.5'))
    with pytest.raises(DatasetError, match=r"meta\.json: invalid JSON at line \d+ column \d+"):
        read_sequence(p)


def test_modality_folders_must_match_meta(tiny_sequence: Make) -> None:
    p = tiny_sequence(no_rgb=True)
    (p / "rgb").mkdir()
    with pytest.raises(DatasetError, match=r"rgb: folder present but .*meta\.json 'modalities'"):
        read_sequence(p)
    (p / "rgb").rmdir()
    (p / "depth" / "000000.png").rename(p / "depth.png")
    for f in (p / "depth").iterdir():
        f.unlink()
    (p / "depth").rmdir()
    with pytest.raises(DatasetError, match=r"depth: folder missing"):
        read_sequence(p)


def test_per_frame_file_must_match_meta(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    np.savez(p / "per_frame.npz", visible_fraction=np.zeros(N))
    with pytest.raises(DatasetError, match=r"per_frame\.npz: holds arrays \['visible_fraction'\]"):
        read_sequence(p)
    np.savez(
        p / "per_frame.npz",
        visible_fraction=np.zeros(N - 1),
        target_xyz_cam=np.zeros((N, 3)),
        occluded=np.zeros(N),
    )
    with pytest.raises(DatasetError, match=r"array 'visible_fraction' has shape \(4,\)"):
        read_sequence(p)
    meta = json.loads((p / "meta.json").read_text())
    meta["per_frame"] = None
    (p / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"per_frame\.npz: present but meta\.json declares no"):
        read_sequence(p)


# -- bad input on write ------------------------------------------------------------------------
def test_writer_refuses_what_it_cannot_store(tmp_path: Path) -> None:
    d = tiny_data()
    meta, gt = tiny_meta(), d["gt_xywh"]
    far = [np.full((H, W), 70.0, dtype=np.float32)] * N
    with pytest.raises(ValueError, match=r"depth frame 0 reaches 70\.000 m, beyond the 65\.535 m"):
        write_sequence(tmp_path / "a", meta, gt, d["tir"], far)
    neg = [np.full((H, W), -1.0, dtype=np.float32)] * N
    with pytest.raises(ValueError, match="depth frame 0 has negative or non-finite"):
        write_sequence(tmp_path / "b", meta, gt, d["tir"], neg)
    with pytest.raises(ValueError, match=r"tir frame 0 is uint8, meta declares 16-bit"):
        write_sequence(tmp_path / "c", meta, gt, [t.astype(np.uint8) for t in d["tir"]])
    with pytest.raises(ValueError, match=r"4 tir frames given for 5 frames"):
        write_sequence(tmp_path / "d", meta, gt, d["tir"][:4])
    with pytest.raises(ValueError, match=r"depth frame 1 has shape \(3, 3\)"):
        write_sequence(tmp_path / "e", meta, gt, d["tir"], [d["depth_m"][0], np.zeros((3, 3))])
    bad = gt.copy()
    bad[1] = [3, 4, -1, 5]
    with pytest.raises(ValueError, match=r"line 2 \(frame 1\): box 3,4,-1,5"):
        write_sequence(tmp_path / "f", meta, bad, d["tir"])
    with pytest.raises(ValueError, match=r"per-frame name 'file' must be an identifier"):
        write_sequence(tmp_path / "h", meta, gt, d["tir"], per_frame={"file": np.zeros(N)})
    with pytest.raises(ValueError, match=r"per-frame name 'a b' must be an identifier"):
        write_sequence(tmp_path / "h", meta, gt, d["tir"], per_frame={"a b": np.zeros(N)})
    write_sequence(tmp_path / "g", meta, gt, d["tir"])
    with pytest.raises(ValueError, match="already holds a sequence"):
        write_sequence(tmp_path / "g", meta, gt, d["tir"])
    (tmp_path / "g" / "meta.json").unlink()
    with pytest.raises(ValueError, match=r"g/tir: already holds frame files"):
        write_sequence(tmp_path / "g", meta, gt, d["tir"])


def test_larger_depth_scale_holds_far_ranges(tmp_path: Path) -> None:
    d = tiny_data()
    far = [np.full((H, W), 100.004, dtype=np.float32)] * N
    p = write_sequence(tmp_path / "s", tiny_meta(depth_scale_m=0.002), d["gt_xywh"], d["tir"], far)
    seq = read_sequence(p)
    assert seq.load("depth", 0)[0, 0] == np.float32(100.004)  # 50002 × 2 mm


def test_depth_to_metres_is_the_nearest_float32() -> None:
    from tirdtrack.io.sequence_folder import depth_to_metres

    raw = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    # Nearest float32 to k mm, via the float64 quotient (exact to well below float32 precision).
    expected = (np.arange(65536) / 1000.0).astype(np.float32).reshape(256, 256)
    np.testing.assert_array_equal(depth_to_metres(raw, 0.001), expected)
    assert depth_to_metres(np.array([[3]], dtype=np.uint16), 0.00025)[0, 0] == np.float32(0.00075)
    assert depth_to_metres(np.array([[7]], dtype=np.uint16), 0.003)[0, 0] == np.float32(0.021)


def test_sequences_pickle_for_loader_workers(tiny_sequence: Make) -> None:
    # DataLoader workers (spawn) receive sequences by pickling; loaders must survive it.
    import pickle

    seq = read_sequence(tiny_sequence())
    back = pickle.loads(pickle.dumps(seq))
    np.testing.assert_array_equal(back.load("depth", 4), seq.load("depth", 4))


finite = st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False)
positive = st.floats(1e-6, 1e6, allow_nan=False, allow_subnormal=False)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.one_of(st.tuples(finite, finite, positive, positive), st.none()), min_size=1, max_size=8
    )
)
def test_groundtruth_round_trip_property(tmp_path_factory: pytest.TempPathFactory, rows) -> None:
    gt = np.array([r if r is not None else (np.nan,) * 4 for r in rows], dtype=np.float64)
    p = write_groundtruth(tmp_path_factory.mktemp("gt") / "groundtruth.txt", gt)
    np.testing.assert_array_equal(read_groundtruth(p, n_frames=len(rows)), gt)


def test_per_frame_npz_faults_are_clean_errors(tiny_sequence: Make) -> None:
    import zipfile

    p = tiny_sequence()
    npz = p / "per_frame.npz"
    good = npz.read_bytes()
    meta = json.loads((p / "meta.json").read_text())
    keys = meta["per_frame"]["arrays"]
    npz.write_bytes(good[: len(good) // 2])  # truncated: the central directory is gone
    with pytest.raises(DatasetError, match=r"per_frame\.npz: not a readable \.npz"):
        read_sequence(p)
    npz.write_bytes(b"PK\x05\x06" + b"\x00" * 18)  # a valid, empty zip
    with pytest.raises(DatasetError, match=r"per_frame\.npz: holds arrays \[\], meta\.json"):
        read_sequence(p)
    for bad in (
        np.array(["a"] * N),
        np.ones(N, np.complex64),
        np.array([np.datetime64("2020-01-01")] * N),
        np.zeros(N, dtype=[("a", "<f4"), ("b", "<i2")]),
    ):
        np.savez(npz, **{k: (bad if k == keys[0] else np.zeros(N)) for k in keys})
        with pytest.raises(DatasetError, match=rf"per_frame\.npz: array '{keys[0]}\.npy': array"):
            read_sequence(p)
    # a header that claims a huge shape: refused before allocation
    np.savez(npz, **{k: np.zeros(N) for k in keys})
    with zipfile.ZipFile(npz) as z:
        members = {n: z.read(n) for n in z.namelist()}
    first = f"{keys[0]}.npy"
    members[first] = members[first].replace(b"(5,)", b"(99999999999,)")
    with zipfile.ZipFile(npz, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    with pytest.raises(DatasetError, match=r"header claims shape \(99999999999,\)"):
        read_sequence(p)


def test_per_frame_file_is_confined_to_the_folder(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    meta = json.loads((p / "meta.json").read_text())
    meta["per_frame"]["file"] = "../per_frame.npz"
    (p / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"'per_frame\.file' must be a plain \.npz file name"):
        read_sequence(p)


def test_png_header_claiming_a_huge_image_is_refused_before_decoding(tmp_path: Path) -> None:
    import struct
    import zlib

    from tirdtrack.io.images import read_image

    ihdr = struct.pack(">IIBBBBB", 65535, 65535, 16, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    png = (
        b"\x89PNG\r\n\x1a\n"
        + struct.pack(">I", len(ihdr))
        + chunk
        + struct.pack(">I", zlib.crc32(chunk))
        + b"\x00\x00\x00\x00IEND\xaeB`\x82"
    )
    (tmp_path / "big.png").write_bytes(png)
    with pytest.raises(DatasetError, match=r"big\.png: header claims image size 65535x65535"):
        read_image(tmp_path / "big.png")
    (tmp_path / "dir.png").mkdir()
    with pytest.raises(DatasetError, match=r"dir\.png: file is not a regular file"):
        read_image(tmp_path / "dir.png")


def test_groundtruth_that_is_a_folder_or_a_symlink_loop(tiny_sequence: Make) -> None:
    p = tiny_sequence()
    gt = p / "groundtruth.txt"
    gt.unlink()
    gt.mkdir()
    with pytest.raises(DatasetError, match=r"groundtruth\.txt: file is not a regular file"):
        read_sequence(p)
    gt.rmdir()
    gt.symlink_to(gt)
    with pytest.raises(DatasetError, match=r"groundtruth\.txt: cannot open file: Too many levels"):
        read_sequence(p)


def test_sequence_writer_frames_in_any_order_then_finish(tmp_path: Path) -> None:
    """Frames written out of order (as parallel workers do) read back like write_sequence's;
    finish refuses a sequence with a frame missing and writes no meta.json."""
    from tirdtrack.io.sequence_folder import SequenceWriter

    meta = tiny_meta()
    n = meta.n_frames
    w = SequenceWriter(tmp_path / "s", meta, ("tir",))
    frames = [np.full((meta.height, meta.width), 100 * (i + 1), np.uint16) for i in range(n)]
    for i in range(n - 1, -1, -1):
        if i == 1:
            continue
        w.write_frame("tir", i, frames[i])
    gt = np.array([[1.0, 2.0, 3.0, 4.0]] * n)
    with pytest.raises(ValueError, match="tir frame 1 was never written"):
        w.finish(gt)
    assert not (tmp_path / "s" / "meta.json").exists()
    with pytest.raises(ValueError, match=f"frame {n} outside"):
        w.write_frame("tir", n, frames[0])
    with pytest.raises(ValueError, match="depth is not a declared modality"):
        w.write_frame("depth", 0, np.zeros((meta.height, meta.width), np.float32))
    w.write_frame("tir", 1, frames[1])
    w.finish(gt)
    seq = read_sequence(tmp_path / "s", check_all_frames=True)
    for i in range(n):
        np.testing.assert_array_equal(seq.frame(i).tir, frames[i])
