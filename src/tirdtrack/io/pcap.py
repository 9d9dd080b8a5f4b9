"""Velodyne VLP-16 captures (``.pcap``) → :class:`~tirdtrack.io.pointcloud.PointCloud` sweeps.

The pcap container is parsed here (classic pcap, either byte order, µs or ns stamps; Ethernet,
802.1Q VLAN, Linux cooked or raw-IP link layers) and the 1206-byte UDP data payloads are decoded
by ``velodyne-decoder``. That library (3.x) checks the factory product byte (payload byte 1205)
and rejects packets whose byte does not match the configured model. Old VLP-16 firmware writes
``0x21`` (the HDL-32E's ID) there — the real capture in ``shared/data/vlp16`` does — so for a
user-declared model the byte is overwritten in a copy of each payload before decoding; the packet
layout is identical and the model only selects the laser table (reference §1.1, §5).

Per point: ``time_s`` is the firing time relative to the sweep stamp (velodyne-decoder's ``time``:
packet time + 55.296 µs per firing sequence + 2.304 µs per laser), ``ring`` 0 = −15° … 15 = +15°.
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from tirdtrack.io.pointcloud import PointCloud

__all__ = ["VLP16_PRODUCT_ID", "iter_udp_payloads", "read_vlp16_pcap"]

log = logging.getLogger(__name__)

VLP16_PRODUCT_ID = 0x22
_DATA_PAYLOAD = 1206
_DATA_PORT = 2368
_MAGICS = {
    b"\xd4\xc3\xb2\xa1": ("<", 1e-6),
    b"\xa1\xb2\xc3\xd4": (">", 1e-6),
    b"\x4d\x3c\xb2\xa1": ("<", 1e-9),
    b"\xa1\xb2\x3c\x4d": (">", 1e-9),
}


def _udp_payload(frame: bytes, linktype: int) -> tuple[int, bytes] | None:
    """``(dst_port, payload)`` of an IPv4/UDP frame, or None for anything else."""
    if linktype == 1:  # Ethernet
        off, eth = 14, struct.unpack_from(">H", frame, 12)[0] if len(frame) >= 14 else 0
        while eth == 0x8100 and len(frame) >= off + 4:  # 802.1Q VLAN tag(s)
            eth = struct.unpack_from(">H", frame, off + 2)[0]
            off += 4
        if eth != 0x0800:
            return None
    elif linktype == 113:  # Linux cooked capture (SLL)
        if len(frame) < 16 or struct.unpack_from(">H", frame, 14)[0] != 0x0800:
            return None
        off = 16
    elif linktype in (101, 228):  # raw IPv4
        off = 0
    else:
        return None
    if len(frame) < off + 20 or frame[off] >> 4 != 4 or frame[off + 9] != 17:
        return None
    ihl = (frame[off] & 0x0F) * 4
    u = off + ihl
    if len(frame) < u + 8:
        return None
    dst, length = struct.unpack_from(">HH", frame, u + 2)
    return dst, frame[u + 8 : u + length]


def iter_udp_payloads(path: str | Path) -> Iterator[tuple[float, int, bytes]]:
    """Yield ``(capture_time_s, dst_port, payload)`` for each UDP packet of a classic pcap file.

    Raises:
        ValueError: not a pcap file, an unsupported link type, or a truncated record (the message
            names the file and the record).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"pcap not found: {path}")
    raw = path.read_bytes()
    if len(raw) < 24 or raw[:4] not in _MAGICS:
        hint = (
            " (pcapng is not supported: convert with 'editcap -F pcap')"
            if raw[:4] == (b"\x0a\x0d\x0d\x0a")
            else ""
        )
        raise ValueError(f"{path}: not a classic pcap file{hint}")
    end, tick = _MAGICS[raw[:4]]
    linktype = struct.unpack_from(end + "I", raw, 20)[0]
    if linktype not in (1, 101, 113, 228):
        raise ValueError(f"{path}: unsupported pcap link type {linktype}")
    off, k = 24, 0
    while off < len(raw):
        if off + 16 > len(raw):
            raise ValueError(f"{path}: record {k} header truncated at byte {off}")
        sec, frac, incl, _ = struct.unpack_from(end + "IIII", raw, off)
        off += 16
        if off + incl > len(raw):
            raise ValueError(
                f"{path}: record {k} truncated ({incl} bytes declared, {len(raw) - off} left)"
            )
        got = _udp_payload(raw[off : off + incl], linktype)
        off += incl
        if got is not None:
            yield sec + frac * tick, got[0], got[1]
        k += 1


def read_vlp16_pcap(
    path: str | Path,
    *,
    port: int = _DATA_PORT,
    force_product_id: bool = True,
    time_source: str = "device",
    include_partial: bool = True,
) -> list[PointCloud]:
    """Decode every sweep of a VLP-16 capture.

    Args:
        path: classic pcap file.
        port: UDP destination port of data packets.
        force_product_id: overwrite the product byte with VLP-16's ``0x22`` (old firmware, module
            docstring); with False such packets are rejected by velodyne-decoder.
        time_source: ``"device"`` (sensor clock, µs since the top of the hour, placed in the
            capture's hour by velodyne-decoder) or ``"host"`` (capture time).
        include_partial: keep the incomplete last sweep.

    Returns:
        Sweeps in capture order; ``stamp_ns`` from ``time_source``, per-point ``time_s`` relative to
        it, ``ring``, ``intensity``.
    """
    import velodyne_decoder as vd

    if time_source not in ("device", "host"):
        raise ValueError(f"time_source must be 'device' or 'host', got {time_source!r}")
    path = Path(path)
    dec = vd.StreamDecoder(vd.Config(model=vd.Model.VLP16))
    results = []
    n_data = n_patched = 0
    for t, dport, payload in iter_udp_payloads(path):
        if dport != port or len(payload) != _DATA_PAYLOAD:
            continue
        n_data += 1
        if force_product_id and payload[1205] != VLP16_PRODUCT_ID:
            buf = bytearray(payload)
            buf[1205] = VLP16_PRODUCT_ID
            payload = bytes(buf)
            n_patched += 1
        try:
            res = dec.decode(t, payload, True)
        except RuntimeError as exc:
            raise ValueError(f"{path}: data packet {n_data - 1}: {exc}") from exc
        if res is not None:
            results.append(res)
    if include_partial:
        last = dec.finish(True)
        if last is not None:
            results.append(last)
    if n_data == 0:
        raise ValueError(
            f"{path}: no {_DATA_PAYLOAD}-byte Velodyne data packets on UDP port {port}"
        )
    if n_patched:
        log.info(
            "%s: product byte set to VLP-16 (0x22) in %d of %d packets", path, n_patched, n_data
        )
    clouds = []
    for stamp, pts in results:
        s = stamp.device if time_source == "device" else stamp.host
        xyz = np.stack([pts["x"], pts["y"], pts["z"]], axis=1).astype(np.float32)
        clouds.append(
            PointCloud(
                xyz,
                pts["intensity"].astype(np.float32),
                pts["ring"].astype(np.int16),
                pts["time"].astype(np.float64),
                round(s * 1e9),
            )
        )
    return clouds
