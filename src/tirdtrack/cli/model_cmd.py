"""``tirdtrack model``: inspect a model, import official STARK weights, export to safetensors.

* ``info CONFIG.yaml|CKPT`` — modalities, crop geometry, parameter counts per part, size.
* ``import-stark OFFICIAL.pth.tar OUT.pt`` — an official STARK-S50/ST50/ST101 checkpoint (read
  with the restricted unpickler) → our checkpoint format, usable by ``tirdtrack track --model``.
* ``export CKPT OUT.safetensors`` — weights as safetensors + ``OUT.json`` (the model config).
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
            "  export CKPT OUT.safetensors         weights + OUT.json (the model config)"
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
    exp = sub.add_parser("export", help="checkpoint → .safetensors + .json config")
    exp.add_argument("checkpoint", type=Path)
    exp.add_argument("out", type=Path)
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
        export_safetensors,
        load_checkpoint,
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
    net, cfg = load_checkpoint(args.checkpoint)
    from tirdtrack.models.checkpoint import read_checkpoint

    full = read_checkpoint(args.checkpoint).get("config")
    track = full.get("track") if isinstance(full, dict) else None
    track = _track_with_overrides(
        track if isinstance(track, dict) else None, args.track_overrides, args.checkpoint
    )
    out = export_safetensors(args.out, net, cfg, track)
    print(f"{args.checkpoint} → {out} + {out.with_suffix('.json')}")
    return 0


def _track_with_overrides(track: dict | None, overrides: list[str], source: Path) -> dict | None:
    """The run's ``track`` section with ``track.KEY=VALUE`` overrides, checked by the schema."""
    if not overrides:
        return track
    from tirdtrack.config import TrackConfig, config_from_dict, config_to_dict
    from tirdtrack.config.loader import ConfigError, apply_overrides

    keys = []
    for text in overrides:
        if not text.startswith("track."):
            raise ConfigError(f"model export --set {text!r}: only track.KEY=VALUE is exported")
        keys.append(text.removeprefix("track."))
    base = config_to_dict(config_from_dict(TrackConfig, track or {}, f"{source} (track config)"))
    merged = apply_overrides(TrackConfig, base, keys)
    return config_to_dict(config_from_dict(TrackConfig, merged, "model export --set"))
