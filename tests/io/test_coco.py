"""COCO detection files (HIT-UAV) as tracking sequences: stills, flight links, camera shift."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io import DatasetError
from tirdtrack.io.coco import _camera_shift, is_coco_file, read_coco_sequences
from tirdtrack.io.dataset import open_path
from tirdtrack.io.images import write_image

W, H = 64, 48
PERSON, CAR = 0, 1


def _coco(tmp_path: Path, images: dict[str, list[tuple[int, list[float]]]]) -> Path:
    """Write ``split.json`` + ``split/NAME.png`` with the given (category, box) lists."""
    folder = tmp_path / "split"
    folder.mkdir()
    doc: dict = {
        "images": [],
        "annotations": [],
        "categories": [{"id": PERSON, "name": "Person"}, {"id": CAR, "name": "Car"}],
    }
    for k, (name, objs) in enumerate(images.items()):
        write_image(folder / name, np.full((H, W), 10 * k, np.uint8))
        doc["images"].append({"id": k, "filename": name, "width": W, "height": H})
        for cat, box in objs:
            doc["annotations"].append(
                {"id": len(doc["annotations"]), "image_id": k, "bbox": box, "category_id": cat}
            )
    path = tmp_path / "split.json"
    path.write_text(json.dumps(doc))
    return path


def _flight(tmp_path: Path) -> Path:
    # frames 10 and 12 of one flight, the camera shifted by (+6, -2) between them; two parked cars
    # and two people (one walks 1 px); frame 40 is too far to link
    shift = np.array([6.0, -2.0, 0.0, 0.0])
    a = [
        (CAR, [2, 30, 10, 6]),
        (CAR, [40, 35, 10, 6]),
        (PERSON, [10, 5, 4, 8]),
        (PERSON, [30, 10, 4, 8]),
    ]
    b = [(c, list(np.add(box, shift))) for c, box in a]
    b[2] = (PERSON, list(np.add(a[2][1], shift + np.array([1.0, 0.0, 0.0, 0.0]))))
    return _coco(
        tmp_path,
        {
            "0_60_30_0_00010.png": a,
            "0_60_30_0_00012.png": b,
            "0_60_30_0_00040.png": [(PERSON, [20, 20, 4, 8])],
        },
    )


def test_camera_shift_is_the_mode_of_box_displacements(tmp_path: Path) -> None:
    from tirdtrack.io.coco import _images, _read_json

    path = _flight(tmp_path)
    imgs = _images(_read_json(path), path.with_suffix(""), path)
    np.testing.assert_allclose(_camera_shift(imgs[0], imgs[1]), [6.0, -2.0])


def test_links_across_nearby_frames_and_stills(tmp_path: Path) -> None:
    seqs = read_coco_sequences(_flight(tmp_path))
    assert len(seqs) == 3  # two linked people, one still; cars are not targets
    linked = [s for s in seqs if len(s) == 2]
    assert len(linked) == 2
    walker = next(s for s in linked if s.gt_xywh[0, 0] == 10)
    np.testing.assert_allclose(walker.gt_xywh, [[10, 5, 4, 8], [17, 3, 4, 8]])
    assert walker.meta.tags == ("coco", "linked")
    still = next(s for s in seqs if len(s) == 1)
    np.testing.assert_allclose(still.gt_xywh, [[20, 20, 4, 8]])
    assert still.meta.tags == ("coco", "still")
    # frames load lazily, in flight order, as 8-bit AGC thermal
    assert walker.meta.tir is not None and walker.meta.tir.kind == "agc"
    assert walker.load("tir", 1).dtype == np.uint8
    assert int(walker.load("tir", 1)[0, 0]) == 10  # the second image's value
    assert walker.modalities == ("tir",)


def test_no_linking(tmp_path: Path) -> None:
    seqs = read_coco_sequences(_flight(tmp_path), link_gap=0)
    assert sorted(len(s) for s in seqs) == [1, 1, 1, 1, 1]


def test_open_path_reads_a_coco_file(tmp_path: Path) -> None:
    path = _flight(tmp_path)
    assert is_coco_file(path)
    assert not is_coco_file(tmp_path / "split")
    assert len(open_path(path)) == 3


@pytest.mark.parametrize(
    "doc, fault",
    [
        ({"images": []}, "no 'annotations'"),
        (
            {"images": [{"id": 0}], "annotations": [], "categories": [{"id": 0, "name": "person"}]},
            r"images\[0\]",
        ),
        (
            {
                "images": [{"id": 0, "file_name": "../x.png", "width": 4, "height": 4}],
                "annotations": [],
                "categories": [{"id": 0, "name": "Person"}],
            },
            "plain file name",
        ),
        (
            {
                "images": [{"id": 0, "file_name": "a.png", "width": 4, "height": 4}],
                "annotations": [{"image_id": 5, "bbox": [0, 0, 1, 1], "category_id": 0}],
                "categories": [{"id": 0, "name": "Person"}],
            },
            "unknown image_id",
        ),
        ({"images": [], "annotations": [], "categories": []}, "no category 'Person'"),
    ],
)
def test_bad_files_name_the_file_and_fault(tmp_path: Path, doc: dict, fault: str) -> None:
    (tmp_path / "s").mkdir()
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(DatasetError, match=fault) as err:
        read_coco_sequences(path)
    assert str(path) in str(err.value)


def test_real_hituav_val(shared_data: Path) -> None:
    path = shared_data / "hituav_person" / "val.json"
    seqs = read_coco_sequences(path)
    # every one of the 1,168 person boxes is in exactly one sequence
    assert sum(len(s) for s in seqs) == 1168
    linked = [s for s in seqs if len(s) > 1]
    assert linked and len(linked) < len(seqs)
    img = seqs[0].load("tir", 0)
    assert img.shape == (512, 640) and img.dtype == np.uint8


def test_other_people_of_the_image_are_listed(tmp_path: Path) -> None:
    # per frame, the other people of that image (nearest first; cars and the object itself not)
    seqs = read_coco_sequences(_flight(tmp_path))
    walker = next(s for s in seqs if len(s) == 2 and s.gt_xywh[0, 0] == 10)
    others = walker.per_frame["others_xywh"]
    assert others.shape == (2, 1, 4) and others.dtype == np.float32
    np.testing.assert_allclose(others[:, 0], [[30, 10, 4, 8], [36, 8, 4, 8]])
    still = next(s for s in seqs if len(s) == 1)
    assert "others_xywh" not in still.per_frame  # alone in its image
