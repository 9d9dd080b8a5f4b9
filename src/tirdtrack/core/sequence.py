"""The shared vocabulary of a tracking sequence: ``Frame``, ``SequenceMeta`` and ``Sequence``.

One ``Sequence`` type serves training, tracking and evaluation alike (pytracking keeps separate
dataset classes for training and evaluation; we do not). Frames load lazily through loader
callables supplied by the reader in ``io/``, so a dataset of thousands of sequences costs nothing
until a frame is touched. A modality that a sequence lacks is ``None`` — never invented.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .camera import MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, PinholeCamera, image_size_fault
from .depth import DEPTH_SCALE_M
from .modalities import MODALITIES, MODALITY_SPECS, modality_spec
from .transforms import RigidTransform

__all__ = [
    "MAX_FRAMES",
    "MAX_IMAGE_PIXELS",
    "MAX_IMAGE_SIDE",
    "MAX_NAME_LEN",
    "MODALITIES",
    "Frame",
    "Sequence",
    "SequenceMeta",
    "TirEncoding",
    "sequence_name_fault",
]

SCHEMA_VERSION = 1

# Limits (docs/dataset-format.md, "Limits"): checked before anything is allocated, so a file that
# claims a 100000x100000 camera or 10^12 frames fails with a message instead of a MemoryError.
#: longest sequence name; result files append up to 17 characters and most filesystems stop at 255.
MAX_NAME_LEN = 200
#: longest sequence (frame files are named with 6 digits).
MAX_FRAMES = 1_000_000


def sequence_name_fault(name: object) -> str | None:
    """Why ``name`` cannot name a sequence, or ``None`` if it can.

    A sequence name becomes a file name (``<results>/<name>.txt``), so it must be a single path
    component: non-empty, at most :data:`MAX_NAME_LEN` characters, no ``/`` or ``\\``, no control
    characters, not ``.``/``..`` and not starting with ``.`` (hidden and temporary files).
    """
    if not isinstance(name, str):
        return f"sequence name must be a string, got {type(name).__name__}"
    if not name or not name.strip():
        return "sequence name is empty"
    if len(name) > MAX_NAME_LEN:
        return f"sequence name has {len(name)} characters (at most {MAX_NAME_LEN})"
    if "/" in name or "\\" in name:
        return f"sequence name {name!r} contains a path separator (it must be one path component)"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return f"sequence name {name!r} contains a control character"
    if name.startswith("."):
        return f"sequence name {name!r} starts with '.' (reserved for hidden and temporary files)"
    if name != name.strip():
        return f"sequence name {name!r} starts or ends with whitespace"
    return None


@dataclass(frozen=True)
class TirEncoding:
    """How thermal pixels are stored.

    ``kind`` is ``"raw"`` (sensor counts, usually 16-bit, linear in radiance) or ``"agc"`` (the
    camera's 8-bit automatic-gain video). For raw counts a linear approximation
    ``temp_c = counts * counts_to_c_gain + counts_to_c_offset`` may be given.
    """

    bit_depth: int = 16
    kind: str = "raw"
    counts_to_c_gain: float | None = None
    counts_to_c_offset: float | None = None

    def __post_init__(self) -> None:
        if self.bit_depth not in (8, 16):
            raise ValueError(f"tir encoding: bit_depth must be 8 or 16, got {self.bit_depth}")
        if self.kind not in ("raw", "agc"):
            raise ValueError(f"tir encoding: kind must be 'raw' or 'agc', got {self.kind!r}")

    @property
    def max_value(self) -> int:
        return (1 << self.bit_depth) - 1

    def counts_to_c(self, counts: np.ndarray) -> np.ndarray:
        if self.counts_to_c_gain is None or self.counts_to_c_offset is None:
            raise ValueError("tir encoding: no counts → °C calibration declared")
        return counts.astype(np.float32) * self.counts_to_c_gain + self.counts_to_c_offset


@dataclass(frozen=True)
class SequenceMeta:
    """Everything ``meta.json`` declares about a sequence (see ``docs/dataset-format.md``)."""

    name: str
    n_frames: int
    width: int
    height: int
    fps: float = 25.0
    t_ns: tuple[int, ...] = ()
    tir: TirEncoding | None = field(default_factory=TirEncoding)
    depth_scale_m: float = DEPTH_SCALE_M
    depth_kind: str = "sparse"
    camera: PinholeCamera | None = None
    T_cam_lidar: RigidTransform | None = None
    tags: tuple[str, ...] = ()
    attributes: Mapping[str, Any] = field(default_factory=dict)
    provenance: Mapping[str, Any] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self) -> None:
        fault = sequence_name_fault(self.name)
        if fault is not None:
            raise ValueError(f"meta: {fault}")
        if not 0 <= self.n_frames <= MAX_FRAMES:
            raise ValueError(
                f"meta {self.name}: n_frames must be in 0..{MAX_FRAMES}, got {self.n_frames}"
            )
        size_fault = image_size_fault(self.width, self.height)
        if size_fault is not None:
            raise ValueError(f"meta {self.name}: {size_fault}")
        # fps divides every derived timestamp (t_ns(i) = i * 1e9 / fps): 0, NaN, inf fail here.
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"meta {self.name}: fps must be a finite number > 0, got {self.fps}")
        if not (math.isfinite(self.depth_scale_m) and self.depth_scale_m > 0):
            raise ValueError(
                f"meta {self.name}: depth_scale_m must be a finite number > 0, "
                f"got {self.depth_scale_m}"
            )
        if self.t_ns and len(self.t_ns) != self.n_frames:
            raise ValueError(
                f"meta {self.name}: {len(self.t_ns)} timestamps for {self.n_frames} frames"
            )
        if self.depth_kind not in ("sparse", "completed", "dense"):
            raise ValueError(f"meta {self.name}: depth_kind must be sparse|completed|dense")


@dataclass(eq=False)
class Frame(Mapping[str, np.ndarray]):
    """One time step, all modalities co-registered to the thermal image.

    ``tir``: ``(H, W)`` uint16 raw counts or uint8 AGC; ``depth_m``: ``(H, W)`` float32 metres,
    0 = no return; ``rgb``: ``(H, W, 3)`` uint8 RGB order. Absent modalities are ``None``.

    A frame is also a read-only mapping from modality name (``core.modalities``) to array over
    the modalities it *has*, in the table's order: ``frame["depth"]``, ``"depth" in frame``,
    ``dict(frame)``, ``frame.get("rgb")`` (``None`` when absent). Code that loops over modalities
    uses the mapping, so a new modality is one table entry, not a new branch.
    """

    index: int
    t_ns: int = 0
    tir: np.ndarray | None = None
    depth_m: np.ndarray | None = None
    rgb: np.ndarray | None = None

    def __getitem__(self, modality: str) -> np.ndarray:
        value: np.ndarray | None = getattr(self, modality_spec(modality).frame_field)
        if value is None:
            raise KeyError(f"frame {self.index} has no {modality!r}")
        return value

    def __iter__(self) -> Iterator[str]:
        return (
            name
            for name, spec in MODALITY_SPECS.items()
            if getattr(self, spec.frame_field) is not None
        )

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __contains__(self, modality: object) -> bool:
        spec = MODALITY_SPECS.get(modality) if isinstance(modality, str) else None
        return spec is not None and getattr(self, spec.frame_field) is not None

    def get(self, modality: str, default: Any = None) -> Any:  # type: ignore[override]
        """The array of ``modality`` (a ``core.modalities`` name), ``default`` when absent.

        Raises:
            KeyError: ``modality`` is not a known modality name at all (a typo, not an absence).
        """
        value = getattr(self, modality_spec(modality).frame_field)
        return default if value is None else value


Loader = Callable[[int], np.ndarray]


class Sequence:
    """A tracking sequence with lazily loaded frames and per-frame ground truth.

    Args:
        meta: the sequence's declared metadata.
        gt_xywh: ``(N, 4)`` float64 boxes, ``nan`` rows where the target is absent.
        loaders: modality → callable ``index -> array`` (omit modalities the sequence lacks).
        per_frame: optional named per-frame arrays with first axis ``N`` (e.g. ``visible_fraction``,
            ``target_xyz_cam``, ``occlusion``), kept alongside the boxes.
        path: folder the sequence was read from, for messages.
    """

    def __init__(
        self,
        meta: SequenceMeta,
        gt_xywh: np.ndarray,
        loaders: Mapping[str, Loader],
        per_frame: Mapping[str, np.ndarray] | None = None,
        path: str | None = None,
    ) -> None:
        gt = np.asarray(gt_xywh, dtype=np.float64).reshape(-1, 4)
        if gt.shape[0] != meta.n_frames:
            raise ValueError(
                f"{path or meta.name}: ground truth has {gt.shape[0]} rows for "
                f"{meta.n_frames} frames"
            )
        for m in loaders:
            if m not in MODALITIES:
                raise ValueError(f"{path or meta.name}: unknown modality {m!r}")
        self.meta = meta
        self.gt_xywh = gt
        self._loaders = dict(loaders)
        self.per_frame = {k: np.asarray(v) for k, v in (per_frame or {}).items()}
        for k, v in self.per_frame.items():
            if v.shape[0] != meta.n_frames:
                raise ValueError(
                    f"{path or meta.name}: per-frame '{k}' has {v.shape[0]} rows for "
                    f"{meta.n_frames} frames"
                )
        self.path = path

    # -- basics ----------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.meta.name

    def __len__(self) -> int:
        return self.meta.n_frames

    def __repr__(self) -> str:
        return (
            f"Sequence({self.name!r}, frames={len(self)}, "
            f"size={self.meta.width}x{self.meta.height}, "
            f"modalities={self.modalities})"
        )

    @property
    def modalities(self) -> tuple[str, ...]:
        return tuple(m for m in MODALITIES if m in self._loaders)

    def has(self, modality: str) -> bool:
        return modality in self._loaders

    @property
    def absent(self) -> np.ndarray:
        """``(N,)`` bool, True where the target is absent (``nan`` ground truth)."""
        return ~np.all(np.isfinite(self.gt_xywh), axis=1)

    @property
    def visible_indices(self) -> np.ndarray:
        return np.flatnonzero(~self.absent)

    def t_ns(self, index: int) -> int:
        if self.meta.t_ns:
            return int(self.meta.t_ns[index])
        return round(index * 1e9 / self.meta.fps)

    # -- frames ----------------------------------------------------------------------------------
    def _check_index(self, index: int) -> int:
        i = int(index)
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(f"{self.name}: frame {index} out of range (0..{len(self) - 1})")
        return i

    def load(self, modality: str, index: int) -> np.ndarray | None:
        """One modality of one frame, or ``None`` if the sequence lacks that modality."""
        loader = self._loaders.get(modality)
        if loader is None:
            if modality not in MODALITIES:
                raise KeyError(f"unknown modality {modality!r}; expected one of {MODALITIES}")
            return None
        return loader(self._check_index(index))

    def frame(self, index: int, modalities: tuple[str, ...] | None = None) -> Frame:
        """Load a :class:`Frame`; ``modalities`` restricts which ones are read (default: all)."""
        i = self._check_index(index)
        wanted = self.modalities if modalities is None else modalities
        data = {
            spec.frame_field: self.load(m, i) if m in wanted else None
            for m, spec in MODALITY_SPECS.items()
        }
        return Frame(i, self.t_ns(i), **data)

    def __iter__(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield self.frame(i)
