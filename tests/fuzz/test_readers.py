"""Fuzz every reader: mutated and generated inputs must be accepted or refused cleanly.

Each test starts from a valid file written by the project's own writer (the seed), and feeds
the reader Hypothesis-generated variants: byte mutations (bit flips, truncation, insertion,
deletion, repetition), header lies (PNG IHDR, .npy shape/dtype) and type swaps (any value of a
JSON/YAML document replaced by a hostile one, or dropped). ``harness.check`` fails the test on
any outcome other than acceptance or a one-line error naming the file.
"""

from __future__ import annotations

import io
import json
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.transforms import RigidTransform, rot_z
from tirdtrack.io.calibration import Calibration, load_calibration, save_calibration
from tirdtrack.io.dataset import read_dataset_list, write_dataset_list
from tirdtrack.io.images import read_image
from tirdtrack.io.meta import read_meta
from tirdtrack.io.pointcloud import read_kitti_bin, read_npy, read_pcd
from tirdtrack.io.results import SequenceResult, read_results, write_results
from tirdtrack.io.sequence_folder import read_groundtruth, read_sequence, write_sequence

from ..io.tinyseq import N, tiny_data, tiny_meta
from .harness import (
    FUZZ,
    HOSTILE,
    MUTATIONS,
    check,
    drop,
    mutate,
    paths_of,
    png_with_header,
    swap,
    write,
)


@dataclass(frozen=True, repr=False)
class Seeds:
    root: Path
    seq: Path  # a valid sequence folder (every modality, per-frame arrays)
    meta: bytes
    meta_doc: dict
    groundtruth: bytes
    png16: bytes
    png_rgb: bytes
    npz: bytes
    npy: bytes
    kitti: bytes
    calib: bytes
    calib_doc: dict
    results: dict[str, bytes]
    list_txt: bytes

    def __repr__(self) -> str:  # Hypothesis prints the arguments of a failing example
        return f"Seeds({self.root})"


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> Seeds:
    root = tmp_path_factory.mktemp("fuzzseeds")
    d = tiny_data(0)
    seq = write_sequence(
        root / "data" / "tiny",
        tiny_meta("tiny"),
        d["gt_xywh"],  # type: ignore[arg-type]
        d["tir"],  # type: ignore[arg-type]
        d["depth_m"],  # type: ignore[arg-type]
        d["rgb"],  # type: ignore[arg-type]
        per_frame=d["per_frame"],  # type: ignore[arg-type]
    )
    write_dataset_list(root / "data", ["tiny"])
    buf = io.BytesIO()
    np.save(buf, np.random.default_rng(0).normal(size=(50, 4)).astype(np.float32))
    cam = PinholeCamera(274.5, 275.0, 127.2, 95.8, 256, 192, (-0.2, 0.05, 0.001, 0.0, 0.0))
    R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]) @ rot_z(0.03)
    calib = save_calibration(root / "c.yaml", Calibration(cam, RigidTransform(R, [0.0, 0.1, 0]), 5))
    res_dir = root / "res"
    boxes = np.array(d["gt_xywh"], dtype=np.float64)  # type: ignore[call-overload]
    boxes[np.isnan(boxes)] = 1.0
    write_results(
        res_dir, "s", SequenceResult(boxes, np.linspace(0, 1, N), np.full(N, 0.01), np.ones(N))
    )
    return Seeds(
        root=root,
        seq=seq,
        meta=(seq / "meta.json").read_bytes(),
        meta_doc=json.loads((seq / "meta.json").read_text()),
        groundtruth=(seq / "groundtruth.txt").read_bytes(),
        png16=(seq / "tir" / "000000.png").read_bytes(),
        png_rgb=(seq / "rgb" / "000000.png").read_bytes(),
        npz=(seq / "per_frame.npz").read_bytes(),
        npy=buf.getvalue(),
        kitti=np.random.default_rng(1).normal(size=(30, 4)).astype("<f4").tobytes(),
        calib=calib.read_bytes(),
        calib_doc=yaml.safe_load(calib.read_text()),
        results={p.name: p.read_bytes() for p in res_dir.iterdir()},
        list_txt=(root / "data" / "list.txt").read_bytes(),
    )


def _scratch() -> tempfile.TemporaryDirectory[str]:
    return tempfile.TemporaryDirectory(prefix="tirdfuzz")


def _seq_copy(seeds: Seeds, d: Path) -> Path:
    return Path(shutil.copytree(seeds.seq, d / "tiny"))


# -- meta.json -----------------------------------------------------------------------------------
@FUZZ
@given(ops=MUTATIONS)
def test_meta_json_bytes(seeds: Seeds, ops: list) -> None:
    with _scratch() as d:
        p = write(Path(d) / "meta.json", mutate(seeds.meta, ops))
        check("meta.json", lambda: read_meta(p), (p,))


@FUZZ
@given(data=st.data())
def test_meta_json_values(seeds: Seeds, data: st.DataObject) -> None:
    path = data.draw(st.sampled_from(paths_of(seeds.meta_doc)))
    doc = (
        drop(seeds.meta_doc, path)
        if path and data.draw(st.booleans(), "drop")
        else swap(seeds.meta_doc, path, data.draw(HOSTILE, "value"))
    )
    with _scratch() as d:
        p = write(Path(d) / "meta.json", json.dumps(doc).encode())
        check("meta.json", lambda: read_meta(p), (p,))


# -- groundtruth.txt and list.txt --------------------------------------------------------------
@FUZZ
@given(ops=MUTATIONS)
def test_groundtruth_bytes(seeds: Seeds, ops: list) -> None:
    with _scratch() as d:
        p = write(Path(d) / "groundtruth.txt", mutate(seeds.groundtruth, ops))
        check("groundtruth.txt", lambda: read_groundtruth(p, n_frames=N), (p,))


@FUZZ
@given(
    ops=MUTATIONS, names=st.lists(st.sampled_from(["tiny", "../x", "", "a/b", "#c"]), max_size=3)
)
def test_list_txt(seeds: Seeds, ops: list, names: list) -> None:
    with _scratch() as d:
        root = Path(d)
        (root / "tiny").mkdir()
        text = mutate(seeds.list_txt, ops) + "".join(n + "\n" for n in names).encode()
        p = write(root / "list.txt", text)
        check("list.txt", lambda: read_dataset_list(root), (p,))


# -- images --------------------------------------------------------------------------------------
@FUZZ
@given(ops=MUTATIONS, rgb=st.booleans())
def test_png_bytes(seeds: Seeds, ops: list, rgb: bool) -> None:
    with _scratch() as d:
        p = write(Path(d) / "f.png", mutate(seeds.png_rgb if rgb else seeds.png16, ops))
        check("PNG frame", lambda: read_image(p), (p,))


@FUZZ
@given(
    w=st.one_of(st.integers(0, 40), st.sampled_from([65535, 100000, 2**31 - 1, 2**32 - 1])),
    h=st.one_of(st.integers(0, 40), st.sampled_from([65535, 100000, 2**31 - 1, 2**32 - 1])),
    bits=st.sampled_from([1, 2, 4, 8, 16, 3, 0, 255]),
    color=st.sampled_from([0, 2, 3, 4, 6, 1, 7]),
)
def test_png_header_lies(seeds: Seeds, w: int, h: int, bits: int, color: int) -> None:
    with _scratch() as d:
        p = write(Path(d) / "f.png", png_with_header(seeds.png16, w, h, bits, color))
        check("PNG frame", lambda: read_image(p), (p,))


# -- sequence folder (frames, per_frame.npz) read whole, as track/inspect do ------------------
@FUZZ
@given(
    ops=MUTATIONS,
    which=st.sampled_from(
        ["tir/000000.png", "depth/000000.png", "rgb/000000.png", "tir/000003.png"]
    ),
)
def test_sequence_frames(seeds: Seeds, ops: list, which: str) -> None:
    with _scratch() as d:
        seq = _seq_copy(seeds, Path(d))
        f = seq / which
        write(f, mutate(f.read_bytes(), ops))
        check("sequence folder", lambda: read_sequence(seq, check_all_frames=True), (seq,))


@FUZZ
@given(ops=MUTATIONS)
def test_per_frame_npz_bytes(seeds: Seeds, ops: list) -> None:
    with _scratch() as d:
        seq = _seq_copy(seeds, Path(d))
        write(seq / "per_frame.npz", mutate(seeds.npz, ops))
        check("per_frame.npz", lambda: read_sequence(seq), (seq,))


_DESCR = st.sampled_from(
    ["<f8", "<f4", "|b1", "<i8", "|u1", ">f8", "<U1", "|S3", "|O", "<c8", "<M8[D]", "<m8[s]", "|V8"]
)
_SHAPE = st.lists(
    st.one_of(st.integers(0, 8), st.sampled_from([N, 2**31, 2**40, 10**15])), max_size=3
).map(tuple)


def _npy_with_header(data: bytes, descr: object, shape: tuple, fortran: bool) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        out, {"descr": descr, "fortran_order": fortran, "shape": shape}
    )
    body = data[data.index(b"\n", 8) + 1 :]
    return out.getvalue() + body


@FUZZ
@given(
    descr=st.one_of(_DESCR, st.just([("x", "<f4"), ("y", "<f4")])),
    shape=_SHAPE,
    fortran=st.booleans(),
)
def test_per_frame_npz_header_lies(
    seeds: Seeds, descr: object, shape: tuple, fortran: bool
) -> None:
    with _scratch() as d:
        seq = _seq_copy(seeds, Path(d))
        with zipfile.ZipFile(io.BytesIO(seeds.npz)) as z:
            members = {n: z.read(n) for n in z.namelist()}
        first = sorted(members)[0]
        members[first] = _npy_with_header(members[first], descr, shape, fortran)
        with zipfile.ZipFile(seq / "per_frame.npz", "w") as z:
            for n, b in members.items():
                z.writestr(n, b)
        check("per_frame.npz", lambda: read_sequence(seq), (seq,))


# -- point clouds ------------------------------------------------------------------------------
@FUZZ
@given(ops=MUTATIONS)
def test_npy_cloud_bytes(seeds: Seeds, ops: list) -> None:
    with _scratch() as d:
        p = write(Path(d) / "c.npy", mutate(seeds.npy, ops))
        check(".npy cloud", lambda: read_npy(p), (p,))


@FUZZ
@given(
    descr=st.one_of(_DESCR, st.just([("x", "<f4"), ("y", "<f4"), ("z", "<f4")])),
    shape=_SHAPE,
    fortran=st.booleans(),
)
def test_npy_cloud_header_lies(seeds: Seeds, descr: object, shape: tuple, fortran: bool) -> None:
    with _scratch() as d:
        p = write(Path(d) / "c.npy", _npy_with_header(seeds.npy, descr, shape, fortran))
        check(".npy cloud", lambda: read_npy(p), (p,))


@FUZZ
@given(ops=MUTATIONS)
def test_kitti_bin_bytes(seeds: Seeds, ops: list) -> None:
    with _scratch() as d:
        p = write(Path(d) / "c.bin", mutate(seeds.kitti, ops))
        check("KITTI .bin cloud", lambda: read_kitti_bin(p), (p,))


# -- calibration YAML ----------------------------------------------------------------------------
@FUZZ
@given(ops=MUTATIONS)
def test_calibration_bytes(seeds: Seeds, ops: list) -> None:
    with _scratch() as d:
        p = write(Path(d) / "c.yaml", mutate(seeds.calib, ops))
        check("calibration YAML", lambda: load_calibration(p), (p,))


@FUZZ
@given(data=st.data())
def test_calibration_values(seeds: Seeds, data: st.DataObject) -> None:
    path = data.draw(st.sampled_from(paths_of(seeds.calib_doc)))
    doc = (
        drop(seeds.calib_doc, path)
        if path and data.draw(st.booleans(), "drop")
        else swap(seeds.calib_doc, path, data.draw(HOSTILE, "value"))
    )
    with _scratch() as d:
        p = write(Path(d) / "c.yaml", yaml.safe_dump(doc).encode())
        check("calibration YAML", lambda: load_calibration(p), (p,))


@FUZZ
@given(depth=st.integers(30, 3000), alias=st.booleans())
def test_calibration_nesting_and_aliases(depth: int, alias: bool) -> None:
    if alias:  # "billion laughs": each level refers to the previous one nine times
        lines = ["a0: &a0 [x]"] + [
            f"a{i}: &a{i} [{', '.join(f'*a{i - 1}' for _ in range(9))}]" for i in range(1, 12)
        ]
        text = "\n".join(lines) + "\ncamera: *a11\n"
    else:
        text = "camera: " + "[" * depth + "]" * depth + "\n"
    with _scratch() as d:
        p = write(Path(d) / "c.yaml", text.encode())
        check("calibration YAML", lambda: load_calibration(p), (p,))


# -- results files -------------------------------------------------------------------------------
@FUZZ
@given(
    ops=MUTATIONS,
    which=st.sampled_from(["s.txt", "s_confidence.value", "s_time.txt", "s_range.txt"]),
)
def test_results_bytes(seeds: Seeds, ops: list, which: str) -> None:
    with _scratch() as d:
        root = Path(d)
        for name, b in seeds.results.items():
            write(root / name, mutate(b, ops) if name == which else b)
        check("result files", lambda: read_results(root, "s", n_frames=N), (root / which,))


@pytest.fixture(scope="module")
def pcd_seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    from pypcd4 import Encoding, PointCloud

    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.normal(size=(20, 3)), rng.uniform(0, 100, 20)]).astype(np.float32)
    out = {}
    for enc in ("ASCII", "BINARY", "BINARY_COMPRESSED"):
        p = tmp_path_factory.mktemp("fuzzpcd") / f"{enc}.pcd"
        PointCloud.from_xyzi_points(pts).save(p, encoding=getattr(Encoding, enc))
        out[enc] = p.read_bytes()
    return out


_PCD_LIES = st.sampled_from(
    [b"POINTS 20", b"POINTS 99999999999", b"WIDTH 99999999999", b"SIZE 4 4 4 4", b"SIZE 8 1 2 4"]
)


@FUZZ
@given(
    ops=MUTATIONS,
    enc=st.sampled_from(["ASCII", "BINARY", "BINARY_COMPRESSED"]),
    lie=st.one_of(st.none(), _PCD_LIES),
)
def test_pcd_cloud(pcd_seeds: dict[str, bytes], ops: list, enc: str, lie: bytes | None) -> None:
    data = pcd_seeds[enc]
    if lie is not None:  # a header line that lies (point count, field sizes)
        key = lie.split(b" ")[0]
        lines = data.split(b"\n")
        data = b"\n".join(lie if ln.startswith(key + b" ") else ln for ln in lines)
    else:
        data = mutate(data, ops)
    with _scratch() as d:
        p = write(Path(d) / "c.pcd", data)
        check("PCD cloud", lambda: read_pcd(p), (p,))
