"""Protocol overrides (`tirdtrack eval --set`): typed by the field default, bad values refused."""

from __future__ import annotations

import pytest

from tirdtrack.eval.protocol import DEFAULT_PROTOCOL, protocol_with_overrides


def test_overrides_are_typed_by_the_default() -> None:
    p = protocol_with_overrides(
        DEFAULT_PROTOCOL,
        ["precision_at_px=15", "lt_resolution=50", "sr_thresholds=0.5,0.6", "curve_absent=exclude"],
    )
    assert p.precision_at_px == 15.0 and isinstance(p.precision_at_px, float)
    assert p.lt_resolution == 50 and p.sr_thresholds == (0.5, 0.6)
    assert p.curve_absent == "exclude"


@pytest.mark.parametrize(
    "item", ["precision_at_px=fast", "precision_at_px=nan", "sr_thresholds=", "lt_resolution=2.5"]
)
def test_bad_override_values_are_refused(item: str) -> None:
    with pytest.raises(ValueError, match="protocol override"):
        protocol_with_overrides(DEFAULT_PROTOCOL, [item])
