"""Official STARK compatibility: the name map covers the manifests exactly, and an
official-format checkpoint (pickled stand-in settings, our weights under official names) loads
back to identical outputs through the restricted unpickler — without running pickled code."""

from __future__ import annotations

import pickle
import sys
import types
from pathlib import Path

import pytest
import torch

from tirdtrack.models import build_model, load_official_stark, official_stark_config
from tirdtrack.models.official import (
    from_official_name,
    read_official_checkpoint,
    to_official_name,
    to_official_state_dict,
)

REFERENCE = Path(__file__).resolve().parents[3] / "shared" / "reference"


def _manifest(name: str) -> list[tuple[str, tuple[int, ...], str]]:
    path = REFERENCE / name
    if not path.is_file():
        pytest.skip(f"manifest not found: {path}")
    rows = []
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        key, shape, kind = line.split("\t")[:3]
        dims = tuple(int(d) for d in shape.strip("[]").split(",") if d.strip())
        rows.append((key, dims, kind))
    return rows


@pytest.mark.parametrize(
    ("tsv", "st"), [("stark_s50_state_dict.tsv", False), ("stark_st50_state_dict.tsv", True)]
)
def test_name_map_covers_manifest_one_to_one(tsv: str, st: bool) -> None:
    rows = _manifest(tsv)
    assert len(rows) == (466 if st else 460)
    model = build_model(official_stark_config(st))
    ours = model.state_dict()
    params = {n for n, _ in model.named_parameters()}
    mapped = {}
    for key, shape, kind in rows:
        name = from_official_name(key)
        assert name in ours, key
        assert tuple(ours[name].shape) == shape, key
        assert (name in params) == (kind == "param"), key  # FrozenBN stays a buffer
        assert to_official_name(name) == key
        mapped[key] = name
    assert len(set(mapped.values())) == len(rows) == len(ours)  # a bijection


class _Settings:
    """Stand-in for ``lib.train.admin.settings.Settings`` (holds an env object, as official)."""

    def __init__(self) -> None:
        self.env = _Env()
        self.script_name = "stark_st2"


class _Env:
    def __init__(self) -> None:
        self.workspace_dir = "/data/stark"


@pytest.fixture
def official_module() -> types.ModuleType:
    """Register the stand-ins under the official module name while pickling, then remove them
    so loading cannot import them."""
    names = ["lib", "lib.train", "lib.train.admin", "lib.train.admin.settings"]
    mods = {n: types.ModuleType(n) for n in names}
    for cls in (_Settings, _Env):
        cls.__module__ = "lib.train.admin.settings"
        cls.__qualname__ = cls.__name__.lstrip("_")
        setattr(mods[names[-1]], cls.__qualname__, cls)
    sys.modules.update(mods)
    yield mods[names[-1]]
    for n in names:
        sys.modules.pop(n, None)


def _write_official(path: Path, model: torch.nn.Module, legacy: bool, net_type: str) -> None:
    ckpt = {
        "epoch": 50,
        "actor_type": "STARKSTActor",
        "net_type": net_type,
        "net": to_official_state_dict(model),
        "net_info": None,
        "constructor": None,
        "optimizer": {"state": {}, "param_groups": [{"lr": 1e-4}]},
        "stats": None,
        "settings": _Settings(),
    }
    torch.save(ckpt, path, _use_new_zipfile_serialization=not legacy)


@pytest.mark.slow
@pytest.mark.parametrize(("st", "legacy"), [(True, False), (False, True)])
def test_official_format_round_trip(
    tmp_path: Path, official_module: types.ModuleType, st: bool, legacy: bool
) -> None:
    torch.manual_seed(1)
    model = build_model(official_stark_config(st)).eval()
    path = tmp_path / "STARK_ep0050.pth.tar"
    # The released S50 file carries an old internal net_type (stark.md §4.1): must not matter.
    _write_official(path, model, legacy, "STARKST" if st else "LittleBoy_clean_corner")
    for n in list(sys.modules):
        if n.startswith("lib"):
            sys.modules.pop(n)
    with pytest.raises(pickle.UnpicklingError):  # the plain safe loader refuses the settings
        torch.load(path, weights_only=True)
    loaded = load_official_stark(path)
    assert loaded.has_score_head == st and loaded.num_templates == (2 if st else 1)
    g = torch.Generator().manual_seed(2)
    z = {"rgb": torch.randn(1, 3, 128, 128, generator=g)}
    x = {"rgb": torch.randn(1, 3, 320, 320, generator=g)}
    with torch.no_grad():
        a, b = model(z, x), loaded(z, x)
    torch.testing.assert_close(b["boxes"], a["boxes"], rtol=0, atol=0)
    if st:
        torch.testing.assert_close(b["score_logits"], a["score_logits"], rtol=0, atol=0)


class _Evil:
    """Unpickling this would create ``marker`` on disk (a stand-in for arbitrary code)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (open, (self.marker, "w"))


def test_restricted_unpickler_executes_nothing(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.pth.tar"
    torch.save(
        {
            "net": {"query_embed.weight": torch.ones(1, 4)},
            "settings": _Evil(str(marker)),
            "stats": {"x": [1, 2, {3}]},
        },
        path,
    )
    net = read_official_checkpoint(path)
    assert not marker.exists()
    torch.testing.assert_close(net["query_embed.weight"], torch.ones(1, 4))


def test_bad_files_are_named(tmp_path: Path) -> None:
    good = tmp_path / "ok.pth.tar"
    torch.save({"net": {"query_embed.weight": torch.ones(1, 256)}}, good)
    cut = tmp_path / "cut.pth.tar"
    cut.write_bytes(good.read_bytes()[:200])
    with pytest.raises(ValueError, match=r"cut\.pth\.tar"):
        read_official_checkpoint(cut)
    with pytest.raises(FileNotFoundError, match="missing"):
        read_official_checkpoint(tmp_path / "missing.pth.tar")
    no_net = tmp_path / "no_net.pth.tar"
    torch.save({"model": {}}, no_net)
    with pytest.raises(ValueError, match="'net'"):
        read_official_checkpoint(no_net)
    wrong = tmp_path / "wrong.pth.tar"
    torch.save({"net": {"query_embed.weight": torch.ones(2, 256)}}, wrong)
    with pytest.raises(ValueError, match=r"query_embed\.weight"):
        load_official_stark(wrong)
    unknown = tmp_path / "unknown.pth.tar"
    torch.save({"net": {"backbone.1.foo": torch.ones(1)}}, unknown)
    with pytest.raises(ValueError, match=r"backbone\.1\.foo"):
        load_official_stark(unknown)
    partial = tmp_path / "partial.pth.tar"
    torch.save({"net": {"query_embed.weight": torch.ones(1, 256)}}, partial)
    with pytest.raises(ValueError, match="missing"):
        load_official_stark(partial)


@pytest.mark.slow
def test_st101_variant_counts() -> None:
    # stark.md §4.2: ST101 = ST50 with 23 layer3 blocks, 721 entries, 47,167,299 parameters.
    model = build_model(official_stark_config(True, depth=101))
    assert len(model.state_dict()) == 721
    assert sum(p.numel() for p in model.parameters()) == 47_167_299
