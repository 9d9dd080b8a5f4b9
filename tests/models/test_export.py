"""The mask-free inference path exports (torch.export, what the ONNX exporter uses) to a graph
without boolean ops, which break ONNX / TensorRT engines (stark.md §7, issues #24, #86)."""

from __future__ import annotations

import pytest
import torch

from tirdtrack.models import TrackerNet, build_model

from .models_tiny import inputs, tiny_config

BOOLEAN_OPS = ("masked_fill", "logical", "bitwise", "where", "eq.", "ne.", "lt.", "gt.")


class _Search(torch.nn.Module):
    """Positional wrapper: cached template tokens + search crops → boxes (what an export sees)."""

    def __init__(self, net: TrackerNet, z: dict[str, torch.Tensor]) -> None:
        super().__init__()
        self.net = net
        with torch.no_grad():
            self.cache = net.encode_template(z)

    def forward(self, tir: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        return self.net.forward_search(self.cache, {"tir": tir, "depth": depth})["boxes"]


@pytest.mark.slow
def test_export_without_boolean_ops() -> None:
    net = build_model(tiny_config("tird_fast")).eval()
    z, x = inputs(net, 32, batch=1), inputs(net, 64, batch=1)
    wrapper = _Search(net, z)
    program = torch.export.export(wrapper, (x["tir"], x["depth"]))
    ops = {str(n.target) for n in program.graph.nodes if n.op == "call_function"}
    assert not [op for op in ops if any(b in op for b in BOOLEAN_OPS)], sorted(ops)
    with torch.no_grad():
        torch.testing.assert_close(
            program.module()(x["tir"], x["depth"]), wrapper(x["tir"], x["depth"])
        )
