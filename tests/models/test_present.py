"""Missing modalities (issue 15): an absent crop is masked out of attention and the merge."""

from __future__ import annotations

import pytest
import torch

from tirdtrack.models import build_model

from .models_tiny import inputs, tiny_config


def _tird(merge: str = "sum") -> torch.nn.Module:
    cfg = tiny_config("tird_fast", f"model.head.merge={merge}", "model.optional_modalities=[depth]")
    torch.manual_seed(0)
    return build_model(cfg).eval()


@pytest.mark.parametrize("merge", ["sum", "gate", "concat"])
def test_absent_depth_output_ignores_depth_input(merge: str) -> None:
    net = _tird(merge)
    z, x = inputs(net, 32), inputs(net, 64)
    z2, x2 = dict(z), dict(x)
    g = torch.Generator().manual_seed(5)
    z2["depth"] = torch.rand(z["depth"].shape, generator=g) * 7.0
    x2["depth"] = torch.zeros_like(x["depth"])
    gone = {"depth": torch.tensor([False, False])}
    with torch.no_grad():
        a = net(z, x, template_present=gone, search_present=gone)
        b = net(z2, x2, template_present=gone, search_present=gone)
        both = net(z, x)
    torch.testing.assert_close(a["boxes"], b["boxes"], rtol=0, atol=1e-6)
    torch.testing.assert_close(a["center_logits"], b["center_logits"], rtol=0, atol=1e-6)
    # and depth does matter when it is present
    assert not torch.allclose(a["center_logits"], both["center_logits"])


def test_all_present_flags_equal_no_flags_and_per_sample_masking() -> None:
    net = _tird()
    z, x = inputs(net, 32), inputs(net, 64)
    here = {"depth": torch.tensor([True, True])}
    mixed = {"depth": torch.tensor([True, False])}
    with torch.no_grad():
        plain = net(z, x)
        flagged = net(z, x, template_present=here, search_present=here)
        part = net(z, x, template_present=mixed, search_present=mixed)
        alone = net(
            {m: t[1:] for m, t in z.items()},
            {m: t[1:] for m, t in x.items()},
            template_present={"depth": torch.tensor([False])},
            search_present={"depth": torch.tensor([False])},
        )
    assert torch.equal(plain["center_logits"], flagged["center_logits"])
    # sample 0 keeps its depth, sample 1 is computed as if alone without depth
    c = part["center_logits"]
    torch.testing.assert_close(c[0], plain["center_logits"][0], rtol=0, atol=1e-5)
    torch.testing.assert_close(c[1], alone["center_logits"][0], rtol=0, atol=1e-5)
    assert not torch.allclose(c[1], plain["center_logits"][1])


def test_first_modality_and_unknown_modality_refused() -> None:
    net = _tird()
    z, x = inputs(net, 32), inputs(net, 64)
    with pytest.raises(ValueError, match="first modality 'tir' can never be absent"):
        net(z, x, search_present={"tir": torch.tensor([False, True])})
    with pytest.raises(ValueError, match="'rgb' is not a modality"):
        net(z, x, search_present={"rgb": torch.tensor([False, True])})
    with pytest.raises(ValueError, match="optional_modalities"):
        tiny_config("tird_fast", "model.optional_modalities=[tir]")
