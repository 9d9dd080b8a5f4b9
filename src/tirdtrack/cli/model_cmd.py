"""``tirdtrack model``: inspect a model, import official STARK weights, export to safetensors.

* ``info CONFIG.yaml|CKPT`` — modalities, crop geometry, parameter counts per part, size.
* ``import-stark OFFICIAL.pth.tar OUT.pt`` — an official STARK-S50/ST50/ST101 checkpoint (read
  with the restricted unpickler) → our checkpoint format, usable by ``tirdtrack track --model``.
* ``export M OUT.safetensors`` — weights as safetensors + ``OUT.json`` (the model config).
* ``export M --format onnx OUT.onnx [--quantize dynamic|static --calib DATASET]`` — the template
  encoder (``OUT.template.onnx``) and the search step (``OUT.onnx``) for ONNX Runtime, with the
  model and tracker config in ``OUT.json`` and in the files' metadata.

``M`` is a checkpoint (``.pt``) or an exported ``.safetensors`` model (e.g. a shipped one).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # torch stays unimported until a command runs (fast ``--help``)
    from tirdtrack.config.model import ModelConfig
    from tirdtrack.models import TrackerNet


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help_text,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Inspect a model, import official STARK weights, export to safetensors.\n\n"
            "  info CONFIG.yaml|CKPT               streams, crops, parameters per part, size\n"
            "  import-stark OFFICIAL.pth.tar OUT   official STARK-S50/ST50/ST101 (restricted\n"
            "                                      unpickler) -> checkpoint for track --model\n"
            "  export M OUT.safetensors            weights + OUT.json (the model config)\n"
            "  export M --format onnx OUT.onnx     template + search graphs for ONNX Runtime\n"
            "                                      (+ OUT.template.onnx, OUT.json)"
        ),
    )
    sub = p.add_subparsers(dest="model_action", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="summarise a model config or checkpoint")
    info.add_argument("source", type=Path, help="experiment/model YAML, checkpoint or .safetensors")
    info.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="config override (YAML sources only), e.g. model.backbone.name=resnet18",
    )
    imp = sub.add_parser("import-stark", help="official STARK .pth.tar → tirdtrack checkpoint")
    imp.add_argument("official", type=Path)
    imp.add_argument("out", type=Path)
    exp = sub.add_parser(
        "export", help="checkpoint / .safetensors → .safetensors or ONNX (+ .json config)"
    )
    exp.add_argument("checkpoint", type=Path, help="checkpoint (.pt) or .safetensors model")
    exp.add_argument("out", type=Path)
    exp.add_argument(
        "--format",
        choices=("safetensors", "onnx"),
        default=None,
        help="default: from OUT's suffix (.onnx → onnx, else safetensors)",
    )
    exp.add_argument(
        "--quantize",
        choices=("dynamic", "static"),
        default=None,
        help="onnx only: int8 weights (dynamic) or weights + activations (static, needs --calib)",
    )
    exp.add_argument(
        "--calib",
        type=Path,
        metavar="DATASET",
        help="dataset or sequence folder whose frames calibrate --quantize static",
    )
    exp.add_argument(
        "--calib-frames", type=int, default=200, help="search feeds for static calibration"
    )
    exp.add_argument(
        "--set",
        dest="track_overrides",
        action="append",
        default=[],
        metavar="track.KEY=VALUE",
        help="tracker setting the exported model carries (chosen on the val suite), e.g. "
        "track.depth_window_m=1.0; repeatable",
    )
    return p


def _load_any(source: Path, overrides: list[str]) -> tuple[TrackerNet, ModelConfig]:
    from tirdtrack.models import build_model, load_checkpoint, load_safetensors

    if source.suffix in (".yaml", ".yml"):
        from tirdtrack.config import load_config

        cfg = load_config(source, overrides).model
        return build_model(cfg), cfg
    if overrides:
        raise ValueError(f"{source}: --set applies to YAML configs only")
    if source.suffix == ".safetensors":
        return load_safetensors(source)
    return load_checkpoint(source)


def run(args: argparse.Namespace) -> int:
    from tirdtrack.models import (
        load_official_stark,
        official_stark_config,
        save_checkpoint,
    )
    from tirdtrack.models.build import summarize

    if args.model_action == "info":
        net, cfg = _load_any(args.source, args.overrides)
        facts = summarize(net)
        print(f"{cfg.name}: {args.source}")
        for key, value in facts.items():
            if key == "parts":
                continue
            if key == "state_dict_mb":
                value = f"{value:.1f} MB (fp32 state dict)"
            elif isinstance(value, int) and not isinstance(value, bool):
                value = f"{value:,}"
            print(f"  {key:14s} {value}")
        for part, count in facts["parts"].items():
            print(f"    {part:32s} {count:>12,}")
        return 0
    if args.model_action == "import-stark":
        net = load_official_stark(args.official)
        depth = int(net.streams["rgb"].backbone.name.removeprefix("resnet"))
        cfg = official_stark_config(net.has_score_head, depth)
        save_checkpoint(args.out, net, cfg, {"imported_from": str(args.official)})
        print(f"{args.official} → {args.out} ({cfg.name}, {len(net.state_dict())} tensors)")
        return 0
    return _export(args)


def _export(args: argparse.Namespace) -> int:
    from tirdtrack.models import export_safetensors, load_checkpoint, load_safetensors
    from tirdtrack.models.checkpoint import read_checkpoint, safetensors_track_config

    src: Path = args.checkpoint
    if not src.is_file():
        raise FileNotFoundError(f"{src}: model not found")
    fmt = args.format or ("onnx" if args.out.suffix == ".onnx" else "safetensors")
    if fmt != "onnx" and (args.quantize or args.calib):
        raise ValueError("--quantize / --calib apply to --format onnx only")
    if args.calib is not None and args.quantize != "static":
        raise ValueError("--calib calibrates --quantize static only")
    if src.suffix == ".safetensors":
        net, cfg = load_safetensors(src)
        track = safetensors_track_config(src)
    else:
        net, cfg = load_checkpoint(src)
        full = read_checkpoint(src).get("config")
        track = full.get("track") if isinstance(full, dict) else None
    track = _track_with_overrides(
        track if isinstance(track, dict) else None, args.track_overrides, src
    )
    if fmt == "safetensors":
        out = export_safetensors(args.out, net, cfg, track)
        print(f"{src} → {out} + {out.with_suffix('.json')}")
        return 0
    from tirdtrack.models.onnx_export import export_onnx, onnx_paths, quantize_onnx

    if args.out.suffix != ".onnx":
        raise ValueError(f"{args.out}: an ONNX export must be named *.onnx")
    if args.quantize is None:
        paths = export_onnx(args.out, net, cfg, track)
    else:
        import tempfile

        with tempfile.TemporaryDirectory(
            dir=args.out.parent if args.out.parent.exists() else None
        ) as tmp:
            fp32 = export_onnx(Path(tmp) / "fp32.onnx", net, cfg, track)
            calib = None
            if args.quantize == "static":
                if args.calib is None:
                    raise ValueError("--quantize static needs --calib DATASET")
                from tirdtrack.io.dataset import open_path
                from tirdtrack.track.calibration import record_feeds

                calib = record_feeds(fp32.search, open_path(args.calib), args.calib_frames)
            paths = quantize_onnx(fp32.search, args.out, args.quantize, calib)
    paths = onnx_paths(paths.search)
    print(f"{src} → {paths.search} (search step) + {paths.template} (template) + {paths.meta}")
    return 0


def _track_with_overrides(track: dict | None, overrides: list[str], source: Path) -> dict | None:
    """The run's ``track`` section with ``track.KEY=VALUE`` overrides, checked by the schema."""
    if not overrides:
        return track
    from tirdtrack.config import ConfigError, config_to_dict, parse_override, resolve_track_config

    given: dict[str, str] = {}
    for text in overrides:
        path, raw = parse_override(text)
        if len(path) != 2 or path[0] != "track":
            raise ConfigError(f"model export --set {text!r}: only track.KEY=VALUE is exported")
        given[path[1]] = raw
    carried = resolve_track_config(track, where=f"{source} (track config)")
    return config_to_dict(resolve_track_config(carried, given, where="model export --set"))
