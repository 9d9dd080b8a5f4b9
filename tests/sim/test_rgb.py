"""Visible rendering under the four lighting levels."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.sim.scenarios import build_scenario
from tirdtrack.sim.simulator import Rig, Simulator


def test_lighting_levels_order_brightness_and_darkness_is_noise() -> None:
    spec = build_scenario("walk", 3, 1.0)
    out = {}
    for level in ("lit", "dim", "dark", "backlit"):
        f = Simulator(spec, Rig(width=128, height=96), seed=3, rgb_lighting=level).frame(5)
        assert f.rgb is not None and f.rgb.shape == (96, 128, 3) and f.rgb.dtype == np.uint8
        out[level] = f
    mean = {k: float(v.rgb.mean()) for k, v in out.items()}
    assert mean["lit"] > mean["dim"] > mean["dark"]
    # In the dark the image does not follow the scene: neighbouring pixels are uncorrelated.
    g = out["dark"].rgb.astype(np.float64).mean(axis=2)
    corr = np.corrcoef(g[:, :-1].ravel(), g[:, 1:].ravel())[0, 1]
    assert corr < 0.2
    lit = out["lit"].rgb.astype(np.float64).mean(axis=2)
    assert np.corrcoef(lit[:, :-1].ravel(), lit[:, 1:].ravel())[0, 1] > 0.8
    # Backlit: the far wall (the window) is near white, the room in front much darker.
    ids = out["backlit"].ids
    back = out["backlit"].rgb.mean(axis=2)
    assert back[ids == 1].mean() > 240 > 3 * back[ids >= 1000].mean()


def test_unknown_lighting_is_rejected() -> None:
    with pytest.raises(ValueError, match="lighting"):
        Simulator(
            build_scenario("walk", 3, 1.0), Rig(width=64, height=48), rgb_lighting="noon"
        ).frame(0)
