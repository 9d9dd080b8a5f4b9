"""The in-memory Sequence: lazy loading, absent frames, modality bookkeeping, validation."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.sequence import Frame, Sequence, SequenceMeta, TirEncoding


def _seq(n: int = 4, **kw) -> tuple[Sequence, list[int]]:
    calls: list[int] = []

    def tir(i: int) -> np.ndarray:
        calls.append(i)
        return np.full((6, 8), i, dtype=np.uint16)

    gt = np.array([[1, 2, 3, 4]] * n, dtype=float)
    gt[2] = np.nan
    meta = SequenceMeta(name="s", n_frames=n, width=8, height=6, **kw)
    return Sequence(meta, gt, {"tir": tir}, per_frame={"vis": np.ones(n)}), calls


def test_lazy_and_modalities() -> None:
    seq, calls = _seq()
    assert calls == []
    assert seq.modalities == ("tir",)
    assert not seq.has("depth") and seq.load("depth", 0) is None
    f = seq.frame(3)
    assert calls == [3] and f.tir is not None and int(f.tir[0, 0]) == 3 and f.depth_m is None
    assert seq.frame(-1).index == 3
    assert seq.absent.tolist() == [False, False, True, False]
    assert seq.visible_indices.tolist() == [0, 1, 3]
    assert seq.t_ns(2) == 80_000_000  # 25 fps default
    with pytest.raises(IndexError, match="out of range"):
        seq.frame(4)
    with pytest.raises(KeyError):
        seq.load("thermal", 0)


def test_validation() -> None:
    meta = SequenceMeta(name="s", n_frames=3, width=8, height=6)
    with pytest.raises(ValueError, match="3 frames"):
        Sequence(meta, np.zeros((2, 4)), {})
    with pytest.raises(ValueError, match="per-frame 'v'"):
        Sequence(meta, np.zeros((3, 4)), {}, per_frame={"v": np.zeros(5)})
    with pytest.raises(ValueError, match="timestamps"):
        SequenceMeta(name="s", n_frames=3, width=8, height=6, t_ns=(1, 2))
    with pytest.raises(ValueError, match="bit_depth"):
        TirEncoding(bit_depth=12)


def test_counts_to_celsius() -> None:
    enc = TirEncoding(16, "raw", counts_to_c_gain=0.01, counts_to_c_offset=-273.15)
    np.testing.assert_allclose(
        enc.counts_to_c(np.array([30815], dtype=np.uint16)), [35.0], atol=1e-3
    )
    with pytest.raises(ValueError, match="calibration"):
        TirEncoding().counts_to_c(np.zeros(1))


def test_frame_is_a_mapping_over_present_modalities():
    tir = np.zeros((4, 5), np.uint16)
    depth = np.ones((4, 5), np.float32)
    f = Frame(3, tir=tir, depth_m=depth)
    assert list(f) == ["tir", "depth"]  # table order, rgb absent
    assert len(f) == 2 and "depth" in f and "rgb" not in f and "nonsense" not in f
    assert f["depth"] is depth and dict(f)["tir"] is tir
    assert f.get("rgb") is None and f.get("rgb", 7) == 7
    with pytest.raises(KeyError, match="no 'rgb'"):
        f["rgb"]
    with pytest.raises(KeyError, match="unknown modality"):
        f.get("thermal")  # a typo is an error, not an absence
    assert list(Frame(0)) == [] and len(Frame(0)) == 0
