"""Official STARK-S50 / ST50 / ST101 checkpoints: restricted loading and the name map.

An official ``*.pth.tar`` (stark.md §4.1) is a ``torch.save`` pickle of a dict whose ``net`` is the
model state dict and whose ``settings`` / ``stats`` are pickled objects of the official code
(``lib.train.admin.settings.Settings`` …). ``torch.load(weights_only=True)`` refuses such a file,
and a plain unpickler would import and run the official code. We read it through ``_restricted``: a
pickle module whose ``find_class`` admits only tensor-rebuild functions, dtypes and plain
containers and turns every other global — class or function — into an inert placeholder that
stores its arguments and executes nothing. Both the zip format (torch >= 1.6) and the legacy
format (torch 1.5, STARK's ``install.sh``) go through it.

Name map (every official tensor → exactly one of ours, shapes equal; ``stark_s50_state_dict.tsv``):
``backbone.0.body.*`` → ``streams.rgb.backbone.body.*``, ``bottleneck.*`` → ``streams.rgb.proj.*``,
``cls_head.*`` → ``score_head.*``; ``transformer.*``, ``box_head.*``, ``query_embed.*`` keep their
names. The released S50 file carries ``net_type='LittleBoy_clean_corner'`` (stark.md §4.1), so the
variant is decided by the presence of ``cls_head`` tensors, never by ``net_type``.
"""

from __future__ import annotations

import collections
import io
import logging
import pickle
from collections import OrderedDict
from pathlib import Path
from typing import Any

import torch

from tirdtrack.config.model import BackboneConfig, HeadConfig, ModelConfig

from .build import build_model
from .net import TrackerNet

__all__ = [
    "from_official_name",
    "load_official_stark",
    "official_stark_config",
    "read_official_checkpoint",
    "to_official_name",
    "to_official_state_dict",
]

log = logging.getLogger(__name__)

# (official prefix, our prefix); the first match wins, checked in this order.
_PREFIXES = (
    ("backbone.0.body.", "streams.rgb.backbone.body."),
    ("bottleneck.", "streams.rgb.proj."),
    ("cls_head.", "score_head."),
    ("transformer.", "transformer."),
    ("box_head.", "box_head."),
    ("query_embed.", "query_embed."),
)


def from_official_name(name: str) -> str:
    """Official STARK state-dict key → our ``TrackerNet`` key (ValueError if unknown)."""
    for theirs, ours in _PREFIXES:
        if name.startswith(theirs):
            return ours + name[len(theirs) :]
    raise ValueError(f"official STARK tensor {name!r} has no counterpart in the name map")


def to_official_name(name: str) -> str:
    """Our key → official STARK key (inverse of ``from_official_name``)."""
    for theirs, ours in _PREFIXES:
        if name.startswith(ours):
            return theirs + name[len(ours) :]
    raise ValueError(f"tensor {name!r} has no official STARK counterpart")


def official_stark_config(spatio_temporal: bool = False, depth: int = 50) -> ModelConfig:
    """The official STARK-S50 / ST50 (``spatio_temporal``) / ST101 (``depth=101``) architecture.

    Equal to ``configs/models/stark_s50.yaml`` / ``stark_st50.yaml`` for depth 50.
    """
    if depth not in (50, 101):
        raise ValueError(f"official STARK uses ResNet-50 or ResNet-101, got depth {depth}")
    backbone = BackboneConfig(name=f"resnet{depth}")
    if not spatio_temporal:
        return ModelConfig(name=f"stark_s{depth}", backbone=backbone)
    return ModelConfig(
        name=f"stark_st{depth}",
        num_templates=2,
        backbone=backbone,
        head=HeadConfig(score_head=True),
    )


class _Inert:
    """Stand-in for any global the restricted unpickler refuses: it records, never executes."""

    _qualified = "?"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs, self.state, self.items = args, kwargs, None, []

    def __setstate__(self, state: Any) -> None:
        self.state = state

    def __setitem__(self, key: Any, value: Any) -> None:
        self.items.append((key, value))

    def append(self, value: Any) -> None:
        self.items.append(value)

    def extend(self, values: Any) -> None:
        self.items.extend(values)

    def __repr__(self) -> str:
        return f"<inert {self._qualified}>"


def _inert_reconstructor(cls: Any, base: Any, state: Any) -> _Inert:
    # copyreg._reconstructor (protocol 0/1 objects) would call base.__new__ / __init__.
    obj = _Inert()
    obj._qualified = getattr(cls, "_qualified", "?")
    obj.state = state
    return obj


# Everything torch needs to rebuild tensors and containers — none of these run user code (the
# rebuild functions only wrap storages the zip/legacy reader already decoded).
_ALLOWED: dict[tuple[str, str], Any] = {
    ("torch._utils", "_rebuild_tensor"): torch._utils._rebuild_tensor,
    ("torch._utils", "_rebuild_tensor_v2"): torch._utils._rebuild_tensor_v2,
    ("torch._utils", "_rebuild_parameter"): torch._utils._rebuild_parameter,
    ("torch._utils", "_rebuild_parameter_with_state"): torch._utils._rebuild_parameter_with_state,
    ("torch", "Size"): torch.Size,
    ("torch", "device"): torch.device,
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("builtins", "set"): set,
    ("builtins", "frozenset"): frozenset,
    ("builtins", "slice"): slice,
    ("copyreg", "_reconstructor"): _inert_reconstructor,
    ("copy_reg", "_reconstructor"): _inert_reconstructor,
}


class _RestrictedUnpickler(pickle.Unpickler):
    """Admits tensors, dtypes and plain containers; every other global becomes ``_Inert``."""

    refused: set[str]

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _ALLOWED:
            return _ALLOWED[(module, name)]
        if module == "torch" and isinstance(getattr(torch, name, None), torch.dtype):
            return getattr(torch, name)
        # A fresh subclass per name keeps the refused name visible in logs and reprs.
        qualified = f"{module}.{name}"
        _RestrictedUnpickler.refused.add(qualified)
        return type(name, (_Inert,), {"_qualified": qualified})


_RestrictedUnpickler.refused = set()


class _restricted:  # noqa: N801 -- stands in for the ``pickle`` module in torch.load
    Unpickler = _RestrictedUnpickler
    __name__ = "tirdtrack_restricted_pickle"

    @staticmethod
    def load(file: io.IOBase, **kwargs: Any) -> Any:
        return _RestrictedUnpickler(file, **kwargs).load()


def read_official_checkpoint(path: str | Path) -> dict[str, torch.Tensor]:
    """Read the ``net`` state dict of an official STARK checkpoint without executing its code.

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file is truncated / not a torch pickle, or has no ``net`` state dict.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"official STARK checkpoint not found: {path}")
    _RestrictedUnpickler.refused = set()
    try:
        ckpt = torch.load(path, map_location="cpu", pickle_module=_restricted, weights_only=False)
    except (
        RuntimeError,
        EOFError,
        pickle.UnpicklingError,
        ValueError,
        KeyError,
        AttributeError,
        IndexError,
        TypeError,
    ) as exc:
        raise ValueError(
            f"{path}: not a readable STARK checkpoint (truncated or corrupt?): {exc}"
        ) from exc
    if _RestrictedUnpickler.refused:
        log.info(
            "%s: replaced pickled objects by inert stand-ins: %s",
            path,
            ", ".join(sorted(_RestrictedUnpickler.refused)),
        )
    net = ckpt.get("net") if isinstance(ckpt, dict) else None
    if not isinstance(net, dict) or not all(isinstance(v, torch.Tensor) for v in net.values()):
        raise ValueError(
            f"{path}: expected a dict with a 'net' state dict of tensors "
            f"(official STARK format), got {type(ckpt).__name__}"
        )
    log.info(
        "%s: net_type=%r, epoch=%r, %d tensors",
        path,
        ckpt.get("net_type"),
        ckpt.get("epoch"),
        len(net),
    )
    return dict(net)


def load_official_stark(path: str | Path) -> TrackerNet:
    """Build our STARK-S50 / ST50 / ST101 and fill every tensor from an official checkpoint.

    The variant is ST when the file has ``cls_head`` tensors, else S; the backbone is ResNet-101
    when ``layer3`` has more than 6 blocks (ST101, stark.md §4.2), else ResNet-50. Every official
    tensor must map to exactly one of ours with the same shape and every one of ours must be
    filled; anything else raises ``ValueError`` naming the file and the tensor. Returns the model
    in eval mode; its config is ``official_stark_config(model.has_score_head, depth)``.
    """
    net = read_official_checkpoint(path)
    spatio_temporal = any(k.startswith("cls_head.") for k in net)
    # ResNet-50 layer3 has blocks 0..5; ResNet-101 has 0..22.
    depth = 101 if "backbone.0.body.layer3.6.conv1.weight" in net else 50
    model = build_model(official_stark_config(spatio_temporal, depth))
    ours = model.state_dict()
    mapped: dict[str, torch.Tensor] = {}
    for key, value in net.items():
        try:
            name = from_official_name(key)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        if name not in ours:
            raise ValueError(
                f"{path}: official tensor {key!r} maps to {name!r}, which the "
                f"STARK-{'ST' if spatio_temporal else 'S'}{depth} model lacks"
            )
        if tuple(ours[name].shape) != tuple(value.shape):
            raise ValueError(
                f"{path}: tensor {key!r} has shape {tuple(value.shape)}, expected "
                f"{tuple(ours[name].shape)} for {name!r}"
            )
        mapped[name] = value
    missing = sorted(set(ours) - set(mapped))
    if missing:
        raise ValueError(
            f"{path}: {len(missing)} tensors missing, e.g. "
            f"{[to_official_name(n) for n in missing[:5]]}"
        )
    model.load_state_dict(mapped, strict=True)
    return model.eval()


def to_official_state_dict(model: TrackerNet) -> OrderedDict[str, torch.Tensor]:
    """Our STARK-S/ST state dict under official names (for export and round-trip tests)."""
    return OrderedDict((to_official_name(k), v) for k, v in model.state_dict().items())
