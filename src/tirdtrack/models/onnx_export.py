"""ONNX export of a ``TrackerNet`` as the tracker runs it: a template encoder and a search step.

The tracker calls the network twice over: once per target (``encode_template``) and once per frame
(``forward_search`` against the cached template tokens). ONNX has one graph per model and a
session must be fed every graph input on every run, so the two are two files::

    OUT.onnx            search step (the file ``tirdtrack track --model`` is given)
    OUT.template.onnx   template encoder
    OUT.json            {"format": "tirdtrack-onnx", "model_config", "track_config", "io", ...}

The JSON (also stored in both files' ``metadata_props`` under ``"tirdtrack"``) carries the model
config (input encoding, crop geometry), the tracker settings chosen with the model, and the graph
I/O names, so the files alone rebuild the tracker. Both graphs have static shapes (batch 1): ONNX
Runtime then folds and fuses the most, and a tracker has one target.

Graph I/O (``D`` = ``d_model``; ``L`` = template tokens of one slot; ``T`` = template slots):

* template: ``z_<modality>`` ``(1, C, Ht, Wt)`` float32 encoded crops and ``z_mask``
  ``(1, Ht, Wt)`` bool (True = padded pixel, all False when the crop is inside the image) →
  ``z_tokens``, ``z_pos`` ``(L, 1, D)`` and ``z_token_mask`` ``(1, L)`` bool.
* search: ``z_tokens``, ``z_pos`` ``(T·L, 1, D)``, ``z_token_mask`` ``(1, T·L)`` (the slots
  concatenated in order), ``x_<modality>`` ``(1, C, Hs, Ws)``, ``x_mask`` ``(1, Hs, Ws)`` → the box
  head's raw outputs: ``center_logits`` ``(1, H, W)``, ``size_map`` and ``offset_map``
  ``(1, 2, H, W)`` for the centre head (the tracker decodes them with its window, as the torch
  path's ``decode_center`` does), ``boxes_xyxy`` ``(1, 4)`` for the corner head; ``score_logits``
  ``(1,)`` when the model has a score head.

An all-False mask gives the same sine positions as no mask and masks no key, so one graph serves
padded and unpadded crops. The wrappers call the network's own ``_tokens`` / ``forward_search``, so
the export follows any trunk, head or stream layout the model builder makes.
"""

from __future__ import annotations

import json
import logging
import os
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn

from tirdtrack.config.model import ModelConfig, model_config_to_dict

from .checkpoint import versions
from .net import TemplateCache, TrackerNet

__all__ = [
    "ONNX_FORMAT",
    "OnnxPaths",
    "export_onnx",
    "onnx_paths",
    "quantize_onnx",
    "read_onnx_meta",
]

log = logging.getLogger(__name__)

ONNX_FORMAT = "tirdtrack-onnx"
ONNX_FORMAT_VERSION = 1
#: the opset the TorchScript exporter writes (ONNX Runtime ≥ 1.14 runs it with every fusion)
DEFAULT_OPSET = 17


class OnnxPaths:
    """The three files of an export named after the search graph ``OUT.onnx``."""

    def __init__(self, search: str | Path) -> None:
        self.search = Path(search)
        stem = self.search.name.removesuffix(".onnx")
        self.template = self.search.with_name(f"{stem}.template.onnx")
        self.meta = self.search.with_name(f"{stem}.json")


def onnx_paths(search: str | Path) -> OnnxPaths:
    """Where the template graph and the JSON of the export ``search`` lie."""
    return OnnxPaths(search)


class _TemplateGraph(nn.Module):
    """Positional wrapper: per-modality template crops + padding mask → one slot's tokens."""

    def __init__(self, net: TrackerNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, *args: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        *crops, mask = args
        images = dict(zip(self.net.modalities, crops, strict=True))
        tokens, pos, token_mask = self.net._tokens(images, mask)
        assert token_mask is not None
        return tokens, pos, token_mask


class _SearchGraph(nn.Module):
    """Positional wrapper: concatenated template slots + search crops + mask → head outputs."""

    def __init__(self, net: TrackerNet, outputs: tuple[str, ...]) -> None:
        super().__init__()
        self.net = net
        self.outputs = outputs

    def forward(self, *args: torch.Tensor) -> tuple[torch.Tensor, ...]:
        z_tokens, z_pos, z_mask, *crops, x_mask = args
        # one slot holding all slots' tokens: forward_search concatenates slots, so it is the same
        cache = TemplateCache((z_tokens,), (z_pos,), (z_mask,))
        search = dict(zip(self.net.modalities, crops, strict=True))
        out = self.net.forward_search(cache, search, x_mask)
        return tuple(out[name] for name in self.outputs)


def search_outputs(net: TrackerNet) -> tuple[str, ...]:
    """The search graph's output names for ``net`` (see the module text)."""
    box = ("center_logits", "size_map", "offset_map") if net.has_center_head else ("boxes_xyxy",)
    return (*box, "score_logits") if net.has_score_head else box


def _export(
    module: nn.Module,
    args: tuple[torch.Tensor, ...],
    path: Path,
    inputs: list[str],
    outputs: list[str],
    opset: int,
    dynamo: bool,
) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with warnings.catch_warnings():
            # the TorchScript exporter warns that it is deprecated and traces shape checks
            warnings.simplefilter("ignore")
            kwargs: dict[str, Any] = {"input_names": inputs, "output_names": outputs}
            if dynamo:
                kwargs.update(dynamo=True, external_data=False)
            else:
                kwargs.update(dynamo=False, opset_version=opset, do_constant_folding=True)
            torch.onnx.export(module, args, str(tmp), **kwargs)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _set_metadata(path: Path, text: str) -> None:
    import onnx

    model = onnx.load(str(path))
    del model.metadata_props[:]
    entry = model.metadata_props.add()
    entry.key, entry.value = "tirdtrack", text
    model.producer_name = "tirdtrack"
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        onnx.save(model, str(tmp))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def export_onnx(
    path: str | Path,
    net: TrackerNet,
    cfg: ModelConfig,
    track_config: Mapping[str, Any] | None = None,
    *,
    opset: int = DEFAULT_OPSET,
    dynamo: bool = False,
) -> OnnxPaths:
    """Export ``net`` to ``path`` (search step), ``<stem>.template.onnx`` and ``<stem>.json``.

    Args:
        path: the search graph's file, ``*.onnx``.
        net: the network (exported in eval mode on the CPU; not changed).
        cfg: its model config (carried in the JSON).
        track_config: tracker settings the model was chosen with (``TrackConfig`` as a dict).
        opset: ONNX opset of the TorchScript exporter.
        dynamo: use the ``torch.export``-based exporter (needs ``onnxscript``; slower to export,
            the same graph speed here) instead of the TorchScript one.

    Returns:
        the three paths.
    """
    paths = OnnxPaths(path)
    if paths.search.suffix != ".onnx":
        raise ValueError(f"{paths.search}: an ONNX export must be named *.onnx")
    paths.search.parent.mkdir(parents=True, exist_ok=True)
    was_training = net.training
    net = net.eval()
    device = next(net.parameters()).device
    mods = net.modalities
    outputs = search_outputs(net)
    try:
        with torch.no_grad():
            net_cpu = net.to("cpu")
            z = tuple(
                torch.rand(1, net.in_channels[m], net.template_size, net.template_size)
                for m in mods
            )
            z_mask = torch.zeros(1, net.template_size, net.template_size, dtype=torch.bool)
            template = _TemplateGraph(net_cpu)
            tokens, pos, token_mask = template(*z, z_mask)
            slots = net.num_templates
            z_tokens, z_pos = torch.cat([tokens] * slots, 0), torch.cat([pos] * slots, 0)
            z_token_mask = torch.cat([token_mask] * slots, 1)
            x = tuple(
                torch.rand(1, net.in_channels[m], net.search_size, net.search_size) for m in mods
            )
            x_mask = torch.zeros(1, net.search_size, net.search_size, dtype=torch.bool)
            t_inputs = [*(f"z_{m}" for m in mods), "z_mask"]
            t_outputs = ["z_tokens", "z_pos", "z_token_mask"]
            _export(template, (*z, z_mask), paths.template, t_inputs, t_outputs, opset, dynamo)
            s_inputs = ["z_tokens", "z_pos", "z_token_mask", *(f"x_{m}" for m in mods), "x_mask"]
            _export(
                _SearchGraph(net_cpu, outputs),
                (z_tokens, z_pos, z_token_mask, *x, x_mask),
                paths.search,
                s_inputs,
                list(outputs),
                opset,
                dynamo,
            )
    finally:
        net.to(device).train(was_training)
    meta: dict[str, Any] = {
        "format": ONNX_FORMAT,
        "format_version": ONNX_FORMAT_VERSION,
        "model_config": model_config_to_dict(cfg),
        "versions": versions(),
        "io": {
            "template": {"inputs": t_inputs, "outputs": t_outputs},
            "search": {"inputs": s_inputs, "outputs": list(outputs)},
            "tokens_per_slot": int(tokens.shape[0]),
            "num_templates": int(net.num_templates),
            "d_model": int(net.d_model),
        },
        "template_file": paths.template.name,
        "quantized": None,
    }
    if track_config is not None:
        meta["track_config"] = dict(track_config)
    text = json.dumps(meta, indent=2, sort_keys=True)
    for p in (paths.template, paths.search):
        _set_metadata(p, text)
    _atomic_text(paths.meta, text + "\n")
    return paths


def read_onnx_meta(path: str | Path) -> dict[str, Any]:
    """The export's JSON: ``<stem>.json`` beside the file, else the file's ``metadata_props``.

    Raises:
        FileNotFoundError: no such file.
        ValueError: not a tirdtrack ONNX export, or its template graph is missing.
    """
    paths = OnnxPaths(path)
    if not paths.search.is_file():
        raise FileNotFoundError(f"ONNX model not found: {paths.search}")
    try:
        if paths.meta.is_file():
            meta = json.loads(paths.meta.read_text())
        else:
            import onnx

            model = onnx.load(str(paths.search), load_external_data=False)
            props = {p.key: p.value for p in model.metadata_props}
            if "tirdtrack" not in props:
                raise ValueError("no 'tirdtrack' entry in its metadata_props")
            meta = json.loads(props["tirdtrack"])
    except (OSError, ValueError) as exc:
        raise ValueError(f"{paths.search}: cannot read its tirdtrack metadata: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("format") != ONNX_FORMAT:
        raise ValueError(f"{paths.search}: not a {ONNX_FORMAT} export (tirdtrack model export)")
    if int(meta.get("format_version", 0)) > ONNX_FORMAT_VERSION:
        raise ValueError(
            f"{paths.search}: format_version {meta['format_version']} is newer than this "
            f"tirdtrack reads ({ONNX_FORMAT_VERSION})"
        )
    template = paths.search.with_name(str(meta.get("template_file", paths.template.name)))
    if not template.is_file():
        raise ValueError(f"{paths.search}: its template graph {template.name} is missing")
    return meta


def quantize_onnx(
    src: str | Path,
    dst: str | Path,
    mode: str = "dynamic",
    calibration: Mapping[str, Iterable[dict[str, Any]]] | None = None,
) -> OnnxPaths:
    """Write an int8 copy of the export ``src`` to ``dst`` (both graphs, metadata updated).

    Args:
        mode: ``"dynamic"`` (int8 weights, activations quantised per run; no data needed) or
            ``"static"`` (QDQ int8 weights and activations, scales from ``calibration``).
        calibration: static only: ``{"template": feeds, "search": feeds}``, the inputs the fp32
            tracker fed each graph on real or simulated frames
            (``track.calibration.record_feeds`` records them).
    """
    from onnxruntime.quantization import (
        CalibrationDataReader,
        QuantFormat,
        QuantType,
        quantize_dynamic,
        quantize_static,
    )

    s, d = OnnxPaths(src), OnnxPaths(dst)
    meta = read_onnx_meta(s.search)
    if mode not in ("dynamic", "static"):
        raise ValueError(f"quantize: mode must be dynamic or static, got {mode!r}")
    d.search.parent.mkdir(parents=True, exist_ok=True)
    if mode == "dynamic":
        for a, b in ((s.template, d.template), (s.search, d.search)):
            quantize_dynamic(str(a), str(b), weight_type=QuantType.QInt8)
    else:
        feeds = {k: list(v) for k, v in (calibration or {}).items()}
        if not feeds.get("template") or not feeds.get("search"):
            raise ValueError("quantize static: needs calibration feeds (--calib DATASET)")

        class _Reader(CalibrationDataReader):
            def __init__(self, feeds: list[dict[str, Any]]) -> None:
                self.it = iter(feeds)

            def get_next(self) -> dict[str, Any] | None:
                return next(self.it, None)

        for graph, a, b in (("template", s.template, d.template), ("search", s.search, d.search)):
            quantize_static(
                str(a),
                str(b),
                _Reader(feeds[graph]),
                quant_format=QuantFormat.QDQ,
                activation_type=QuantType.QUInt8,
                weight_type=QuantType.QInt8,
                per_channel=True,
            )
    meta["quantized"] = mode
    meta["template_file"] = d.template.name
    text = json.dumps(meta, indent=2, sort_keys=True)
    for p in (d.template, d.search):
        _set_metadata(p, text)
    _atomic_text(d.meta, text + "\n")
    return d
