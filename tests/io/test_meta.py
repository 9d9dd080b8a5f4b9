"""meta.json: exact round trip of every SequenceMeta field; malformed files name file and fault."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.core.sequence import SequenceMeta
from tirdtrack.io import DatasetError
from tirdtrack.io.meta import meta_from_dict, meta_to_dict, read_meta, write_meta

from .tinyseq import tiny_meta


def _assert_same(a: SequenceMeta, b: SequenceMeta) -> None:
    # Field by field: SequenceMeta holds numpy arrays (T_cam_lidar), so == on it is ambiguous.
    for name in SequenceMeta.__dataclass_fields__:
        va, vb = getattr(a, name), getattr(b, name)
        if name == "T_cam_lidar" and va is not None:
            np.testing.assert_array_equal(va.R, vb.R)
            np.testing.assert_array_equal(va.t, vb.t)
        else:
            assert va == vb, name
            assert type(va) is type(vb), name


def test_every_field_round_trips_exactly(tmp_path: Path) -> None:
    meta = tiny_meta()
    write_meta(tmp_path / "meta.json", meta, ("depth", "tir"), ("visible_fraction",))
    mf = read_meta(tmp_path / "meta.json")
    _assert_same(meta, mf.meta)
    assert mf.modalities == ("tir", "depth")  # canonical order, whatever order was given
    assert mf.per_frame_file == "per_frame.npz" and mf.per_frame_keys == ("visible_fraction",)
    assert meta_to_dict(mf.meta) == meta_to_dict(meta)
    # The awkward values survive: 0.04 gain, nanosecond stamps beyond 2**53, nested attributes.
    assert mf.meta.tir.counts_to_c_gain == 0.04
    assert mf.meta.t_ns[0] == 1_700_000_000_000_000_007
    assert mf.meta.attributes["scene"] == {"room": "lab", "lux": 0.5}


def test_minimal_meta_uses_defaults(tmp_path: Path) -> None:
    d = {
        "schema_version": 1,
        "name": "m",
        "n_frames": 2,
        "width": 4,
        "height": 3,
        "modalities": ["tir"],
    }
    (tmp_path / "meta.json").write_text(json.dumps(d))
    mf = read_meta(tmp_path / "meta.json")
    assert mf.meta == SequenceMeta("m", 2, 4, 3)
    assert mf.per_frame_file is None


def test_numpy_values_in_attributes_are_written_as_plain_json(tmp_path: Path) -> None:
    meta = tiny_meta(attributes={"n": np.int64(3), "v": np.array([1.5, 2.0])})
    write_meta(tmp_path / "meta.json", meta, ("tir",))
    assert read_meta(tmp_path / "meta.json").meta.attributes == {"n": 3, "v": [1.5, 2.0]}


def test_nan_attribute_is_refused_at_write(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not writable as JSON"):
        write_meta(tmp_path / "meta.json", tiny_meta(extra={"x": float("nan")}), ("tir",))


def _write_broken(tmp_path: Path, edit: dict, drop: str | None = None) -> Path:
    write_meta(tmp_path / "meta.json", tiny_meta(), ("tir",))
    d = json.loads((tmp_path / "meta.json").read_text())
    d.update(edit)
    if drop:
        del d[drop]
    (tmp_path / "meta.json").write_text(json.dumps(d, indent=2))
    return tmp_path / "meta.json"


def test_invalid_json_names_file_line_and_column(tmp_path: Path) -> None:
    p = tmp_path / "meta.json"
    p.write_text('{\n  "name": "x",\n  "n_frames": 5,,\n}\n')
    with pytest.raises(DatasetError, match=r"meta\.json: invalid JSON at line 3 column 17"):
        read_meta(p)


@pytest.mark.parametrize(
    ("edit", "drop", "message"),
    [
        ({}, "n_frames", r"meta\.json: missing key 'n_frames'"),
        ({}, "modalities", r"meta\.json: missing key 'modalities'"),
        ({"fsp": 25}, None, r"meta\.json: unknown key 'fsp'; did you mean fps"),
        ({"fps": "fast"}, None, r"meta\.json: key 'fps' must be int/float, got 'fast'"),
        ({"width": True}, None, r"meta\.json: key 'width' must be int"),
        ({"schema_version": 99}, None, r"meta\.json: schema_version 99 not supported"),
        ({"depth_scale_m": -1}, None, r"meta\.json: key 'depth_scale_m' must be a positive"),
        ({"modalities": ["tir", "sonar"]}, None, r"meta\.json: 'modalities' must be a list"),
        ({"t_ns": [1, 2]}, None, r"meta\.json: meta tiny: 2 timestamps for 5 frames"),
        (
            {"camera": {"fx": -1, "fy": 1, "cx": 1, "cy": 1, "width": 16, "height": 12}},
            None,
            r"meta\.json: camera: focal lengths must be positive",
        ),
        (
            {"camera": {"fx": 1, "fy": 1, "cx": 1, "width": 16, "height": 12}},
            None,
            r"meta\.json: 'camera' lacks cy",
        ),
        (
            {"T_cam_lidar": {"R": [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "t": [0, 0, 0]}},
            None,
            r"meta\.json: rotation: det\(R\)",
        ),
        ({"tir": {"bit_depth": 12}}, None, r"meta\.json: tir encoding: bit_depth must be 8 or 16"),
    ],
)
def test_malformed_meta_names_file_and_fault(
    tmp_path: Path, edit: dict, drop: str | None, message: str
) -> None:
    with pytest.raises(DatasetError, match=message):
        read_meta(_write_broken(tmp_path, edit, drop))


def test_meta_from_dict_is_inverse_of_meta_to_dict() -> None:
    meta = tiny_meta(tir=None, camera=None, T_cam_lidar=None, t_ns=())
    _assert_same(meta_from_dict(meta_to_dict(meta)), meta)


# -- hardening (issue 20): values the format documentation calls invalid are refused ------------
@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"name": "../../x"}, r"meta\.json: meta: sequence name '\.\./\.\./x' contains a path"),
        ({"name": "sub/dir"}, r"contains a path separator"),
        ({"name": "x" * 300}, r"sequence name has 300 characters \(at most 200\)"),
        ({"name": ".hidden"}, r"starts with '\.'"),
        ({"name": ""}, r"sequence name is empty"),
        ({"name": "a\nb"}, r"control character"),
        ({"fps": 0}, r"key 'fps' must be > 0, got 0"),
        ({"fps": -25}, r"key 'fps' must be > 0, got -25"),
        ({"fps": 1e999}, r"key 'fps' must be finite"),
        ({"fps": 10**400}, r"key 'fps' must be finite"),
        ({"t_ns": [5, 4, 6, 7, 8]}, r"'t_ns' must increase strictly: frame 1 \(4\) is not after"),
        ({"t_ns": [1, 1, 2, 3, 4]}, r"'t_ns' must increase strictly"),
        ({"t_ns": [0, 1, 2, 3, 2**70]}, r"'t_ns' holds a value outside the int64 range"),
        ({"depth_scale_m": 1e-320}, r"'depth_scale_m' must be a positive number"),
        ({"depth_scale_m": 1e308}, r"'depth_scale_m' must be a positive number"),
        ({"tir": {"counts_to_c_gain": False}}, r"'tir\.counts_to_c_gain' must be a number or null"),
        ({"tir": {"counts_to_c_gain": "0.04"}}, r"'tir\.counts_to_c_gain' must be a number"),
        ({"tir": {"bit_depth": True}}, r"'tir\.bit_depth' must be 8 or 16, got True"),
        ({"per_frame": []}, r"'per_frame' must be an object or null, got \[\]"),
        ({"per_frame": {"file": "../x.npz", "arrays": []}}, r"plain \.npz file name"),
        ({"per_frame": {"file": "p.npz", "arrays": [1]}}, r"list of identifier names"),
        ({"modalities": [{"a": 1}]}, r"'modalities' must be a list of distinct names"),
        ({"width": 100000, "height": 100000}, r"image size 100000x100000 outside the limits"),
        ({"n_frames": 10**12}, r"n_frames must be in 0\.\.1000000"),
    ],
)
def test_invalid_values_are_refused_naming_the_file(
    tmp_path: Path, edit: dict, message: str
) -> None:
    with pytest.raises(DatasetError, match=message) as info:
        read_meta(_write_broken(tmp_path, edit))
    assert str(tmp_path / "meta.json") in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("camera", "message"),
    [
        ({"width": "16"}, r"'camera\.width' must be an integer, got '16'"),
        ({"width": 16.5}, r"'camera\.width' must be an integer, got 16\.5"),
        ({"height": 0}, r"image size 16x0 outside the limits"),
        ({"fx": True}, r"'camera\.fx' must be a number, got True"),
        ({"dist": [0.1] * 6}, r"'camera\.dist' must be a list of at most 5 numbers"),
    ],
)
def test_invalid_camera_values_are_refused(tmp_path: Path, camera: dict, message: str) -> None:
    cam = {"fx": 20.0, "fy": 20.0, "cx": 7.5, "cy": 5.5, "width": 16, "height": 12, **camera}
    with pytest.raises(DatasetError, match=message):
        read_meta(_write_broken(tmp_path, {"camera": cam}))


def test_deep_nesting_and_size_and_bad_utf8_name_the_file(tmp_path: Path) -> None:
    p = _write_broken(tmp_path, {})
    d = json.loads(p.read_text())
    d["extra"] = {"deep": json.loads("[" * 40 + "]" * 40)}
    p.write_text(json.dumps(d))
    with pytest.raises(DatasetError, match=r"meta\.json: nested deeper than 32 levels"):
        read_meta(p)
    p.write_text('{"extra": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(DatasetError, match=r"meta\.json: JSON nested deeper than 32 levels"):
        read_meta(p)
    p.write_bytes(b'{"name": "\xff\xfe"}')
    with pytest.raises(DatasetError, match=r"meta\.json: file is not UTF-8 text"):
        read_meta(p)
    p.unlink()
    p.mkdir()
    with pytest.raises(DatasetError, match=r"meta\.json: file is not a regular file"):
        read_meta(p)
    p.rmdir()
    p.symlink_to(p)  # a symlink loop
    with pytest.raises(DatasetError, match=r"meta\.json: cannot open file: Too many levels"):
        read_meta(p)
