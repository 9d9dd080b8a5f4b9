"""An ONNX Runtime backend for :class:`~tirdtrack.track.net_tracker.NetTracker`.

``OnnxTrackerNet`` is a thin adapter: it offers exactly the network interface the tracker reads
from a torch ``TrackerNet`` — the attributes ``modalities``, ``in_channels``, ``template_size``,
``search_size``, ``template_factor``, ``search_factor``, ``stride``, ``feature_size``,
``num_templates``, ``dynamic_slot`` and the methods ``encode_template``, ``update_template``,
``search`` (the same typed ``models.output.SearchOutput``), ``to`` and ``eval`` — and runs the
two graphs of :func:`tirdtrack.models.onnx_export.export_onnx` underneath. Cropping, encoding, the
Hanning and depth windows and the map-back stay the tracker's own, so both backends share every
line of tracking logic; the centre head's maps are decoded by the same ``SearchOutput.decode``
(window included), so the arg-max and the reported logit are the same function of the maps.

Providers: ``device="cpu"`` runs the CPU provider with ``threads`` intra-op threads (default: what
torch uses, i.e. ``OMP_NUM_THREADS``); ``"cuda"`` / ``"cuda:N"`` the CUDA provider when this
``onnxruntime`` build has it (``onnxruntime-gpu``), else a clear error. Thread spinning is off: on
a robot's shared CPU a spinning pool steals the cores the other processes need (docs/tracking.md).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from tirdtrack.config.model import ModelConfig, model_config_from_dict
from tirdtrack.models.onnx_export import OnnxPaths, read_onnx_meta
from tirdtrack.models.output import SearchOutput

__all__ = [
    "OnnxTemplateCache",
    "OnnxTrackerNet",
    "load_onnx_model",
    "ort_providers",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class OnnxTemplateCache:
    """Per slot ``tokens``, ``pos`` ``(L, 1, D)`` float32 and ``mask`` ``(1, L)`` bool arrays."""

    tokens: tuple[np.ndarray, ...]
    pos: tuple[np.ndarray, ...]
    masks: tuple[np.ndarray, ...]

    def feed(self) -> dict[str, np.ndarray]:
        """The search graph's template inputs: slots concatenated in order."""
        return {
            "z_tokens": np.concatenate(self.tokens, 0),
            "z_pos": np.concatenate(self.pos, 0),
            "z_token_mask": np.concatenate(self.masks, 1),
        }


def ort_providers(device: str) -> list[Any]:
    """ONNX Runtime providers for a device string (``cpu``, ``cuda``, ``cuda:N``)."""
    import onnxruntime as ort

    dev = str(device)
    if dev == "cpu":
        return ["CPUExecutionProvider"]
    if dev.startswith("cuda"):
        if "CUDAExecutionProvider" not in ort.get_available_providers():
            raise ValueError(
                f"device {dev}: this onnxruntime has no CUDA provider (available: "
                f"{ort.get_available_providers()}); install onnxruntime-gpu or use --device cpu"
            )
        index = int(dev.partition(":")[2] or 0)
        return [("CUDAExecutionProvider", {"device_id": index}), "CPUExecutionProvider"]
    raise ValueError(f"ONNX backend: unknown device {dev!r}; expected cpu, cuda or cuda:N")


class OnnxTrackerNet:
    """The export at ``path`` behind the ``TrackerNet`` interface the tracker uses.

    Args:
        path: the search graph ``OUT.onnx`` of an export (its template graph and JSON beside it).
        device: ``cpu``, ``cuda`` or ``cuda:N`` (see the module text).
        threads: intra-op threads of the CPU provider; ``None`` = ``torch.get_num_threads()``.
    """

    def __init__(self, path: str | Path, device: str = "cpu", threads: int | None = None) -> None:
        import onnxruntime as ort

        self.path = Path(path)
        self.meta = read_onnx_meta(self.path)
        self.config: ModelConfig = model_config_from_dict(
            self.meta["model_config"], where=f"{self.path}: model_config"
        )
        cfg = self.config
        self.modalities: tuple[str, ...] = tuple(cfg.modalities)
        io = self.meta["io"]
        self.template_size = int(cfg.template_size)
        self.search_size = int(cfg.search_size)
        self.template_factor = float(cfg.template_factor)
        self.search_factor = float(cfg.search_factor)
        self.num_templates = int(io["num_templates"])
        self.stride = int(cfg.stride)
        self.feature_size = self.search_size // self.stride
        self.dynamic_slot: int | None = 1 if self.num_templates > 1 else None
        outputs = tuple(io["search"]["outputs"])
        self._outputs = outputs
        self.has_score_head = "score_logits" in outputs
        self.has_center_head = "center_logits" in outputs
        opts = ort.SessionOptions()
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        opts.intra_op_num_threads = int(threads if threads is not None else torch.get_num_threads())
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        providers = ort_providers(device)
        paths = OnnxPaths(self.path)
        template_file = self.path.with_name(
            str(self.meta.get("template_file", paths.template.name))
        )
        try:
            self._template = ort.InferenceSession(str(template_file), opts, providers=providers)
            self._search = ort.InferenceSession(str(self.path), opts, providers=providers)
        except Exception as exc:  # onnxruntime raises its own Fail / InvalidGraph types
            raise ValueError(f"{self.path}: onnxruntime cannot load the export: {exc}") from exc
        shapes = {i.name: i.shape for i in self._template.get_inputs()}
        self.in_channels = {m: int(shapes[f"z_{m}"][1]) for m in self.modalities}
        #: called with ``(graph name, feed)`` before every run, e.g. to record calibration data
        self.on_feed: Callable[[str, dict[str, np.ndarray]], None] | None = None

    # torch-module conveniences the tracker calls
    def to(self, device: Any) -> OnnxTrackerNet:
        """No-op: the session's provider was fixed at construction."""
        return self

    def eval(self) -> OnnxTrackerNet:
        return self

    def _run(self, session: Any, name: str, feed: dict[str, np.ndarray]) -> list[np.ndarray]:
        if self.on_feed is not None:
            self.on_feed(name, feed)
        return session.run(None, feed)

    def _slot(
        self, template: Mapping[str, torch.Tensor], mask: torch.Tensor | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        for m in self.modalities:
            x = template[m]
            want = (1, self.in_channels[m], self.template_size, self.template_size)
            if tuple(x.shape) != want:
                raise ValueError(f"template[{m!r}]: expected {want}, got {tuple(x.shape)}")
        feed = {f"z_{m}": _array(template[m]) for m in self.modalities}
        size = self.template_size
        feed["z_mask"] = (
            _array(mask, bool) if mask is not None else np.zeros((1, size, size), dtype=bool)
        )
        tokens, pos, token_mask = self._run(self._template, "template", feed)
        return tokens, pos, token_mask

    def encode_template(
        self, template: Mapping[str, torch.Tensor], template_mask: torch.Tensor | None = None
    ) -> OnnxTemplateCache:
        """Encode ``(1, C, Ht, Wt)`` crops once; the slot fills every template slot."""
        tok, pos, mask = self._slot(template, template_mask)
        n = self.num_templates
        return OnnxTemplateCache((tok,) * n, (pos,) * n, (mask,) * n)

    def update_template(
        self,
        cache: OnnxTemplateCache,
        slot: int,
        template: Mapping[str, torch.Tensor],
        template_mask: torch.Tensor | None = None,
    ) -> OnnxTemplateCache:
        """A new cache with slot ``slot`` re-encoded (STARK-ST's dynamic template)."""
        if not 0 <= slot < self.num_templates:
            raise ValueError(f"template slot {slot} out of range 0..{self.num_templates - 1}")
        tok, pos, mask = self._slot(template, template_mask)

        def put(seq: tuple, value: np.ndarray) -> tuple:
            return (*seq[:slot], value, *seq[slot + 1 :])

        return OnnxTemplateCache(
            put(cache.tokens, tok), put(cache.pos, pos), put(cache.masks, mask)
        )

    def search(
        self,
        cache: OnnxTemplateCache,
        search: Mapping[str, torch.Tensor],
        search_mask: torch.Tensor | None = None,
    ) -> SearchOutput:
        """One search crop against the cache: the typed output ``TrackerNet.search`` gives."""
        size = self.search_size
        feed = cache.feed()
        for m in self.modalities:
            x = search[m]
            want = (1, self.in_channels[m], size, size)
            if tuple(x.shape) != want:
                raise ValueError(f"search[{m!r}]: expected {want}, got {tuple(x.shape)}")
            feed[f"x_{m}"] = _array(x)
        feed["x_mask"] = (
            _array(search_mask, bool)
            if search_mask is not None
            else np.zeros((1, size, size), dtype=bool)
        )
        raw = dict(zip(self._outputs, self._run(self._search, "search", feed), strict=True))
        got = {k: torch.from_numpy(v) for k, v in raw.items()}
        return SearchOutput(
            boxes_xyxy=got.get("boxes_xyxy"),
            score_logits=got.get("score_logits"),
            center_logits=got.get("center_logits"),
            size_map=got.get("size_map"),
            offset_map=got.get("offset_map"),
        )

    def forward_search(
        self,
        cache: OnnxTemplateCache,
        search: Mapping[str, torch.Tensor],
        search_mask: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        """``search(...).as_dict()``: the keys and shapes of ``TrackerNet.forward_search``."""
        return self.search(cache, search, search_mask).as_dict()


def _array(x: torch.Tensor, dtype: type = np.float32) -> np.ndarray:
    """A CPU tensor as a contiguous array (no copy when it already is one)."""
    return np.ascontiguousarray(x.detach().cpu().numpy(), dtype=dtype)


def load_onnx_model(
    path: str | Path, device: str = "cpu", threads: int | None = None
) -> tuple[OnnxTrackerNet, ModelConfig, dict[str, Any] | None]:
    """``(backend, model config, carried track config or None)`` of an ONNX export."""
    net = OnnxTrackerNet(path, device, threads)
    track = net.meta.get("track_config")
    return net, net.config, dict(track) if isinstance(track, Mapping) else None
