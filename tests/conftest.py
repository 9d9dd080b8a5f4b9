"""Shared fixtures: the real recordings in ``../shared/data`` and tiny scratch folders."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` beside the repository (read-only); skip if this checkout lacks it."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real fixtures not found at {SHARED_DATA}")
    return SHARED_DATA


@pytest.fixture(scope="session")
def sim_crossing(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated 30-frame ``crossing`` sequence (25 fps, with its raw sensor streams)."""
    from tirdtrack.sim.writer import simulate_sequence

    out = tmp_path_factory.mktemp("sim") / "crossing"
    return simulate_sequence(out, "crossing", 5, 30, raw=True, name="crossing")


@pytest.fixture(scope="session")
def shipped_onnx(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped TIR-D model exported to ONNX once per test session (``OUT.onnx``)."""
    import torch

    from tirdtrack.demo import shipped_model
    from tirdtrack.models import load_safetensors
    from tirdtrack.models.checkpoint import safetensors_track_config
    from tirdtrack.models.onnx_export import export_onnx

    src = shipped_model("tird_fast")
    if src is None:
        pytest.skip("the shipped tird_fast model is not in this checkout")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        net, cfg = load_safetensors(src)
        out = tmp_path_factory.mktemp("onnx") / "tird_fast.onnx"
        return export_onnx(out, net, cfg, safetensors_track_config(src)).search
    finally:
        torch.set_num_threads(threads)
