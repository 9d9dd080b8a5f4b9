"""Training-speed switches (docs/training.md, "Training speed"): what each claims about numerics.

``optimizer_impl`` ``auto``/``foreach`` is bit-identical to torch's per-tensor loop; ``fused`` and
``channels_last`` compute the same model in another order (close, not equal).
"""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import torch
from torch.utils.data import default_collate

from tirdtrack.config import load_config
from tirdtrack.models import build_model
from tirdtrack.train import Trainer
from tirdtrack.train.runtime import to_channels_last

from .conftest import synthetic_pairs

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "train"


def _batch(cfg, model, n: int = 4, seed: int = 1):  # type: ignore[no-untyped-def]
    ds = synthetic_pairs(cfg, model, n, seed)
    return ds, default_collate([ds[i] for i in range(n)])


def _trained(tiny, overrides: list[str], steps: int = 3) -> dict[str, torch.Tensor]:  # type: ignore[no-untyped-def]
    """Weights after ``steps`` steps of the tiny TIR-D on two fixed batches."""
    cfg = load_config(
        CONFIGS / "tird_fast.yaml",
        [*tiny, "train.batch_size=4", "train.samples_per_epoch=16", *overrides],
    )
    torch.manual_seed(0)
    model = build_model(cfg.model)
    ds, batch = _batch(cfg, model)
    _, batch2 = _batch(cfg, model, seed=2)
    trainer = Trainer(cfg, model, ds, None, Path("unused"), torch.device("cpu"))
    model.train()
    for i in range(steps):
        trainer.step(batch if i % 2 == 0 else batch2)
    return {k: v.detach().clone() for k, v in model.state_dict().items()}


@pytest.mark.parametrize("impl", ["auto", "foreach"])
def test_foreach_adamw_is_bit_identical_to_the_loop(impl: str, tiny) -> None:  # type: ignore[no-untyped-def]
    ref = _trained(tiny, ["train.optimizer_impl=loop"])
    got = _trained(tiny, [f"train.optimizer_impl={impl}"])
    assert ref.keys() == got.keys()
    for k in ref:
        assert torch.equal(ref[k], got[k]), k
    # and the steps did change the weights (the comparison is not of two untouched models)
    torch.manual_seed(0)
    cfg = load_config(CONFIGS / "tird_fast.yaml", list(tiny))
    fresh = build_model(cfg.model).state_dict()
    assert any(not torch.equal(fresh[k], ref[k]) for k in ref if ref[k].is_floating_point())


def test_fused_adamw_is_close_to_the_loop(tiny) -> None:  # type: ignore[no-untyped-def]
    ref = _trained(tiny, ["train.optimizer_impl=loop"], steps=1)
    got = _trained(tiny, ["train.optimizer_impl=fused"], steps=1)
    for k in ref:
        if ref[k].is_floating_point():
            # one step moves a weight by at most lr (1e-3); the fused kernel rounds elsewhere
            assert torch.allclose(ref[k], got[k], rtol=0, atol=1e-6), k


def test_to_channels_last_changes_layout_not_values() -> None:
    x = torch.arange(2 * 3 * 4 * 5, dtype=torch.float32).reshape(2, 3, 4, 5)
    batch = {"search": {"tir": x}, "search_mask": torch.zeros(2, 4, 5, dtype=torch.bool)}
    out = to_channels_last(batch)
    got = out["search"]["tir"]
    assert got.is_contiguous(memory_format=torch.channels_last) and not x.is_contiguous(
        memory_format=torch.channels_last
    )
    assert torch.equal(got, x)
    # NHWC: the channel index moves fastest, so element (0, 1, 0, 0) sits right after (0, 0, 0, 0)
    assert got.stride() == (60, 1, 15, 3)
    assert out["search_mask"] is batch["search_mask"]  # 3-D masks as they were


def test_channels_last_computes_the_same_model(tiny) -> None:  # type: ignore[no-untyped-def]
    cfg = load_config(CONFIGS / "tird_fast.yaml", [*tiny, "train.batch_size=4"])
    torch.manual_seed(0)
    model = build_model(cfg.model)
    ds, batch = _batch(cfg, model)
    nhwc = copy.deepcopy(model)
    trainer = Trainer(
        load_config(CONFIGS / "tird_fast.yaml", [*tiny, "train.channels_last=true"]),
        nhwc,
        ds,
        None,
        Path("unused"),
        torch.device("cpu"),
    )
    conv = nhwc.streams["tir"].adapter.conv1.weight
    assert conv.is_contiguous(memory_format=torch.channels_last)
    args = ("template", "search", "template_mask", "search_mask")
    model.eval()
    nhwc.eval()
    with torch.no_grad():
        ref = model(*(batch[a] for a in args))
        got = trainer.forward(to_channels_last(batch), nhwc)
    for k in ref:
        assert torch.allclose(ref[k], got[k], rtol=1e-4, atol=1e-5), k
    # training mode: same loss, same gradients (up to rounding) for every parameter whose
    # gradient is not itself rounding noise (a bias before a BatchNorm has gradient 0)
    model.train()
    nhwc.train()
    grads = []
    for net, b in ((model, batch), (nhwc, to_channels_last(batch))):
        net.zero_grad()
        loss, _ = trainer.objective(trainer.forward(b, net), b)
        loss.backward()
        grads.append({n: p.grad.clone() for n, p in net.named_parameters()})
    # (BatchNorm on 4 samples magnifies rounding: compared as norms, 1 % of the gradient's)
    compared = 0
    for n, g in grads[0].items():
        size = float(g.norm())
        if float(g.abs().max()) > 1e-4:
            assert float((g - grads[1][n]).norm()) <= 1e-2 * size, n
            compared += 1
    assert compared > 50


def test_a_channels_last_run_writes_an_ordinary_checkpoint(
    tmp_path: Path, tiny, sim_generator
) -> None:  # type: ignore[no-untyped-def]
    from tirdtrack.models.checkpoint import read_checkpoint
    from tirdtrack.train import train

    cfg = load_config(
        CONFIGS / "tird_fast.yaml", [*tiny, "train.channels_last=true", "train.val_ao=false"]
    )
    base = tmp_path / "work"
    base.mkdir()
    res = train(cfg, out=base / "runs", base_dir=base, sim_generator=sim_generator)
    assert res.final_checkpoint is not None and res.model is not None
    # the checkpoint loads into a freshly built (NCHW) model, which computes what the trained
    # channels-last model computes
    fresh = build_model(cfg.model)
    fresh.load_state_dict(read_checkpoint(res.final_checkpoint)["model_state"])
    _, batch = _batch(cfg, fresh)
    args = ("template", "search", "template_mask", "search_mask")
    fresh.eval()
    res.model.eval()
    with torch.no_grad():
        ref = fresh(*(batch[a] for a in args))
        got = res.model(*(to_channels_last(batch)[a] for a in args))
    for k in ref:
        assert torch.allclose(ref[k], got[k], rtol=1e-4, atol=1e-5), k
