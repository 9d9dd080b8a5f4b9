"""Shared vocabulary: boxes, camera model, rigid transforms, frames and sequences.

``core`` imports nothing else of ours; every other package may import it.
"""

from .boxes import (
    BoxMode,
    box_giou,
    box_iou,
    box_iou_pairwise,
    clip_box_xywh,
    convert_box,
    cxcywh_to_xywh,
    cxcywh_to_xyxy,
    is_valid_box_xywh,
    xywh_to_cxcywh,
    xywh_to_xyxy,
    xyxy_to_cxcywh,
    xyxy_to_xywh,
)
from .camera import PinholeCamera
from .sequence import MODALITIES, Frame, Sequence, SequenceMeta, TirEncoding
from .transforms import RigidTransform, validate_rotation

__all__ = [
    "MODALITIES",
    "BoxMode",
    "Frame",
    "PinholeCamera",
    "RigidTransform",
    "Sequence",
    "SequenceMeta",
    "TirEncoding",
    "box_giou",
    "box_iou",
    "box_iou_pairwise",
    "clip_box_xywh",
    "convert_box",
    "cxcywh_to_xywh",
    "cxcywh_to_xyxy",
    "is_valid_box_xywh",
    "validate_rotation",
    "xywh_to_cxcywh",
    "xywh_to_xyxy",
    "xyxy_to_cxcywh",
    "xyxy_to_xywh",
]
