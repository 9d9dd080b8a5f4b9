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

:func:`decode_vlp16_payloads` is a direct NumPy decoder of the same packets (manual §9: 12 blocks
of flag, azimuth in 0.01°, 32 × (distance × 2 mm, reflectivity); tail µs timestamp), used when
velodyne-decoder is not installed and as a cross-check: on the real capture it gives the same
points to 0.4 mm median (tests/io/test_pcap.py).
"""

from __future__ import annotations

import itertools
import logging
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from tirdtrack.core.lidar import VLP16
from tirdtrack.io.cloud import PointCloud

__all__ = ["VLP16_PRODUCT_ID", "decode_vlp16_payloads", "iter_udp_payloads", "read_vlp16_pcap"]

log = logging.getLogger(__name__)

VLP16_PRODUCT_ID = 0x22
_DATA_PAYLOAD = 1206
_DATA_PORT = 2368
#: VLP-16 laser ID → elevation (deg) and vertical offset (m), firing timing (s): the one spec,
#: ``core.lidar.VLP16`` (manual Table 9-1, §9.5; reference §1.1).
_VLP16_ELEV_DEG = np.asarray(VLP16.elevations_deg, dtype=float)
_VLP16_ZOFF_M = 1e-3 * np.asarray(VLP16.z_offsets_mm)
_FIRING_S = VLP16.firing_cycle_s  # one firing sequence of 16 lasers
_LASER_S = VLP16.laser_step_s
_DISTANCE_LSB_M = VLP16.distance_lsb_m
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
    decoder: str = "auto",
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
        decoder: ``"velodyne-decoder"``, ``"direct"`` (:func:`decode_vlp16_payloads`; device time
            only, sweeps cut every 360° from the first packet) or ``"auto"`` (the former when it is
            installed).

    Returns:
        Sweeps in capture order; ``stamp_ns`` from ``time_source``, per-point ``time_s`` relative to
        it, ``ring``, ``intensity``.
    """
    if time_source not in ("device", "host"):
        raise ValueError(f"time_source must be 'device' or 'host', got {time_source!r}")
    if decoder not in ("auto", "direct", "velodyne-decoder"):
        raise ValueError(f"decoder must be auto, direct or velodyne-decoder, got {decoder!r}")
    path = Path(path)
    if decoder == "auto":
        try:
            import velodyne_decoder  # noqa: F401
        except ImportError:
            decoder = "direct"
    if decoder == "direct":
        if time_source != "device":
            raise ValueError("the direct decoder stamps sweeps with the device clock only")
        data = [(t, p) for t, dport, p in iter_udp_payloads(path) if dport == port]
        data = [(t, p) for t, p in data if len(p) == _DATA_PAYLOAD]
        if not data:
            raise ValueError(
                f"{path}: no {_DATA_PAYLOAD}-byte Velodyne data packets on port {port}"
            )
        raw = np.frombuffer(b"".join(p for _, p in data), np.uint8).reshape(-1, _DATA_PAYLOAD)
        try:
            return decode_vlp16_payloads(
                raw, np.array([t for t, _ in data]), include_partial=include_partial
            )
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc
    import velodyne_decoder as vd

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


def decode_vlp16_payloads(
    payloads: np.ndarray,
    host_times_s: np.ndarray,
    *,
    cut_angle_deg: float | None = None,
    include_partial: bool = True,
) -> list[PointCloud]:
    """Decode VLP-16 single-return data payloads directly; one cloud per rotation.

    Args:
        payloads: ``(K, 1206)`` uint8 UDP payloads in capture order.
        host_times_s: ``(K,)`` capture times (s); the sensor's µs-past-the-hour stamps are placed
            in the hour that brings them nearest to the capture time (as velodyne-decoder does).
        cut_angle_deg: azimuth where one sweep ends and the next begins; None: the first packet's
            azimuth, i.e. every full 360° from the start (velodyne-decoder's default).
        include_partial: keep the incomplete last rotation.

    Returns:
        Sweeps of one rotation each, in the ROS/velodyne-decoder frame (x
        forward, y left, z up), ``stamp_ns`` = time of the sweep's last packet, per-point
        ``time_s`` relative to it; zero-distance (no-return) firings are dropped.
    """
    raw = np.asarray(payloads, dtype=np.uint8)
    if raw.ndim != 2 or raw.shape[1] != _DATA_PAYLOAD:
        raise ValueError(f"VLP-16 payloads must be (K, {_DATA_PAYLOAD}) bytes, got {raw.shape}")
    if raw.shape[0] == 0:
        return []
    if np.any(raw[:, 1204] == 0x39):
        raise ValueError("dual-return VLP-16 packets (mode byte 0x39) are not supported")
    blocks = raw[:, :1200].reshape(-1, 12, 100)
    if not np.all((blocks[:, :, 0] == 0xFF) & (blocks[:, :, 1] == 0xEE)):
        raise ValueError("VLP-16 payload without the 0xFFEE block flag (dual return or not VLP-16)")
    az = (blocks[:, :, 2].astype(np.float64) + 256.0 * blocks[:, :, 3]) / 100.0
    ch = blocks[:, :, 4:].reshape(-1, 12, 32, 3)
    dist = (ch[..., 0].astype(np.float64) + 256.0 * ch[..., 1]) * _DISTANCE_LSB_M
    refl = ch[..., 2].astype(np.float32)
    t_pkt = raw[:, 1200:1204].copy().view("<u4")[:, 0].astype(np.float64) * 1e-6
    host = np.asarray(host_times_s, dtype=np.float64)
    t_dev = np.floor(host / 3600.0) * 3600.0 + t_pkt
    # The hour that puts the sensor time nearest to the capture time (the clocks need not agree
    # to the minute; velodyne-decoder resolves the hour the same way).
    t_dev -= 3600.0 * np.round((t_dev - host) / 3600.0)
    # Firing k of a block: sequence k // 16, laser k % 16; the block's azimuth is that of its first
    # sequence, later firings are interpolated towards the next block (manual §9.5).
    k = np.arange(32)
    laser = k % 16
    t_off = (k // 16) * _FIRING_S + laser * _LASER_S
    daz = np.diff(az, axis=1) % 360.0
    daz = np.concatenate([daz, daz[:, -1:]], axis=1)
    azp = (az[:, :, None] + daz[:, :, None] * (t_off / (2 * _FIRING_S))) % 360.0
    t_pt = t_dev[:, None, None] + np.arange(12)[None, :, None] * 2 * _FIRING_S + t_off
    om = np.deg2rad(_VLP16_ELEV_DEG[laser])
    a = np.deg2rad(azp)
    xy = dist * np.cos(om)
    # Velodyne azimuth runs clockwise seen from above, 0 = forward: x = cos, y = −sin (ROS frame).
    xyz = np.stack([xy * np.cos(a), -xy * np.sin(a), dist * np.sin(om) + _VLP16_ZOFF_M[laser]], -1)
    ring = np.broadcast_to(np.asarray(VLP16.ring_of_laser)[laser], dist.shape)
    # Split rotations: unwrap the block azimuths and cut each time a further 360° past the cut
    # angle is reached.
    flat_az = az.reshape(-1)
    unwrapped = flat_az[0] + np.concatenate([[0.0], np.cumsum(np.diff(flat_az) % 360.0)])
    cut = flat_az[0] if cut_angle_deg is None else float(cut_angle_deg)
    turn = np.floor((unwrapped - cut) / 360.0 + (1e-9 if cut_angle_deg is None else 0.0))
    change = np.flatnonzero(np.diff(turn) != 0) + 1
    bounds = [0, *change.tolist(), flat_az.size]
    out = []
    pkt_of_block = np.repeat(np.arange(raw.shape[0]), 12)
    for j, (b0, b1) in enumerate(itertools.pairwise(bounds)):
        if j == len(bounds) - 2 and not include_partial and b1 - b0 < flat_az.size:
            break
        sl = slice(b0, b1)
        d = dist.reshape(-1, 32)[sl]
        m = d > 0
        stamp = float(t_dev[pkt_of_block[b1 - 1]])
        out.append(
            PointCloud(
                xyz.reshape(-1, 32, 3)[sl][m].astype(np.float32),
                refl.reshape(-1, 32)[sl][m],
                ring.reshape(-1, 32)[sl][m].astype(np.int16),
                t_pt.reshape(-1, 32)[sl][m] - stamp,
                round(stamp * 1e9),
            )
        )
    return [c for c in out if len(c)]
