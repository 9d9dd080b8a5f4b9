"""Live-loop fixtures: bags and MCAP files made from a simulated sequence's raw sensor streams."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from tirdtrack.io.pointcloud import PointCloud

#: bags store unsigned times; the simulator's first sweep starts before t = 0
OFFSET_NS = 1_000_000_000


@pytest.fixture(scope="session")
def sim_bag(sim_crossing: Path, tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """Factory: ``"ros1"`` → ``.bag``, ``"ros2"`` → ROS 2 bag folder (MCAP storage), ``"mcap"``
    → that bag's bare ``.mcap`` file; 25 Hz thermal + 10 Hz VLP-16 sweeps of ``sim_crossing``."""
    from tirdtrack.convert.build import folder_source
    from tirdtrack.io.bags import write_bag

    made: dict[str, Path] = {}
    root = tmp_path_factory.mktemp("bags")

    def make(kind: str) -> Path:
        if kind in made:
            return made[kind]
        src = folder_source(sim_crossing / "raw")
        clouds = [
            PointCloud(c.xyz, c.intensity, c.ring, c.time_s, c.stamp_ns + OFFSET_NS)
            for c in src.clouds()
        ]
        images = [
            (int(t) + OFFSET_NS, img)
            for t, img in zip(src.frame_times_ns, src.frames(), strict=True)
        ]
        if kind == "ros1":
            out = write_bag(root / "sim.bag", clouds, images, ros_version=1)
        elif kind == "ros2":
            out = write_bag(root / "sim_ros2", clouds, images, ros_version=2, storage="mcap")
        elif kind == "mcap":
            bag = make("ros2")
            out = root / "bare" / "sim.mcap"
            out.parent.mkdir()
            shutil.copy(next(bag.glob("*.mcap")), out)
        else:
            raise ValueError(kind)
        made[kind] = out
        return out

    return make
