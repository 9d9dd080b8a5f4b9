"""Cross-modal weight transfer (paper §IV-D): initialise a model from another one's weights.

Sources, detected from the file:

* **ours** (``save_checkpoint``), e.g. the phase-1 STARK-T: its one stream (or ``source_stream``)
  is copied into *every* stream of the target — the paper's thermal transfer initialises both the
  TIR and the depth backbone from the thermal tracker — plus, as ``parts`` say, the transformer,
  query, corner head and score head.
* **official STARK** ``.pth.tar`` (RGB transfer): read through the restricted unpickler, renamed by
  the official name map, then treated like ours with source stream ``rgb``.
* **torchvision ImageNet** state dict (``conv1.weight``, ``layer1.*``, ``fc.*`` / ``features.*``):
  into every stream's backbone; layers the trunk lacks (layer4, fc, classifier) are skipped.
* **NanoTrack** ``.pth`` (real RGB tracking, ``models/nanotrack.py``): its MobileNetV3 trunk into
  every stream's ``nanotrack``/``nanotrack_v3`` backbone (the trunk cut must match the model's),
  and each fresh adaptation layer set to start as grey → 0–255 replication (NanoTrack's input);
  the projection, transformer and heads stay fresh.
* ``None``: fresh — nothing is copied.

``streams`` narrows which target streams receive the per-stream parts (backbone, projection,
adapter): the depth-branch ablation fills only ``tir`` and leaves the depth stream as built.

Names that exist in source and target with different shapes are refused (``ValueError`` naming both
tensors), never silently skipped. The report lists what was loaded, what stayed freshly initialised
and which source tensors were not used.
"""

from __future__ import annotations

import logging
import pickle
import re
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import torch

from .nanotrack import init_grey_adapter, read_nanotrack_trunk
from .net import AdaptationLayer, TrackerNet
from .official import from_official_name, read_official_checkpoint

__all__ = ["DEFAULT_PARTS", "PARTS", "TransferReport", "read_source_state", "transfer_weights"]

log = logging.getLogger(__name__)

#: Transferable parts: ``backbone`` (trunk), ``proj`` (1×1 projection), ``adapter`` (input
#: layer), ``transformer`` (encoder/decoder layers present in both, and the query),
#: ``box_head``, ``score_head``.
PARTS = ("backbone", "proj", "adapter", "transformer", "box_head", "score_head")
#: paper-notes decision: backbones (with projection) into both streams, transformer and heads from
#: phase 1; adapters, modality embeddings and the merge start fresh.
DEFAULT_PARTS = ("backbone", "proj", "transformer", "box_head", "score_head")

_STREAM_RE = re.compile(r"^streams\.([a-z]+)\.(adapter|backbone|proj)\.(.+)$")


@dataclass
class TransferReport:
    """``loaded``: (target, source) name pairs copied; ``new``: target tensors left as built;
    ``skipped``: source tensors not used."""

    source: str
    loaded: list[tuple[str, str]] = field(default_factory=list)
    new: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    def summary(self) -> str:
        return (
            f"transfer from {self.source}: {len(self.loaded)} tensors loaded, "
            f"{len(self.new)} new, {len(self.skipped)} source tensors skipped"
        )


def read_source_state(source: str | Path) -> tuple[dict[str, torch.Tensor], str]:
    """Load a transfer source as ``(state dict in our naming or torchvision naming, kind)``.

    ``kind`` is ``"ours"``, ``"official"``, ``"torchvision"`` or ``"nanotrack"`` (trunk tensors
    under their NanoTrack names, ``features.*``).
    """
    path = Path(source)
    if not path.is_file():
        raise FileNotFoundError(f"transfer source not found: {path}")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        # Pickled objects inside: a NanoTrack file (NumPy scalars in its optimiser state) or an
        # official STARK file; each has its own restricted reader.
        obj = None
        try:
            trunk, _ = read_nanotrack_trunk(path)
        except ValueError:
            trunk = None
        if trunk is not None:
            return trunk, "nanotrack"
    except (RuntimeError, EOFError, zipfile.BadZipFile, OSError) as exc:
        raise ValueError(
            f"{path}: cannot read transfer source (truncated or corrupt?): {exc}"
        ) from exc
    if obj is None or (isinstance(obj, dict) and "net" in obj):
        net = read_official_checkpoint(path)
        return {from_official_name(k): v for k, v in net.items()}, "official"
    if isinstance(obj, dict) and isinstance(obj.get("state_dict"), dict):
        trunk, _ = read_nanotrack_trunk(path)
        return trunk, "nanotrack"
    if isinstance(obj, dict) and "model_state" in obj:
        return dict(obj["model_state"]), "ours"
    if isinstance(obj, dict) and obj and all(isinstance(v, torch.Tensor) for v in obj.values()):
        return dict(obj), "torchvision"
    raise ValueError(
        f"{path}: not a tirdtrack checkpoint, an official STARK checkpoint or a "
        "torchvision state dict"
    )


def _part_of(name: str) -> str | None:
    m = _STREAM_RE.match(name)
    if m:
        return m.group(2)
    head = name.split(".", 1)[0]
    if head in ("transformer", "query_embed"):
        return "transformer"
    if head in ("box_head", "score_head"):
        return head
    return None  # modality_embed, merge: always fresh


def _stream_names(names: Iterable[str]) -> list[str]:
    """The stream names (``tir``, ``depth``, ``rgb``) that occur in these tensor names."""
    return sorted({m.group(1) for k in names if (m := _STREAM_RE.match(k))})


def _wanted_stream(name: str, streams: Sequence[str] | None) -> bool:
    m = _STREAM_RE.match(name)
    return streams is None or m is None or m.group(1) in streams


def _plan(
    model: TrackerNet, state: Mapping[str, torch.Tensor], kind: str, source_stream: str | None
) -> dict[str, str]:
    """target name → source name, for every target tensor that has a source counterpart."""
    targets = model.state_dict()
    plan: dict[str, str] = {}
    if kind == "torchvision":
        for name in targets:
            m = _STREAM_RE.match(name)
            if m and m.group(2) == "backbone" and m.group(3).startswith("body."):
                rest = m.group(3)[len("body.") :]
                # torchvision MobileNetV3 keeps its trunk under ``features.``; ResNets at top level.
                for cand in (rest, f"features.{rest}"):
                    if cand in state:
                        plan[name] = cand
        return plan
    if kind == "nanotrack":
        for name in targets:
            m = _STREAM_RE.match(name)
            if m and m.group(2) == "backbone" and m.group(3).startswith("body."):
                cand = m.group(3)[len("body.") :]
                if cand in state:
                    plan[name] = cand
        return plan
    src_streams = _stream_names(state)
    if source_stream is None:
        if len(src_streams) != 1:
            raise ValueError(
                f"transfer: the source has streams {src_streams}; name the one to "
                "copy with source_stream"
            )
        source_stream = src_streams[0]
    elif source_stream not in src_streams:
        raise ValueError(
            f"transfer: source_stream {source_stream!r} not in source streams {src_streams}"
        )
    for name in targets:
        m = _STREAM_RE.match(name)
        cand = f"streams.{source_stream}.{m.group(2)}.{m.group(3)}" if m else name
        if cand in state:
            plan[name] = cand
    return plan


def _check_nanotrack_cut(model: TrackerNet, source: str | Path) -> None:
    _, cut = read_nanotrack_trunk(source)
    names = {stream.backbone.name for stream in model.streams.values()}
    if names != {cut}:
        raise ValueError(
            f"{source}: a NanoTrack {cut!r} trunk cannot fill backbones {sorted(names)}; "
            f"build the model with model.backbone.name={cut}"
        )


def transfer_weights(
    model: TrackerNet,
    source: str | Path | None,
    parts: Sequence[str] = DEFAULT_PARTS,
    source_stream: str | None = None,
    streams: Sequence[str] | None = None,
) -> TransferReport:
    """Copy weights from ``source`` into ``model`` in place (see the module docstring).

    Args:
        model: the freshly built target.
        source: checkpoint path, or ``None`` for a fresh start.
        parts: subset of ``PARTS`` to copy (torchvision sources only ever fill backbones).
        source_stream: which stream of a multi-stream source to copy from.
        streams: target streams that receive the per-stream parts; ``None`` = every stream.

    Raises:
        ValueError: unknown part or stream, unreadable source, or a shape mismatch (names both
            tensors).
    """
    bad = sorted(set(parts) - set(PARTS))
    if bad:
        raise ValueError(f"transfer: unknown parts {bad}; expected a subset of {PARTS}")
    targets = model.state_dict()
    if streams is not None:
        own_streams = _stream_names(targets)
        unknown = sorted(set(streams) - set(own_streams))
        if unknown:
            raise ValueError(
                f"transfer: streams {unknown} are not in the model (it has {own_streams})"
            )
    if source is None:
        report = TransferReport("fresh", new=sorted(targets))
        log.info(report.summary())
        return report
    state, kind = read_source_state(source)
    if kind == "nanotrack":
        _check_nanotrack_cut(model, source)
    plan = {
        t: s
        for t, s in _plan(model, state, kind, source_stream).items()
        if _part_of(t) in parts and _wanted_stream(t, streams)
    }
    for t, s in plan.items():
        if tuple(state[s].shape) != tuple(targets[t].shape):
            raise ValueError(
                f"{source}: cannot transfer {s!r} {tuple(state[s].shape)} into "
                f"{t!r} {tuple(targets[t].shape)}: shapes differ"
            )
    with torch.no_grad():
        for t, s in plan.items():
            targets[t].copy_(state[s])
        if kind == "nanotrack":
            # the trunk expects 0-255 grey images: fresh adapters start as that replication
            for m, stream in model.streams.items():
                wanted = streams is None or m in streams
                if wanted and isinstance(stream.adapter, AdaptationLayer):
                    init_grey_adapter(stream.adapter)
    used = set(plan.values())
    report = TransferReport(
        source=f"{source} ({kind})",
        loaded=sorted(plan.items()),
        new=sorted(set(targets) - set(plan)),
        skipped=sorted(set(state) - used),
    )
    log.info(report.summary())
    return report
