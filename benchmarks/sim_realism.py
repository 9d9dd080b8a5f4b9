"""Realism of the simulated VLP-16 against the reference facts and the real capture.

Prints Markdown tables:
1. LiDAR pixel fill and scanline spacing in the 256×192 thermal image (reference
   lidar-and-sensors.md §3.3: ~8 % if every ray returned, ~5.5 % ground + wall, 9–10 px between
   lines at the centre column);
2. points on a person standing at 3, 5, 10 m (§3.3: ~750 pts / 16 beams / 46×160 px at 3 m,
   290 / 10 / 27×96 at 5 m, 75 / 5 / 14×48 at 10 m);
3. one simulated full sweep against the real VLP-16 capture in ../shared/data/vlp16 (points per
   sweep, ring elevations, firing-time pattern), decoded with ``tirdtrack.io.pcap``.

Usage: ``.venv/bin/python benchmarks/sim_realism.py [--shared ../shared/data] [--figures docs/img]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tirdtrack.sim.lidar import FIRING_CYCLE_NS, LASER_STEP_NS
from tirdtrack.sim.people import Person, PersonSpec, Trajectory
from tirdtrack.sim.scenarios import SCENARIOS, RobotPath, ScenarioSpec, build_scenario
from tirdtrack.sim.scene import build_room, finalize
from tirdtrack.sim.simulator import Rig, Simulator


def fill_and_spacing() -> None:
    print("### LiDAR pixel fill and scanline spacing (256×192, HFOV 50°, 10 Hz)\n")
    print("| scenario | fill (mean of 10 frames) | rows hit at centre column | median gap px |")
    print("|---|---|---|---|")
    for name in SCENARIOS:
        sim = Simulator(build_scenario(name, 0, 2.0), Rig(), seed=0)
        fills, gaps, nrows = [], [], []
        for f in sim.frames(50):
            if f.index % 5:
                continue
            fills.append(float((f.depth_m > 0).mean()))
            col = (f.depth_m[:, 126:130] > 0).any(axis=1)
            rows = np.flatnonzero(col)
            # Merge adjacent rows of one (slightly curved) scanline.
            starts = rows[np.concatenate([[True], np.diff(rows) > 1])]
            nrows.append(len(starts))
            if len(starts) > 1:
                gaps.append(float(np.median(np.diff(starts))))
        print(
            f"| {name} | {100 * np.mean(fills):.1f} % | {np.mean(nrows):.1f} | "
            f"{np.median(gaps):.1f} |"
        )
    print("\nReference §3.3: 8.0 % if every ray returns, ~5.5 % ground + wall scene; 9–10 px.\n")


def _standing(range_m: float) -> ScenarioSpec:
    rng = np.random.default_rng(0)
    wp = np.array([[0.0, range_m, 0.0], [10.0, range_m, 0.0]])
    scene = build_room(
        "corridor", rng, 21.0, wp[:, 1:], length_m=range_m + 6.0, clutter=0.0, heat_sources=0.0
    )
    scene.people = [Person(PersonSpec(height_m=1.75), Trajectory(wp, initial_yaw=np.pi))]
    finalize(scene, rng)
    return ScenarioSpec("standing", scene, RobotPath.static(), ("standing",))


def person_points() -> None:
    print("### Points on a 1.75 m person facing the robot (one camera-field pass)\n")
    print("| range | LiDAR points on person | beams | GT box w×h px | ref. points / beams / box |")
    print("|---|---|---|---|---|")
    ref = {3.0: "~750 / 16 / 46×160", 5.0: "290 / 10 / 27×96", 10.0: "75 / 5 / 14×48"}
    for r in (3.0, 5.0, 10.0):
        sim = Simulator(_standing(r), Rig(), seed=0)
        pts = np.concatenate([sim.lidar_sector(0, j) for j in sim.fov_sectors])
        on = pts[pts["label"] == 0]
        f = sim.frame(0)
        w, h = f.box_xywh[2], f.box_xywh[3]
        print(
            f"| {r:.0f} m | {len(on)} | {len(np.unique(on['ring']))} | {w:.0f}×{h:.0f} | {ref[r]} |"
        )
    print(
        "\nThe reference models the person as a 0.25 m-radius cylinder (0.5 m wide); the "
        "articulated walker is narrower at the legs and head, hence fewer points.\n"
    )


def _sweep_stats(t_ns: np.ndarray, ring: np.ndarray, xyz: np.ndarray) -> dict[str, str]:
    el = np.rad2deg(np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1])))
    med = [np.median(el[ring == r]) for r in range(16) if np.any(ring == r)]
    order = np.argsort(t_ns, kind="stable")
    t, rg = t_ns[order], ring[order]
    same = []
    az = np.rad2deg(np.arctan2(-xyz[order, 1], xyz[order, 0]))
    daz = []
    for r in range(16):
        m = rg == r
        d = np.diff(t[m])
        same.append(d)
        a = np.diff(az[m])
        daz.append(a[(a > 0) & (a < 1.0)])
    same = np.concatenate(same)
    daz = np.concatenate(daz)
    # Offsets of each firing inside its 55.296 µs sequence: multiples of 2.304 µs.
    slots = np.mod(np.round(np.mod(t - t[0], FIRING_CYCLE_NS) / LASER_STEP_NS), 24)
    offs_us = np.unique(slots) * LASER_STEP_NS / 1000
    return {
        "points": f"{len(t_ns):,}",
        "ring medians (deg)": f"{med[0]:+.2f} … {med[-1]:+.2f} ({len(med)} rings)",
        "mode Δt same ring (µs)": f"{np.bincount(np.round(same / 1000).astype(int)).argmax()}",
        "firing slots in a 55.296 µs sequence (µs)": f"{offs_us.min():.3f} … {offs_us.max():.3f}, "
        f"{len(offs_us)} values",
        "median Δazimuth same ring (deg)": f"{np.median(daz):.3f}",
    }


def sweep_vs_real(shared: Path) -> None:
    from tirdtrack.io.pcap import read_vlp16_pcap

    sim = Simulator(build_scenario("walk", 0, 1.0), Rig(), seed=0)
    _, pts = next(iter(sim.sweeps(1)))
    xyz = np.stack([pts["x"], pts["y"], pts["z"]], -1)
    simulated = _sweep_stats(pts["t_ns"], pts["ring"].astype(int), xyz)
    pcap = shared / "vlp16" / "velodyne_vlp16.pcap"
    scans = read_vlp16_pcap(pcap, include_partial=False)
    real = scans[0]
    real_stats = _sweep_stats(real.point_times_ns(), real.ring.astype(int), real.xyz)
    print("### One full sweep: simulated (indoor classroom) vs real capture (outdoor, 2014)\n")
    print("| quantity | simulated | real VLP-16 (shared/data/vlp16) |")
    print("|---|---|---|")
    for k in simulated:
        print(f"| {k} | {simulated[k]} | {real_stats[k]} |")
    print(
        "\nThe real sweep has fewer points because outdoors the upper beams see sky (no "
        "return); indoors every beam hits a wall, floor or ceiling.\n"
    )


def figures(out: Path) -> None:
    """``sim_scenarios.png`` (AGC video + box per scenario) and ``sim_rgb.png`` (lighting)."""
    import cv2

    out.mkdir(parents=True, exist_ok=True)
    font = cv2.FONT_HERSHEY_SIMPLEX
    tiles = []
    for name in SCENARIOS:
        sim = Simulator(build_scenario(name, 3, 2.0), Rig(), seed=3)
        f = list(sim.frames(30))[-1]
        img = cv2.cvtColor(f.agc, cv2.COLOR_GRAY2BGR)
        if np.all(np.isfinite(f.box_xywh)):
            x, y, w, h = f.box_xywh.astype(int)
            cv2.rectangle(img, (x, y), (x + w - 1, y + h - 1), (0, 220, 0), 1)
        cv2.putText(img, name, (4, 12), font, 0.4, (0, 220, 255), 1)
        tiles.append(img)
    while len(tiles) % 4:
        tiles.append(np.zeros_like(tiles[0]))
    sheet = np.vstack([np.hstack(tiles[i : i + 4]) for i in range(0, len(tiles), 4)])
    cv2.imwrite(str(out / "sim_scenarios.png"), sheet)
    spec = build_scenario("walk", 3, 2.0)
    row = []
    for level in ("lit", "dim", "dark", "backlit"):
        f = Simulator(spec, Rig(), seed=3, rgb_lighting=level).frame(10)
        img = cv2.cvtColor(f.rgb, cv2.COLOR_RGB2BGR)
        cv2.putText(img, level, (4, 12), font, 0.4, (0, 220, 255), 1)
        row.append(img)
    t = cv2.cvtColor(f.agc, cv2.COLOR_GRAY2BGR)
    cv2.putText(t, "thermal", (4, 12), font, 0.4, (0, 220, 255), 1)
    cv2.imwrite(str(out / "sim_rgb.png"), np.hstack([*row, t]))


def probe(shared: Path, n_seq: int, sheet: Path | None) -> None:
    import time

    from tirdtrack.sim.realism import frame_stats, load_real, load_sim, run_probe

    t0 = time.perf_counter()
    real = load_real(shared)
    t1 = time.perf_counter()
    sim = load_sim(range(n_seq))
    t2 = time.perf_counter()
    res = run_probe(real, sim)
    # HIT-UAV's train split was never looked at while tuning the simulator (val was).
    unseen = load_real(shared, hituav_splits=("train",))
    res_unseen = run_probe(unseen, sim)
    res.update(
        {
            k + " [unseen: HIT-UAV train split]": v
            for k, v in res_unseen.items()
            if "hituav" in k or k == "pooled"
        }
    )
    # The real sources are all outdoor: the same probe on the outdoor simulated sequences only.
    from tirdtrack.sim.realism import subset
    from tirdtrack.sim.scene import OUTDOOR_KINDS

    outdoor = subset(sim, lambda g: g.rsplit(":", 1)[-1] in OUTDOOR_KINDS)
    if len(set(outdoor.groups)) >= 5:
        res_out = run_probe(real, outdoor)
        res.update(
            {
                k + f" [outdoor sim only, {len(outdoor.crops)} crops]": v
                for k, v in res_out.items()
                if not k.startswith("held")
            }
        )
    print(
        f"### Real vs simulated probe (person crops; {len(sim.crops)} simulated crops from "
        f"{n_seq} sequences; real: " + ", ".join(f"{r.source} {len(r.crops)}" for r in real) + ")\n"
    )
    print("| split | balanced accuracy (0.5 = indistinguishable) |")
    print("|---|---|")
    for k, v in res.items():
        print(f"| {k} | {v:.3f} |")
    print(
        f"\n(load real {t1 - t0:.0f} s, simulate {t2 - t1:.0f} s, probe "
        f"{time.perf_counter() - t2:.0f} s)\n"
    )
    print("### Image statistics (8-bit video at 256×192, median over frames)\n")
    sets = [*real, sim]
    stats = [frame_stats(c) for c in sets]
    print("| statistic | " + " | ".join(c.source for c in sets) + " |")
    print("|---|" + "---|" * len(sets))
    for key in stats[0]:
        print(f"| {key} | " + " | ".join(f"{s[key]:.3f}" for s in stats) + " |")
    print()
    if sheet is not None:
        contact_sheet(real, sim, sheet)


def contact_sheet(real: list, sim, out: Path, per_row: int = 4) -> None:
    """Rows of 256×192 frames: one row per real source, then simulated rows (labelled)."""
    import cv2

    font = cv2.FONT_HERSHEY_SIMPLEX
    rows = []
    for cs in [*real, sim, sim]:
        pick = np.linspace(0, len(cs.frames) - 1, per_row).astype(int)
        if cs is sim and rows and len(rows) > len(real):
            pick = np.linspace(len(cs.frames) // (2 * per_row), len(cs.frames) - 1, per_row)
            pick = pick.astype(int)
        tiles = []
        for i in pick:
            t = cv2.cvtColor(cs.frames[i], cv2.COLOR_GRAY2BGR)
            cv2.putText(t, cs.source, (4, 12), font, 0.4, (0, 220, 255), 1)
            tiles.append(t)
        rows.append(np.hstack(tiles))
    out.parent.mkdir(parents=True, exist_ok=True)
    img = cv2.resize(np.vstack(rows), None, fx=0.75, fy=0.75, interpolation=cv2.INTER_AREA)
    tmp = out.with_name(out.stem + ".partial.png")
    cv2.imwrite(str(tmp), img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    tmp.replace(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--shared", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "data"
    )
    ap.add_argument(
        "--figures", type=Path, metavar="DIR", help="also write sim_scenarios.png, sim_rgb.png"
    )
    ap.add_argument("--probe", action="store_true", help="real-vs-simulated probe and statistics")
    ap.add_argument("--sim-sequences", type=int, default=36, metavar="N")
    ap.add_argument("--contact-sheet", type=Path, metavar="PNG")
    ap.add_argument("--no-lidar", action="store_true", help="skip the LiDAR tables")
    args = ap.parse_args()
    if args.figures:
        figures(args.figures)
    if args.probe:
        probe(args.shared, args.sim_sequences, args.contact_sheet)
    if args.no_lidar:
        return
    fill_and_spacing()
    person_points()
    sweep_vs_real(args.shared)


if __name__ == "__main__":
    main()
