"""Datasets (a folder of sequences plus ``list.txt``), layout detection and sequence summaries.

``list.txt`` names one sequence folder per line, relative to the dataset folder, in the dataset's
order; blank lines and lines starting with ``#`` are ignored. GOT-10k splits ship the same file,
so :func:`read_dataset` reads them too: each listed folder is opened with :func:`open_sequence`,
which recognises the layout from the files present.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tirdtrack.core.atomic import atomic_write_text
from tirdtrack.core.errors import read_text_bounded
from tirdtrack.core.sequence import Sequence

from . import DatasetError
from .meta import META_FILE

__all__ = [
    "LAYOUTS",
    "LIST_FILE",
    "SequenceSummary",
    "detect_layout",
    "format_summary",
    "open_path",
    "open_sequence",
    "read_dataset",
    "read_dataset_list",
    "summarize_sequence",
    "write_dataset_list",
]

log = logging.getLogger(__name__)

LIST_FILE = "list.txt"
#: Layouts :func:`open_sequence` recognises, in the order they are tried.
LAYOUTS = ("tirdtrack", "rgbt234", "depthtrack", "lsotb", "got10k")


def detect_layout(path: str | Path) -> str:
    """Name the layout of a sequence folder (one of :data:`LAYOUTS`) or ``"dataset"``.

    Raises:
        DatasetError: not a folder, or no known layout matches (the message lists what was
            looked for).
    """
    root = Path(path)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a folder")
    # Most specific first: several layouts share groundtruth.txt, so the folders that only one
    # layout has decide before GOT-10k's bare groundtruth.txt + frames.
    if (root / META_FILE).is_file():
        return "tirdtrack"
    if (root / "infrared").is_dir() and ((root / "infrared.txt").is_file()):
        return "rgbt234"
    if (root / "color").is_dir() and (root / "depth").is_dir():
        return "depthtrack"
    if (root / "img").is_dir() and any(
        (root / f).is_file() for f in ("groundtruth_rect.txt", "groundtruth.txt")
    ):
        return "lsotb"
    if (root / "groundtruth.txt").is_file():
        return "got10k"
    if (root / LIST_FILE).is_file():
        return "dataset"
    hint = ""
    subdirs = sorted(p.name for p in root.iterdir() if p.is_dir())
    if any(
        (root / d / META_FILE).is_file()
        or (root / d / "groundtruth.txt").is_file()
        or (root / d / "groundtruth_rect.txt").is_file()
        or (root / d / "infrared.txt").is_file()
        for d in subdirs[:50]
    ):
        # A folder of sequences without list.txt: say how to make it a dataset, do not guess.
        hint = (
            f"; it looks like a folder of sequences: list them in {root / LIST_FILE} "
            "(tirdtrack.io.write_dataset_list) to read it as a dataset"
        )
    raise DatasetError(
        f"{root}: no known layout: expected {META_FILE} (tirdtrack), infrared/ + infrared.txt "
        "(RGBT234), color/ + depth/ (DepthTrack), img/ + groundtruth_rect.txt (LSOTB-TIR/PTB-TIR), "
        f"groundtruth.txt + frames (GOT-10k), or {LIST_FILE} (a dataset){hint}"
    )


def open_sequence(path: str | Path, check_all_frames: bool = False) -> Sequence:
    """Open one sequence folder of any known layout as a validated, lazily loaded ``Sequence``.

    Args:
        path: the sequence folder.
        check_all_frames: decode every frame now (project layout; foreign layouts decode each
            frame once to check it when this is set).

    Raises:
        DatasetError: unknown layout, a dataset folder instead of a sequence, or whatever the
            layout's reader finds wrong.
    """
    from . import foreign
    from .sequence_folder import read_sequence

    layout = detect_layout(path)
    if layout == "dataset":
        raise DatasetError(f"{path}: is a dataset ({LIST_FILE}), not a sequence; use read_dataset")
    if layout == "tirdtrack":
        return read_sequence(path, check_all_frames=check_all_frames)
    reader = {
        "rgbt234": foreign.read_rgbt234,
        "depthtrack": foreign.read_depthtrack,
        "lsotb": foreign.read_lsotb,
        "got10k": foreign.read_got10k,
    }[layout]
    seq = reader(path)
    if check_all_frames:
        for m in seq.modalities:
            for i in range(len(seq)):
                seq.load(m, i)
    return seq


def read_dataset_list(root: str | Path) -> list[str]:
    """Sequence names from ``root/list.txt``, each checked to be a folder under ``root``.

    Raises:
        DatasetError: missing ``list.txt``, a duplicate name, or a listed folder that does not
            exist (naming the line).
    """
    root = Path(root)
    path = root / LIST_FILE
    if not path.exists() and not path.is_symlink():
        raise DatasetError(f"{path}: file not found (a dataset folder needs one)")
    lines = read_text_bounded(path, 64 << 20).splitlines()
    names: list[str] = []
    seen: dict[str, int] = {}
    for i, raw in enumerate(lines):
        name = raw.strip()
        if not name or name.startswith("#"):
            continue
        if name in seen:
            raise DatasetError(f"{path}: line {i + 1}: {name!r} already listed (line {seen[name]})")
        if Path(name).is_absolute() or ".." in Path(name).parts:
            raise DatasetError(
                f"{path}: line {i + 1}: {name!r} leaves the dataset folder (names are relative "
                "to it, without '..')"
            )
        if not (root / name).is_dir():
            raise DatasetError(
                f"{path}: line {i + 1}: sequence folder {root / name} does not exist"
            )
        seen[name] = i + 1
        names.append(name)
    return names


def write_dataset_list(root: str | Path, names: Iterable[str]) -> Path:
    """Write ``root/list.txt`` naming the given sequence folders (which must exist) in order.

    Raises:
        ValueError: an empty, duplicate or multi-line name, or a folder that does not exist.
    """
    root = Path(root)
    out: list[str] = []
    for name in names:
        name = str(name)
        if not name.strip() or name != name.strip() or "\n" in name or name.startswith("#"):
            raise ValueError(f"{root / LIST_FILE}: invalid sequence name {name!r}")
        if name in out:
            raise ValueError(f"{root / LIST_FILE}: sequence {name!r} listed twice")
        if not (root / name).is_dir():
            raise ValueError(f"{root / LIST_FILE}: sequence folder {root / name} does not exist")
        out.append(name)
    path = root / LIST_FILE
    atomic_write_text(path, "".join(n + "\n" for n in out))
    return path


def read_dataset(root: str | Path, check_all_frames: bool = False) -> list[Sequence]:
    """Every sequence named in ``root/list.txt``, in order, each opened by :func:`open_sequence`."""
    root = Path(root)
    names = read_dataset_list(root)
    log.info("%s: dataset of %d sequences", root, len(names))
    return [open_sequence(root / n, check_all_frames) for n in names]


def open_path(path: str | Path, check_all_frames: bool = False) -> list[Sequence]:
    """A sequence folder (any layout) as a one-item list, a dataset folder's sequences, or the
    objects of a COCO detection file (``*.json``, :mod:`tirdtrack.io.coco`) as sequences."""
    from .coco import is_coco_file, read_coco_sequences

    if is_coco_file(path):
        return read_coco_sequences(path)
    if detect_layout(path) == "dataset":
        return read_dataset(path, check_all_frames)
    return [open_sequence(path, check_all_frames)]


# -- summaries ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SequenceSummary:
    """What ``tirdtrack inspect`` reports about one sequence.

    ``depth_fill``: mean fraction of pixels with a depth return over ``sampled_frames``
    (``None`` without depth). ``box_wh_min``/``box_wh_max``: smallest and largest box width and
    height in pixels over the present frames (``None`` if the target is never present).
    """

    name: str
    layout: str
    n_frames: int
    width: int
    height: int
    fps: float
    modalities: tuple[str, ...]
    n_absent: int
    depth_fill: float | None
    sampled_frames: tuple[int, ...]
    box_wh_min: tuple[float, float] | None
    box_wh_max: tuple[float, float] | None
    tags: tuple[str, ...] = field(default=())
    tir: str | None = None


def sample_indices(n_frames: int, k: int) -> np.ndarray:
    """``k`` evenly spaced frame indices over ``0..n_frames-1`` including both ends (unique)."""
    if n_frames <= 0 or k <= 0:
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.round(np.linspace(0, n_frames - 1, min(k, n_frames))).astype(np.int64))


def _layout_of(seq: Sequence) -> str:
    """The on-disk layout (a converted sequence's provenance may name its source's layout)."""
    if seq.path and Path(seq.path).is_dir():
        try:
            return detect_layout(seq.path)
        except DatasetError:
            pass
    return str(seq.meta.provenance.get("layout", "tirdtrack"))


def summarize_sequence(seq: Sequence, n_sample: int = 8) -> SequenceSummary:
    """Summarise ``seq``, decoding ``n_sample`` evenly spaced depth frames for the fill ratio."""
    idx = sample_indices(len(seq), n_sample)
    # Sampled frames only: inspect must stay quick on long sequences; --frames trades accuracy.
    fill = None
    if seq.has("depth") and idx.size:
        counts = [np.count_nonzero(np.asarray(seq.load("depth", int(i)))) for i in idx]
        fill = float(np.mean(counts))
        fill /= seq.meta.width * seq.meta.height
    present = seq.gt_xywh[~seq.absent]
    wh_min = wh_max = None
    if present.size:
        wh_min = (float(present[:, 2].min()), float(present[:, 3].min()))
        wh_max = (float(present[:, 2].max()), float(present[:, 3].max()))
    tir = seq.meta.tir
    return SequenceSummary(
        name=seq.name,
        layout=_layout_of(seq),
        n_frames=len(seq),
        width=seq.meta.width,
        height=seq.meta.height,
        fps=seq.meta.fps,
        modalities=seq.modalities,
        n_absent=int(seq.absent.sum()),
        depth_fill=fill,
        sampled_frames=tuple(int(i) for i in idx),
        box_wh_min=wh_min,
        box_wh_max=wh_max,
        tags=tuple(seq.meta.tags),
        tir=None if tir is None else f"{tir.bit_depth}-bit {tir.kind}",
    )


def format_summary(s: SequenceSummary) -> str:
    """Human-readable multi-line text of a :class:`SequenceSummary`."""

    def wh(v: tuple[float, float] | None) -> str:
        return "-" if v is None else f"{v[0]:g}x{v[1]:g}"

    pct = 100.0 * s.n_absent / s.n_frames if s.n_frames else 0.0
    fill = "-"
    if s.depth_fill is not None:
        fill = f"{100 * s.depth_fill:.1f} % of pixels (mean of {len(s.sampled_frames)} frames)"
    lines = [
        f"{s.name}  [{s.layout}]",
        f"  frames      {s.n_frames}",
        f"  size        {s.width}x{s.height}",
        f"  fps         {s.fps:g}",
        f"  modalities  {', '.join(s.modalities)}" + (f"  (tir {s.tir})" if s.tir else ""),
        f"  absent      {s.n_absent} frames ({pct:.1f} %)",
        f"  depth fill  {fill}",
        f"  box size    {wh(s.box_wh_min)} .. {wh(s.box_wh_max)} px (min w x h .. max w x h)",
        f"  tags        {', '.join(s.tags) if s.tags else '-'}",
    ]
    return "\n".join(lines)
