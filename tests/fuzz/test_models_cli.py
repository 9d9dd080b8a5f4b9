"""Fuzz the model readers and the CLI end to end (``inspect``, ``track``).

Model files are larger (a tiny ResNet-18 model is ~11 MB), so their tests take a quarter of the
per-test budget. The CLI tests run ``tirdtrack inspect`` and ``tirdtrack track`` in-process on
mutated sequence folders: exit 0, or exit 2 with one line naming the file; and ``track`` never
writes outside ``--out``.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from tirdtrack.cli.main import main
from tirdtrack.models import build_model, export_safetensors, load_checkpoint, load_safetensors
from tirdtrack.models.checkpoint import save_checkpoint

from ..io.tinyseq import tiny_data, tiny_meta
from ..models.models_tiny import tiny_config
from .harness import EXAMPLES, FUZZ, HOSTILE, MUTATIONS, check, drop, mutate, paths_of, swap, write

SMALL = settings(FUZZ, max_examples=max(5, EXAMPLES // 4))
HALF = settings(FUZZ, max_examples=max(5, EXAMPLES // 2))


@dataclass(frozen=True, repr=False)
class ModelSeeds:
    ckpt: bytes
    raw: dict
    safetensors: bytes
    sidecar_doc: dict

    def __repr__(self) -> str:
        return "ModelSeeds()"


@pytest.fixture(scope="module")
def model_seeds(tmp_path_factory: pytest.TempPathFactory) -> ModelSeeds:
    root = tmp_path_factory.mktemp("fuzzmodels")
    torch.manual_seed(0)
    cfg = tiny_config("tird_fast")
    net = build_model(cfg)
    ckpt = save_checkpoint(root / "m.pt", net, cfg)
    st_path = export_safetensors(root / "m.safetensors", net, cfg)
    return ModelSeeds(
        ckpt=ckpt.read_bytes(),
        raw=torch.load(ckpt, weights_only=True),
        safetensors=st_path.read_bytes(),
        sidecar_doc=json.loads(st_path.with_suffix(".json").read_text()),
    )


@SMALL
@given(ops=MUTATIONS)
def test_checkpoint_bytes(model_seeds: ModelSeeds, ops: list) -> None:
    with tempfile.TemporaryDirectory(prefix="tirdfuzz") as d:
        p = write(Path(d) / "m.pt", mutate(model_seeds.ckpt, ops))
        check("checkpoint .pt", lambda: load_checkpoint(p), (p,))


_TENSOR_SWAPS = st.sampled_from(["nan", "inf", "string", "int", "scalar", "shape", "negate"])


@SMALL
@given(data=st.data())
def test_checkpoint_values(model_seeds: ModelSeeds, data: st.DataObject) -> None:
    raw = dict(model_seeds.raw)
    what = data.draw(st.sampled_from(["key", "tensor"]))
    if what == "key":
        key = data.draw(st.sampled_from(sorted(raw)))
        if data.draw(st.booleans(), "drop"):
            del raw[key]
        else:
            raw[key] = data.draw(HOSTILE, "value")
    else:
        state = dict(raw["model_state"])
        name = data.draw(st.sampled_from(sorted(state)))
        t = state[name]
        kind = data.draw(_TENSOR_SWAPS)
        if kind in ("nan", "inf") and t.is_floating_point():
            t = t.clone().fill_(float(kind))
        elif kind == "string":
            t = "weights"  # type: ignore[assignment]
        elif kind == "int":
            t = t.to(torch.int64)
        elif kind == "scalar":
            t = torch.tensor(1.0)
        elif kind == "shape":
            t = torch.zeros(3, 3)
        else:
            t = -t
        state[name] = t
        raw["model_state"] = state
    with tempfile.TemporaryDirectory(prefix="tirdfuzz") as d:
        p = Path(d) / "m.pt"
        torch.save(raw, p)
        check("checkpoint .pt", lambda: load_checkpoint(p), (p,))


@SMALL
@given(data=st.data())
def test_safetensors_sidecar(model_seeds: ModelSeeds, data: st.DataObject) -> None:
    path = data.draw(st.sampled_from(paths_of(model_seeds.sidecar_doc)))
    doc = (
        drop(model_seeds.sidecar_doc, path)
        if path and data.draw(st.booleans(), "drop")
        else swap(model_seeds.sidecar_doc, path, data.draw(HOSTILE, "value"))
    )
    ops = data.draw(st.one_of(st.just([]), MUTATIONS), "bytes")
    with tempfile.TemporaryDirectory(prefix="tirdfuzz") as d:
        p = write(Path(d) / "m.safetensors", model_seeds.safetensors)
        side = write(Path(d) / "m.json", mutate(json.dumps(doc).encode(), ops))
        check("safetensors + JSON sidecar", lambda: load_safetensors(p), (p, side))


@SMALL
@given(ops=MUTATIONS)
def test_safetensors_bytes(model_seeds: ModelSeeds, ops: list) -> None:
    with tempfile.TemporaryDirectory(prefix="tirdfuzz") as d:
        p = write(Path(d) / "m.safetensors", mutate(model_seeds.safetensors, ops))
        check("safetensors + JSON sidecar", lambda: load_safetensors(p), (p,))


# -- the CLI, end to end -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def seq_seed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from tirdtrack.io.sequence_folder import write_sequence

    d = tiny_data(0)
    return write_sequence(
        tmp_path_factory.mktemp("fuzzcli") / "tiny",
        tiny_meta("tiny"),
        d["gt_xywh"],  # type: ignore[arg-type]
        d["tir"],  # type: ignore[arg-type]
        d["depth_m"],  # type: ignore[arg-type]
        per_frame=d["per_frame"],  # type: ignore[arg-type]
    )


_FILES = ["meta.json", "groundtruth.txt", "per_frame.npz", "tir/000000.png", "depth/000004.png"]


def _cli(argv: list[str]) -> None:
    """Run ``tirdtrack`` in-process: exit 0 returns, exit 2 raises ValueError(stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    if rc == 2:
        raise ValueError(err.getvalue().strip())
    if rc != 0:
        raise RuntimeError(f"exit {rc}: {err.getvalue()!r}")


@HALF
@given(ops=MUTATIONS, which=st.sampled_from(_FILES), command=st.sampled_from(["inspect", "track"]))
def test_cli_on_mutated_sequences(seq_seed: Path, ops: list, which: str, command: str) -> None:
    with tempfile.TemporaryDirectory(prefix="tirdfuzz") as d:
        root = Path(d)
        seq = Path(shutil.copytree(seq_seed, root / "data" / "tiny"))
        f = seq / which
        write(f, mutate(f.read_bytes(), ops))
        out = root / "out"
        before = {p for p in root.rglob("*")}
        if command == "inspect":
            argv = ["inspect", str(seq)]
        else:
            argv = ["track", "--tracker", "identity", "--dataset", str(seq), "--out", str(out)]
            argv.append("--no-progress")
        check(f"CLI {command}", lambda: _cli(argv), (seq,))
        new = {p for p in root.rglob("*")} - before
        assert all(p == out or out in p.parents for p in new), sorted(new)


class _Planted:
    """Unpickling this would create ``marker`` (what a malicious file would do, harmlessly)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (Path.touch, (self.marker,))


def test_planted_pickles_never_run(tmp_path: Path, model_seeds: ModelSeeds) -> None:
    import numpy as np

    from tirdtrack.io.npyfile import read_npz_checked
    from tirdtrack.io.pointcloud import read_npy

    marker = tmp_path / "pwned"
    raw = dict(model_seeds.raw, extra={"x": _Planted(marker)})
    torch.save(raw, tmp_path / "m.pt")
    check("checkpoint .pt", lambda: load_checkpoint(tmp_path / "m.pt"), (tmp_path / "m.pt",))
    np.save(tmp_path / "c.npy", np.array([_Planted(marker)], dtype=object), allow_pickle=True)
    check(".npy cloud", lambda: read_npy(tmp_path / "c.npy"), (tmp_path / "c.npy",))
    np.savez(tmp_path / "p.npz", a=np.array([_Planted(marker)], dtype=object))
    check("per_frame.npz", lambda: read_npz_checked(tmp_path / "p.npz"), (tmp_path / "p.npz",))
    assert not marker.exists()
