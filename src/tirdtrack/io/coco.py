"""COCO-style detection data (e.g. HIT-UAV) as tracking sequences for pair training.

Detection images carry boxes but no identities. STARK and OSTrack train on COCO by treating each
object of each image as a one-frame sequence (template and search crops from the same image,
differing by the crop jitter); this reader does the same and, where images come from one video,
links an object across nearby frames into a longer sequence so that some pairs also show real
appearance and pose change:

- **flights**: file names ``<prefix>_<frame>.<ext>`` (HIT-UAV's ``0_100_30_0_03281.jpg``) with one
  prefix and frame numbers at most ``link_gap`` apart form one run of consecutive images;
- **camera motion** between two images of a run is the mode of the displacements between all
  pairs of their boxes (every class: parked cars and bicycles hold still, so most pairs agree on the
  drone's own shift; a vote on a 4-px grid, refined by the median of the agreeing pairs);
- **linking**: after removing that shift, two boxes of the category are the same object when each
  is the other's best match with IoU ≥ ``link_iou``; chains of links become one sequence, a box
  that links to nothing stays a one-frame sequence.

Every sequence is thermal (``tir``) when the images are single-channel or 3-equal-channel grey,
8-bit AGC (:class:`~tirdtrack.core.sequence.TirEncoding` ``agc``); frames load lazily. Boxes are
COCO's ``[x, y, w, h]`` pixels from the top-left corner, used as they are.
"""

from __future__ import annotations

import itertools
import logging
import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.core.boxes import box_iou
from tirdtrack.core.errors import load_json_bounded
from tirdtrack.core.sequence import Sequence, SequenceMeta, TirEncoding

from . import DatasetError
from .images import read_image

__all__ = ["CocoImage", "is_coco_file", "read_coco_sequences"]

log = logging.getLogger(__name__)

_FLIGHT_RE = re.compile(r"^(.*)_(\d+)$")
#: displacement vote cell (px) for the camera shift between two images of a run
_SHIFT_CELL_PX = 4.0


@dataclass(frozen=True)
class CocoImage:
    """One image of the file: its path, size and boxes ``(N, 4)`` xywh with category ids."""

    path: Path
    width: int
    height: int
    boxes_xywh: np.ndarray
    categories: np.ndarray


def is_coco_file(path: str | Path) -> bool:
    """True for a ``.json`` file whose top level has ``images`` and ``annotations`` lists."""
    p = Path(path)
    if not (p.is_file() and p.suffix.lower() == ".json"):
        return False
    try:
        head = load_json_bounded(p)
    except DatasetError:
        return False
    return (
        isinstance(head, dict)
        and isinstance(head.get("images"), list)
        and isinstance(head.get("annotations"), list)
    )


def _read_json(path: Path) -> dict[str, Any]:
    data = load_json_bounded(path, what="COCO JSON file")
    if not isinstance(data, dict) or not isinstance(data.get("images"), list):
        raise DatasetError(f"{path}: not a COCO file (no 'images' list)")
    if not isinstance(data.get("annotations"), list):
        raise DatasetError(f"{path}: not a COCO file (no 'annotations' list)")
    return data


def _category_id(data: dict[str, Any], name: str, path: Path) -> int:
    cats = data.get("categories") or []
    for c in cats:
        if isinstance(c, dict) and str(c.get("name", "")).lower() == name.lower():
            cid = c.get("id")
            if isinstance(cid, bool) or not isinstance(cid, int):
                raise DatasetError(f"{path}: category {name!r} has id {cid!r}, not an integer")
            return cid
    have = sorted(str(c.get("name")) for c in cats if isinstance(c, dict))
    raise DatasetError(f"{path}: no category {name!r} (categories: {have})")


def _images(data: dict[str, Any], image_dir: Path, path: Path) -> list[CocoImage]:
    by_id: dict[int, tuple[str, int, int]] = {}
    for i, im in enumerate(data["images"]):
        try:
            name = str(im.get("file_name", im.get("filename")))
            by_id[int(im["id"])] = (name, int(im["width"]), int(im["height"]))
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError):
            raise DatasetError(
                f"{path}: images[{i}] needs id, file_name (or filename), width and height"
            ) from None
        if "/" in name or "\\" in name or name in ("", ".", ".."):
            raise DatasetError(f"{path}: images[{i}]: file name {name!r} is not a plain file name")
    boxes: dict[int, list[list[float]]] = defaultdict(list)
    cats: dict[int, list[int]] = defaultdict(list)
    for i, ann in enumerate(data["annotations"]):
        try:
            img_id = int(ann["image_id"])
            box = [float(v) for v in ann["bbox"]]
            cat = int(ann["category_id"])
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError):
            raise DatasetError(
                f"{path}: annotations[{i}] needs image_id, bbox [x, y, w, h] and category_id"
            ) from None
        if img_id not in by_id:
            raise DatasetError(f"{path}: annotations[{i}]: unknown image_id {img_id}")
        if len(box) != 4 or not np.all(np.isfinite(box)):
            raise DatasetError(f"{path}: annotations[{i}]: bbox must be 4 finite numbers")
        boxes[img_id].append(box)
        cats[img_id].append(cat)
    out = []
    for img_id, (name, w, h) in sorted(by_id.items(), key=lambda kv: kv[1][0]):
        out.append(
            CocoImage(
                image_dir / name,
                w,
                h,
                np.asarray(boxes[img_id], np.float64).reshape(-1, 4),
                np.asarray(cats[img_id], np.int64),
            )
        )
    return out


def _camera_shift(a: CocoImage, b: CocoImage) -> np.ndarray:
    """The displacement ``(dx, dy)`` most box pairs of ``a`` → ``b`` agree on (see the module)."""
    ca = a.boxes_xywh[:, :2] + a.boxes_xywh[:, 2:] / 2
    cb = b.boxes_xywh[:, :2] + b.boxes_xywh[:, 2:] / 2
    if not len(ca) or not len(cb):
        return np.zeros(2)
    d = (cb[None, :, :] - ca[:, None, :]).reshape(-1, 2)
    cells = np.round(d / _SHIFT_CELL_PX).astype(np.int64)
    lo = cells.min(axis=0) - 1
    idx = cells - lo
    shape = tuple(int(v) for v in idx.max(axis=0) + 2)
    grid = np.zeros(shape, np.int64)
    np.add.at(grid, (idx[:, 0], idx[:, 1]), 1)
    # votes of each cell and its 8 neighbours (a shift on a cell border splits its votes)
    padded = np.pad(grid, 1)
    support = sum(
        padded[1 + i : 1 + i + shape[0], 1 + j : 1 + j + shape[1]]
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
    )
    best = np.array(np.unravel_index(int(np.argmax(support)), shape)) + lo
    agree = np.abs(cells - best).max(axis=1) <= 1
    return np.median(d[agree], axis=0)


def _links(a: CocoImage, b: CocoImage, cat: int, min_iou: float) -> list[tuple[int, int]]:
    """Mutual-best matches (indices into each image's boxes) of category ``cat``."""
    ia = np.flatnonzero(a.categories == cat)
    ib = np.flatnonzero(b.categories == cat)
    if not len(ia) or not len(ib):
        return []
    shifted = a.boxes_xywh[ia].copy()
    shifted[:, :2] += _camera_shift(a, b)
    iou = box_iou(shifted[:, None, :], b.boxes_xywh[ib][None, :, :])
    pairs = []
    for r in range(len(ia)):
        c = int(np.argmax(iou[r]))
        if iou[r, c] >= min_iou and int(np.argmax(iou[:, c])) == r:
            pairs.append((int(ia[r]), int(ib[c])))
    return pairs


class _ImageLoader:
    """Frame ``i`` of a linked sequence: the grey image of its ``i``-th file (picklable)."""

    def __init__(self, files: list[Path], width: int, height: int) -> None:
        self.files = files
        self.size = (height, width)

    def __call__(self, index: int) -> np.ndarray:
        path = self.files[index]
        img = read_image(path, "gray")
        if img.shape != self.size:
            raise DatasetError(
                f"{path}: image is {img.shape[1]}x{img.shape[0]}, the COCO file says "
                f"{self.size[1]}x{self.size[0]}"
            )
        return img


#: other objects of the category listed per frame of a sequence (the nearest ones)
MAX_OTHERS = 8


def _others(images: list[CocoImage], members: list[tuple[int, int]], cat: int) -> np.ndarray:
    """``(n_frames, K, 4)`` float32: per frame, the other objects of ``cat`` in that image
    (nearest centres first, at most :data:`MAX_OTHERS`, NaN-padded; degenerate boxes left out) —
    the distractors of distractor-aware training pairs."""
    per: list[np.ndarray] = []
    for k, i in members:
        im = images[k]
        sel = np.flatnonzero(im.categories == cat)
        sel = sel[sel != i]
        boxes = np.asarray(im.boxes_xywh[sel], np.float64).reshape(-1, 4)
        boxes = boxes[(boxes[:, 2] > 0) & (boxes[:, 3] > 0)]
        c = im.boxes_xywh[i, :2] + im.boxes_xywh[i, 2:] / 2
        dist = np.hypot(*(boxes[:, :2] + boxes[:, 2:] / 2 - c).T)
        per.append(boxes[np.argsort(dist, kind="stable")[:MAX_OTHERS]])
    out = np.full((len(members), max((len(b) for b in per), default=0), 4), np.nan, np.float32)
    for f, b in enumerate(per):
        out[f, : len(b)] = b
    return out


def read_coco_sequences(
    path: str | Path,
    image_dir: str | Path | None = None,
    category: str = "Person",
    link_gap: int = 10,
    link_iou: float = 0.3,
) -> list[Sequence]:
    """The objects of ``category`` in a COCO detection file as tracking sequences.

    Args:
        path: the COCO JSON file.
        image_dir: folder of the images (default: the JSON's sibling folder named like its stem,
            e.g. ``train.json`` → ``train/``, else the JSON's own folder).
        category: category name to keep (case-insensitive); other classes only help estimate
            the camera shift.
        link_gap: largest frame-number difference of two images of one run; 0 = no linking
            (every object a one-frame sequence).
        link_iou: IoU a shift-compensated pair of boxes must reach to be linked.

    Returns:
        One :class:`Sequence` per linked object (``tags`` ``("coco", "linked")``, frames in
        flight order) and per unlinked object (``("coco", "still")``, one frame); where the
        images hold other objects of the category, ``per_frame["others_xywh"]`` lists them
        (``(N, K, 4)``, nearest first, NaN-padded).

    Raises:
        DatasetError: unreadable or malformed file, unknown category, missing image folder.
    """
    path = Path(path)
    data = _read_json(path)
    if image_dir is None:
        sibling = path.with_suffix("")
        image_dir = sibling if sibling.is_dir() else path.parent
    image_dir = Path(image_dir)
    if not image_dir.is_dir():
        raise DatasetError(f"{path}: image folder {image_dir} not found")
    cat = _category_id(data, category, path)
    images = _images(data, image_dir, path)
    # runs of nearby frames of one flight, in frame order
    flights: dict[str, list[tuple[int, int]]] = defaultdict(list)
    for k, im in enumerate(images):
        m = _FLIGHT_RE.match(im.path.stem)
        key, num = (m.group(1), int(m.group(2))) if m else (im.path.stem, 0)
        flights[key].append((num, k))
    # union-find over (image, box) nodes of the category
    parent: dict[tuple[int, int], tuple[int, int]] = {}

    def find(n: tuple[int, int]) -> tuple[int, int]:
        while parent.setdefault(n, n) != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    order: dict[int, tuple[str, int]] = {}
    for key, frames in flights.items():
        frames.sort()
        for num, k in frames:
            order[k] = (key, num)
        if link_gap <= 0:
            continue
        for (n0, k0), (n1, k1) in itertools.pairwise(frames):
            if 0 < n1 - n0 <= link_gap:
                for i, j in _links(images[k0], images[k1], cat, link_iou):
                    parent[find((k0, i))] = find((k1, j))
    groups: dict[tuple[int, int], list[tuple[int, int]]] = defaultdict(list)
    for k, im in enumerate(images):
        for i in np.flatnonzero(im.categories == cat):
            node = (k, int(i))
            groups[find(node)].append(node)
    seqs = []
    for members in sorted(groups.values(), key=lambda g: (order[g[0][0]], g[0][1])):
        members.sort(key=lambda n: order[n[0]])
        first = images[members[0][0]]
        files = [images[k].path for k, _ in members]
        gt = np.stack([images[k].boxes_xywh[i] for k, i in members])
        bad = (gt[:, 2] <= 0) | (gt[:, 3] <= 0)
        gt[bad] = np.nan  # degenerate COCO boxes: treated as absent, never as a target
        tag = "linked" if len(members) > 1 else "still"
        name = f"{first.path.stem}_obj{members[0][1]}"
        try:
            meta = SequenceMeta(
                name=name,
                n_frames=len(members),
                width=first.width,
                height=first.height,
                tir=TirEncoding(bit_depth=8, kind="agc"),
                tags=("coco", tag),
                provenance={"layout": "coco", "source": str(path), "category": category},
            )
        except ValueError as exc:  # a name or image size the sequence format refuses
            raise DatasetError(path, f"image {first.path.name!r}: {exc}") from None
        loader = _ImageLoader(files, first.width, first.height)
        others = _others(images, members, cat)
        per_frame = {"others_xywh": others} if others.shape[1] else None
        seqs.append(Sequence(meta, gt, {"tir": loader}, per_frame=per_frame, path=str(path)))
    n_linked = sum(1 for s in seqs if len(s) > 1)
    log.info(
        "%s: %d %s objects in %d images: %d linked sequences (%d frames), %d stills",
        path,
        sum(len(s) for s in seqs),
        category,
        len(images),
        n_linked,
        sum(len(s) for s in seqs if len(s) > 1),
        len(seqs) - n_linked,
    )
    return seqs
