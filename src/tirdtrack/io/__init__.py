"""tirdtrack.io: file formats only (sequence folders, images, foreign dataset layouts, ...).

Kept light on purpose: submodules are imported on first use of a name listed in ``_LAZY``
(PEP 562 module ``__getattr__``), so ``import tirdtrack.io`` costs nothing and a module that needs
cv2 or rosbags loads only when used. Add a name by adding one line to ``_LAZY``.
"""

from __future__ import annotations

import importlib
from typing import Any

from tirdtrack.core.errors import DatasetError, one_line

__all__ = ["DatasetError", "one_line"]


#: public name → submodule that defines it.
_LAZY: dict[str, str] = {
    "read_image": "images",
    "write_image": "images",
    "meta_to_dict": "meta",
    "meta_from_dict": "meta",
    "read_meta": "meta",
    "write_meta": "meta",
    "read_groundtruth": "sequence_folder",
    "write_groundtruth": "sequence_folder",
    "read_sequence": "sequence_folder",
    "write_sequence": "sequence_folder",
    "read_dataset": "dataset",
    "write_dataset_list": "dataset",
    "read_dataset_list": "dataset",
    "open_sequence": "dataset",
    "open_path": "dataset",
    "detect_layout": "dataset",
    "summarize_sequence": "dataset",
    "read_got10k": "foreign",
    "read_lsotb": "foreign",
    "read_rgbt234": "foreign",
    "read_depthtrack": "foreign",
    "read_coco_sequences": "coco",
    "contact_sheet": "preview",
    "write_preview": "preview",
}

__all__ += sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'tirdtrack.io' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value
