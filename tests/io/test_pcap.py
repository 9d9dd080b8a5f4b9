"""VLP-16 pcap decoding on the real capture (old firmware, mislabelled product byte)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io.pcap import iter_udp_payloads, read_vlp16_pcap


@pytest.fixture(scope="module")
def pcap(shared_data: Path) -> Path:
    return shared_data / "vlp16" / "velodyne_vlp16.pcap"


def test_packets_and_product_byte(pcap: Path) -> None:
    pk = list(iter_udp_payloads(pcap))
    data = [p for _, port, p in pk if port == 2368]
    assert len(data) == 84 and all(len(p) == 1206 for p in data)
    assert sum(1 for _, port, _ in pk if port == 8308) == 16
    # The caveat of shared/data/README.md: factory bytes 0x37 (strongest), 0x21 (HDL-32E ID).
    assert data[0][1204:1206] == b"\x37\x21"


def test_real_capture_decodes_despite_product_byte(pcap: Path) -> None:
    scans = read_vlp16_pcap(pcap)
    assert [len(s) for s in scans] == [18_154, 1_425]
    full = scans[0]
    assert full.ring is not None and full.time_s is not None and full.stamp_ns is not None
    assert set(np.unique(full.ring)) == set(range(16))
    rng = np.linalg.norm(full.xyz, axis=1)
    assert rng.min() == pytest.approx(2.4, abs=0.05) and rng.max() == pytest.approx(109.8, abs=0.1)
    el = np.degrees(np.arcsin(full.xyz[:, 2] / rng))
    med = np.array([np.median(el[full.ring == k]) for k in range(16)])
    np.testing.assert_allclose(med, np.arange(-15, 16, 2), atol=0.15)
    # Per-point firing times increase monotonically through the sweep (~0.1 s at 600 rpm).
    assert np.all(np.diff(full.time_s) >= 0)
    assert 0.095 < full.time_s[-1] - full.time_s[0] < 0.105
    t_ns = full.point_times_ns()
    assert t_ns is not None and np.all(np.diff(t_ns) >= 0)
    # Capture date 2014-11-10 (UTC).
    assert 1415577600e9 < full.stamp_ns < 1415664000e9


def test_without_workaround_the_decoder_refuses(pcap: Path) -> None:
    with pytest.raises(
        ValueError, match=r"velodyne_vlp16\.pcap: data packet \d+: Expected model ID"
    ):
        read_vlp16_pcap(pcap, force_product_id=False)


def test_truncated_and_foreign_files(pcap: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.pcap"
    cut.write_bytes(pcap.read_bytes()[:5000])
    with pytest.raises(ValueError, match=r"cut\.pcap: record \d+ truncated"):
        read_vlp16_pcap(cut)
    bad = tmp_path / "x.pcap"
    bad.write_bytes(b"\x0a\x0d\x0d\x0a" + bytes(40))
    with pytest.raises(ValueError, match="pcapng"):
        list(iter_udp_payloads(bad))
    empty = tmp_path / "empty.pcap"
    empty.write_bytes(struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, 1))
    with pytest.raises(ValueError, match="no 1206-byte"):
        read_vlp16_pcap(empty)


def _concat(clouds):
    t = np.concatenate([c.point_times_ns() for c in clouds])
    o = np.argsort(t, kind="stable")
    xyz = np.concatenate([c.xyz for c in clouds])[o]
    ring = np.concatenate([c.ring for c in clouds])[o]
    inten = np.concatenate([c.intensity for c in clouds])[o]
    return t[o], xyz, ring, inten


def test_direct_decoder_matches_velodyne_decoder(pcap: Path) -> None:
    direct = read_vlp16_pcap(pcap, decoder="direct")
    ref = read_vlp16_pcap(pcap, decoder="velodyne-decoder")
    assert sum(len(c) for c in direct) == sum(len(c) for c in ref) == 19_579
    ta, xa, ra, ia = _concat(direct)
    tb, xb, rb, ib = _concat(ref)
    assert np.abs(ta - tb).max() < 1_000  # ns
    err = np.linalg.norm(xa - xb, axis=1)
    # Same points; azimuth interpolation differs by < 0.015° (2.5 cm at 110 m).
    assert np.median(err) < 0.001 and err.max() < 0.03
    np.testing.assert_array_equal(ra, rb)
    np.testing.assert_array_equal(ia, ib)
    # The direct decoder cuts 360° from the first packet: its first sweep covers a full turn.
    az = np.degrees(np.arctan2(direct[0].xyz[:, 1], direct[0].xyz[:, 0]))
    assert np.histogram(az, bins=36, range=(-180, 180))[0].min() > 0
    assert np.all(np.diff(direct[0].time_s) >= -1e-12)


def test_direct_decoder_refuses_dual_return() -> None:
    from tirdtrack.io.pcap import decode_vlp16_payloads

    raw = np.zeros((1, 1206), np.uint8)
    raw[0, 1204] = 0x39
    with pytest.raises(ValueError, match="dual-return"):
        decode_vlp16_payloads(raw, np.zeros(1))
    raw[0, 1204] = 0x37
    with pytest.raises(ValueError, match="0xFFEE"):
        decode_vlp16_payloads(raw, np.zeros(1))
