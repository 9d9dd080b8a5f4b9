"""tirdtrack.sim: the TIR-D simulator (thermal camera + Velodyne VLP-16 on an indoor robot).

Modules, from the bottom up (``docs/simulator.md`` describes the models and outputs):

- ``raycast``: vectorised analytic ray casting (boxes, room shell, capsules, ellipsoids) with
  bounding-box culling on a ray grid;
- ``radiometry``: band radiance, the microbolometer model (raw counts) and the AGC video;
- ``people``: articulated walkers, trajectories, gait, turning, sitting;
- ``scene``: rooms, furniture, heat sources, materials;
- ``lidar``: the VLP-16 laser table, firing schedule and measurement model;
- ``scenarios``: the named scenarios and the train / val / test suites;
- ``simulator``: renders a scenario frame by frame (thermal, LiDAR, depth, ground truth);
- ``rgb``: optional visible rendering under a lighting level;
- ``writer``: sequence folders, suites and raw streams on disk.

Nothing is imported here, so ``import tirdtrack.sim`` stays free.
"""

#: Version of what the simulator renders. Bumped whenever the same scenario and seed give other
#: images (new scenes, people, camera model), so that cached suites of one version are never
#: mixed with another's (``tirdtrack.data.sources`` keeps them apart; ``meta.json`` records it).
#: 1: indoor rooms only; 2: outdoor scenes, elevated views, groups, per-sequence camera;
#: 3: as 2, but LiDAR returns beyond the dataset's 65 m (uint16 mm) are left out of the depth
#: image (version 2 wrote returns beyond 65.5 m wrapped around, as phantom near depths);
#: 4: as 3, plus glasses, carried objects (backpack, shoulder bag, bag in
#: hand, box), bending down (half of the stops that used to be sits) and the bolometer's lag
#: (moving people and a turning camera streak over a 7–14 ms time constant); the scenes are
#: otherwise version 3's;
#: 5: as 4, plus the ``handheld`` scenario (a camera, or camera + LiDAR rig, held in the hand:
#: sway, tremor, the carrier's gait); every other scenario renders as in version 4, but suites
#: hold the new scenario, so their sequences differ;
#: 6: as 5, plus the ``weather`` scenario (fog, rain or a fire's smoke: the thermal image seen
#: through the medium, the LiDAR's shrinking reach and its echoes of the droplets); the other
#: scenarios render as in version 5.
SIM_VERSION = 6
