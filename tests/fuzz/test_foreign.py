"""Fuzz the foreign layouts: GOT-10k folders (ground truth, labels, meta_info.ini, frames) and
COCO detection JSON. Same rule as every reader: accepted, or a one-line error naming the file."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tirdtrack.io.coco import read_coco_sequences
from tirdtrack.io.foreign import read_got10k
from tirdtrack.io.images import write_image

from .harness import FUZZ, HOSTILE, MUTATIONS, check, drop, mutate, paths_of, swap, write

_GOT_FILES = {
    "groundtruth.txt": "1,2,5,6\n2,3,5,6\n3,4,5,6\n4,5,5,6\n",
    "absence.label": "0\n0\n1\n0\n",
    "cover.label": "8\n5\n0\n3\n",
    "cut_by_image.label": "0\n1\n0\n0\n",
    "meta_info.ini": "[METAINFO]\nanno_fps: 10Hz\nobject_class: person\n",
}


@pytest.fixture(scope="module")
def got_seed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("fuzzgot") / "GOT-10k_Train_000001"
    root.mkdir()
    for i in range(4):
        write_image(root / f"{i + 1:08d}.jpg", np.full((16, 24, 3), 40 + 10 * i, np.uint8))
    for name, text in _GOT_FILES.items():
        (root / name).write_text(text)
    return root


@FUZZ
@given(ops=MUTATIONS, which=st.sampled_from([*_GOT_FILES, "00000001.jpg", "00000003.jpg"]))
def test_got10k_folder(got_seed: Path, ops: list, which: str) -> None:
    with tempfile.TemporaryDirectory(prefix="tirdfuzz") as d:
        root = Path(shutil.copytree(got_seed, Path(d) / got_seed.name))
        f = root / which
        write(f, mutate(f.read_bytes(), ops))

        def call() -> None:
            seq = read_got10k(root)
            for i in range(len(seq)):
                seq.frame(i)

        check("GOT-10k folder", call, (root,))


def _coco_doc() -> dict:
    return {
        "images": [
            {"id": 0, "filename": "0_60_30_0_00010.png", "width": 64, "height": 48},
            {"id": 1, "filename": "0_60_30_0_00012.png", "width": 64, "height": 48},
        ],
        "annotations": [
            {"id": 0, "image_id": 0, "bbox": [10, 5, 4, 8], "category_id": 0},
            {"id": 1, "image_id": 1, "bbox": [16, 3, 4, 8], "category_id": 0},
        ],
        "categories": [{"id": 0, "name": "Person"}, {"id": 1, "name": "Car"}],
    }


@pytest.fixture(scope="module")
def coco_seed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("fuzzcoco")
    (root / "split").mkdir()
    for im in _coco_doc()["images"]:
        write_image(root / "split" / im["filename"], np.full((48, 64), 30, np.uint8))
    (root / "split.json").write_text(json.dumps(_coco_doc()))
    return root


@FUZZ
@given(data=st.data())
def test_coco_json(coco_seed: Path, data: st.DataObject) -> None:
    doc = _coco_doc()
    path = data.draw(st.sampled_from(paths_of(doc)))
    doc = (
        drop(doc, path)
        if path and data.draw(st.booleans(), "drop")
        else swap(doc, path, data.draw(HOSTILE, "value"))
    )
    ops = data.draw(st.one_of(st.just([]), MUTATIONS), "bytes")
    with tempfile.TemporaryDirectory(prefix="tirdfuzz") as d:
        root = Path(shutil.copytree(coco_seed, Path(d) / "c"))
        p = write(root / "split.json", mutate(json.dumps(doc).encode(), ops))

        def call() -> None:
            for seq in read_coco_sequences(p):
                for i in range(len(seq)):
                    seq.frame(i)

        check("COCO JSON", call, (p, root / "split"))
