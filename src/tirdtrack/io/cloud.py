"""The :class:`PointCloud` type every LiDAR reader returns (point-cloud files, pcap captures, bags).

Its own module so the readers (``io/pointcloud.py``, ``io/pcap.py``) share it without importing
each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PointCloud"]


@dataclass(frozen=True)
class PointCloud:
    """One LiDAR sweep.

    ``xyz``: ``(N, 3)`` float32, metres, sensor frame. ``intensity``: ``(N,)`` float32 or None.
    ``ring``: ``(N,)`` int16 beam index or None. ``time_s``: ``(N,)`` float64 seconds relative to
    ``stamp_ns`` (per-point firing time) or None. ``stamp_ns``: the sweep's stamp, int ns or None.
    """

    xyz: np.ndarray
    intensity: np.ndarray | None = None
    ring: np.ndarray | None = None
    time_s: np.ndarray | None = None
    stamp_ns: int | None = None

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def point_times_ns(self) -> np.ndarray | None:
        """Absolute per-point firing times, ``(N,)`` int64 ns, or None without times or stamp."""
        if self.time_s is None or self.stamp_ns is None:
            return None
        return self.stamp_ns + np.rint(self.time_s * 1e9).astype(np.int64)

    def select(self, mask: np.ndarray) -> PointCloud:
        """The sub-cloud of the points where ``mask`` is true (bool ``(N,)`` or indices)."""
        return PointCloud(
            self.xyz[mask],
            None if self.intensity is None else self.intensity[mask],
            None if self.ring is None else self.ring[mask],
            None if self.time_s is None else self.time_s[mask],
            self.stamp_ns,
        )
