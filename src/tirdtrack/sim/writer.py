"""Write simulated sequences and suites in the project format, plus the raw sensor streams.

Sequence folder (through :func:`tirdtrack.io.sequence_folder.write_sequence`): ``tir/`` raw
16-bit counts (centikelvin, ``meta.json`` declares counts → °C), ``depth/`` the projected sparse
LiDAR depth, optional ``rgb/``, ``groundtruth.txt``, ``per_frame.npz`` (``visible_fraction``
``(N,)`` float32, ``target_xyz_cam`` ``(N, 3)`` float32 metres, ``visible_px`` ``(N,)`` int32 and,
with bystanders, ``others_xywh`` ``(N, K, 4)`` float32: the other people's tight boxes, NaN out of
view, for distractor-aware training pairs) and ``meta.json``. The simulator adds
``depth_true/NNNNNN.png`` (dense true camera-z depth, uint16 mm, 0 = nothing), declared in
``meta.extra["depth_true"]``.

``raw/`` (with ``raw=True``) is a robot-log folder that ``tirdtrack convert`` reads
(:func:`tirdtrack.convert.build.folder_source`; file stems are integer nanosecond timestamps):
``thermal/<t_ns>.png`` uint16 counts and ``thermal_agc/<t_ns>.png`` uint8 AGC video, with
``thermal/times.csv`` (``index,t_ns``); ``lidar/<stamp_ns>.npy``, one full sweep each
(structured :data:`~tirdtrack.sim.lidar.RAW_POINT_DTYPE`: x, y, z, intensity, ring, time — s
after the stamp —, t_ns, label), with ``lidar/sweeps.csv``; and ``calibration.yaml`` in the
format of :mod:`tirdtrack.io.calibration`, and ``odometry.txt`` (true LiDAR poses for
``tirdtrack convert --odometry``). Converting ``raw/`` reproduces ``depth/``.

Nothing written depends on the wall clock, so the same call twice gives identical bytes.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np

from tirdtrack import __version__
from tirdtrack.core.depth import DEPTH_SCALE_M, depth_to_raw
from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.io.calibration import Calibration, save_calibration
from tirdtrack.io.images import write_image
from tirdtrack.io.sequence_folder import SequenceWriter, frame_name
from tirdtrack.sim import SIM_VERSION

from .lidar import POINT_DTYPE, RAW_POINT_DTYPE
from .parallel import map_frames
from .people import N_PARTS
from .radiometry import AgcState, tir_encoding
from .scenarios import build_scenario, suite_plan
from .simulator import PERSON_ID0, Rig, SimFrame, Simulator

__all__ = ["DEPTH_TRUE_DIR", "simulate_sequence", "simulate_suite"]

log = logging.getLogger(__name__)

DEPTH_TRUE_DIR = "depth_true"
RGB_LIGHTING = ("lit", "dim", "dark", "backlit")
TIR_KINDS = ("raw", "agc")


#: fewest visible pixels for another person's box in ``others_xywh`` (a hand past an occluder
#: is not a person a tracker could take for the target)
OTHER_MIN_PX = 4


def others_boxes(ids: np.ndarray, n_others: int) -> np.ndarray:
    """``(n_others, 4)`` float32 tight xywh boxes of bystanders ``1..n_others`` in an id buffer
    (people are ``PERSON_ID0 + 100·k + part``), NaN where fewer than :data:`OTHER_MIN_PX` of
    their pixels are visible."""
    out = np.full((n_others, 4), np.nan, np.float32)
    person = (ids - PERSON_ID0) // 100  # k for people's pixels (their bodies: not what they carry)
    person = np.where((ids >= PERSON_ID0) & ((ids - PERSON_ID0) % 100 < N_PARTS), person, -1)
    for k in range(1, n_others + 1):
        mask = person == k
        if np.count_nonzero(mask) < OTHER_MIN_PX:
            continue
        rows = np.flatnonzero(mask.any(axis=1))
        cols = np.flatnonzero(mask.any(axis=0))
        out[k - 1] = (cols[0], rows[0], cols[-1] + 1 - cols[0], rows[-1] + 1 - rows[0])
    return out


def simulate_sequence(
    out_dir: str | Path,
    scenario: str,
    seed: int,
    n_frames: int,
    *,
    rig: Rig | None = None,
    rgb: str | None = None,
    raw: bool = False,
    name: str | None = None,
    extra_tags: tuple[str, ...] = (),
    tir: str = "raw",
    workers: int = 1,
) -> Path:
    """Simulate one sequence of ``scenario`` and write it to ``out_dir``.

    Args:
        out_dir: sequence folder to create (must not hold a sequence yet).
        scenario: a name from :data:`tirdtrack.sim.scenarios.SCENARIOS`.
        seed: scene, people, paths and noise all derive from it.
        n_frames: number of thermal frames (25 fps by default).
        rig: sensor rig (default :class:`Rig`).
        rgb: also render visible images under this lighting (lit, dim, dark, backlit).
        raw: also write the raw streams under ``raw/``.
        name: sequence name (default: the folder name).
        extra_tags: tags added to the scenario's (a suite adds its own name).
        tir: ``raw`` (default: 16-bit radiometric counts, centikelvin) or ``agc`` (the camera's
            8-bit AGC video in ``tir/``, as real cores and the public thermal benchmarks give).
        workers: processes rendering the frames (:func:`~.parallel.map_frames`); the files are
            byte-identical for any number.

    Returns:
        The sequence folder.
    """
    if n_frames < 1:
        raise ValueError(f"simulate: --frames must be >= 1, got {n_frames}")
    if rgb is not None and rgb not in RGB_LIGHTING:
        raise ValueError(f"simulate: lighting {rgb!r}; expected one of {', '.join(RGB_LIGHTING)}")
    if tir not in TIR_KINDS:
        raise ValueError(f"simulate: --tir {tir!r}; expected one of {', '.join(TIR_KINDS)}")
    out = Path(out_dir)
    if (out / "meta.json").exists():
        raise ValueError(f"{out}: already holds a sequence (meta.json exists); not overwriting")
    rig = rig or Rig()
    spec = build_scenario(scenario, seed, n_frames / rig.fps)
    agc8 = tir == "agc"
    # The AGC adapts from frame to frame, so it runs here, in frame order, and not in the
    # simulator (whose frames may be rendered by several workers, each a chunk of the sequence).
    sim = Simulator(spec, rig, seed, rgb, agc=False)
    requested = rig.to_dict()  # the rig asked for: what a resumed suite compares against
    rig = sim.rig  # with the scenario's camera applied: what meta.json records
    agc = AgcState(**rig.agc) if raw or agc8 else None
    gt = np.full((n_frames, 4), np.nan)
    vis_frac = np.zeros(n_frames, np.float32)
    vis_px = np.zeros(n_frames, np.int32)
    xyz = np.full((n_frames, 3), np.nan, np.float32)
    n_others = max(len(spec.scene.people) - 1, 0)
    others = np.full((n_frames, n_others, 4), np.nan, np.float32)
    t_ns = [sim.frame_t_ns(i) for i in range(n_frames)]
    meta = _sequence_meta(
        out, name, scenario, seed, n_frames, rgb, raw, tir, spec, sim, requested, t_ns, extra_tags
    )
    (out / DEPTH_TRUE_DIR).mkdir(parents=True, exist_ok=True)
    if raw:
        for sub in ("thermal", "thermal_agc", "lidar"):
            (out / "raw" / sub).mkdir(parents=True, exist_ok=True)
    # The project's own writer, so the sequence is validated and laid out like any other; the
    # frames are written by whoever renders them, the annotations and meta.json at the end.
    writer = SequenceWriter(out, meta, ("tir", "depth", "rgb") if rgb else ("tir", "depth"))

    def job(f: SimFrame) -> tuple:
        i = f.index
        if not agc8:
            writer.write_frame("tir", i, f.tir)
        # Depth goes through the uint16 millimetres it is stored as (exact round trip).
        writer.write_frame("depth", i, depth_to_raw(f.depth_m) * DEPTH_SCALE_M)
        if rgb:
            writer.write_frame("rgb", i, f.rgb)
        true_mm = depth_to_raw(f.depth_true_m, saturate=True)  # far outdoor walls saturate
        write_image(out / DEPTH_TRUE_DIR / frame_name(i), true_mm)
        if raw:
            # Log layout: file stems are timestamps in ns (what `tirdtrack convert` reads).
            write_image(out / "raw" / "thermal" / f"{f.t_ns}.png", f.tir)
        boxes = others_boxes(f.ids, n_others) if n_others else None
        counts = f.tir if agc is not None else None
        return i, f.box_xywh, f.visible_fraction, f.visible_px, f.target_xyz_cam, boxes, counts

    for i, box, frac, px, centre, boxes, counts in map_frames(sim, n_frames, job, workers):
        gt[i], vis_frac[i], vis_px[i], xyz[i] = box, frac, px, centre
        if boxes is not None:
            others[i] = boxes
        if agc is not None:
            video = agc(counts)
            if agc8:
                writer.write_frame("tir", i, video)
            if raw:
                write_image(out / "raw" / "thermal_agc" / f"{t_ns[i]}.png", video)
    writer.finish(
        gt,
        {
            "visible_fraction": vis_frac,
            "visible_px": vis_px,
            "target_xyz_cam": xyz,
            **({"others_xywh": others} if n_others else {}),
        },
    )
    if raw:
        _write_raw(out / "raw", sim, n_frames, t_ns)
    log.info(
        "simulated %s (%s, seed %d): %d frames, target absent in %d",
        out,
        scenario,
        seed,
        n_frames,
        int(np.isnan(gt[:, 0]).sum()),
    )
    return out


def _sequence_meta(
    out: Path,
    name: str | None,
    scenario: str,
    seed: int,
    n_frames: int,
    rgb: str | None,
    raw: bool,
    tir: str,
    spec,
    sim: Simulator,
    requested: dict,
    t_ns: list[int],
    extra_tags: tuple[str, ...],
) -> SequenceMeta:
    """``meta.json`` of a simulated sequence (all of it is known before the first frame)."""
    rig = sim.rig
    camera = sim.camera
    n_others = max(len(spec.scene.people) - 1, 0)
    return SequenceMeta(
        name=name or out.name,
        n_frames=n_frames,
        width=rig.width,
        height=rig.height,
        fps=rig.fps,
        t_ns=tuple(t_ns),
        tir=TirEncoding(8, "agc") if tir == "agc" else tir_encoding(),
        depth_scale_m=DEPTH_SCALE_M,
        depth_kind="sparse",
        camera=camera,
        T_cam_lidar=sim.T_cam_lidar,
        tags=tuple(dict.fromkeys(("simulated", scenario, *spec.tags, *extra_tags))),
        attributes={
            "scenario": scenario,
            "room": spec.scene.kind,
            **spec.params,
            "contrast_k": list(spec.contrast_k),
            "rgb_lighting": rgb,
        },
        provenance={
            "generator": "tirdtrack.sim",
            "version": __version__,
            "sim_version": SIM_VERSION,
            "scenario": scenario,
            "seed": int(seed),
            "frames": n_frames,
            "rig": rig.to_dict(),
            "rig_requested": requested,
            "command": _command(scenario, seed, n_frames, rgb, raw, tir),
        },
        extra={
            DEPTH_TRUE_DIR: {
                "folder": DEPTH_TRUE_DIR,
                "format": "uint16 png",
                "scale_m": DEPTH_SCALE_M,
                "content": "dense true camera-z depth, 0 = none",
            },
            "per_frame": {
                "visible_fraction": "visible / unoccluded target pixels x in-view "
                "fraction of its extent",
                "visible_px": "target pixels visible",
                "target_xyz_cam": "target torso centre, camera frame, metres",
                **(
                    {
                        "others_xywh": "tight boxes of the other people's visible pixels "
                        f"(bystander k at [:, k-1]; NaN under {OTHER_MIN_PX} px)"
                    }
                    if n_others
                    else {}
                ),
            },
            "lidar": {
                "model": "VLP-16",
                "rpm": rig.lidar.rpm,
                "sync": "±half rotation",
                "parallax_filter": rig.parallax_filter,
            },
        },
    )


def _command(scenario: str, seed: int, n: int, rgb: str | None, raw: bool, tir: str) -> str:
    parts = [f"tirdtrack simulate --scenario {scenario} --seed {seed} --frames {n}"]
    if tir != "raw":
        parts.append(f"--tir {tir}")
    if rgb:
        parts.append(f"--rgb {rgb}")
    if raw:
        parts.append("--raw")
    return " ".join(parts)


def _write_raw(raw: Path, sim: Simulator, n_frames: int, t_ns: list[int]) -> None:
    lines = ["index,t_ns"] + [f"{i},{t}" for i, t in enumerate(t_ns)]
    (raw / "thermal" / "times.csv").write_text("\n".join(lines) + "\n")
    rows = ["file,sweep,stamp_ns,t_first_ns,t_last_ns,n_points"]
    L = sim.rig.lidar
    for s, pts in sim.sweeps(n_frames):
        # Stamp = the sweep's nominal start (cut angle); per-point "time" is relative to it.
        stamp = round(L.t0_ns + s * L.sweep_ns)
        out = np.empty(len(pts), RAW_POINT_DTYPE)
        for name in POINT_DTYPE.names:
            out[name] = pts[name]
        out["time"] = (pts["t_ns"] - stamp) * 1e-9
        fname = f"{stamp}.npy"
        np.save(raw / "lidar" / fname, out, allow_pickle=False)
        t0, t1 = int(pts["t_ns"][0]), int(pts["t_ns"][-1])
        rows.append(f"{fname},{s},{stamp},{t0},{t1},{len(pts)}")
    (raw / "lidar" / "sweeps.csv").write_text("\n".join(rows) + "\n")
    save_calibration(raw / "calibration.yaml", Calibration(sim.camera, sim.T_cam_lidar, 0))
    _write_odometry(raw / "odometry.txt", sim, t_ns)


def _write_odometry(path: Path, sim: Simulator, t_ns: list[int]) -> None:
    """True LiDAR poses ``T_world_lidar`` (TUM layout ``t_ns x y z qx qy qz qw``) for deskewing.

    Sampled at the robot path's own waypoints (it is linear between them) and every 5 ms, over
    the frames' span plus one sweep each side.
    """
    lo, hi = t_ns[0] - 150_000_000, t_ns[-1] + 150_000_000
    wp_ns = np.rint(np.asarray(sim.spec.robot.waypoints)[:, 0] * 1e9).astype(np.int64)
    grid = np.arange(lo, hi + 1, 5_000_000, dtype=np.int64)
    stamps = np.unique(np.concatenate([grid, wp_ns[(wp_ns > lo) & (wp_ns < hi)]]))
    lines = ["# t_ns x y z qx qy qz qw  (T_world_lidar, simulator ground truth)"]
    if sim.rig.handheld is not None:
        # A hand-held head rolls and pitches: full quaternions (the 5 ms grid samples its
        # fastest motion, the 6–12 Hz tremor, finely enough for linear interpolation).
        from scipy.spatial.transform import Rotation

        R, org = sim._lidar_frames(stamps * 1e-9)
        quat = Rotation.from_matrix(R).as_quat()  # x, y, z, w
        # One hemisphere along the path (q and −q are one rotation; interpolation wants neighbours)
        same = np.sum(quat[1:] * quat[:-1], axis=1) >= 0
        quat[1:] *= np.cumprod(np.where(same, 1.0, -1.0))[:, None]
        for t, (x, y, z), q in zip(stamps.tolist(), org.tolist(), quat.tolist(), strict=True):
            qs = " ".join(f"{v:.9f}" for v in q)
            lines.append(f"{t} {x:.6f} {y:.6f} {z:.6f} {qs}")
    else:
        yaw, org = sim._lidar_poses(stamps * 1e-9)
        for t, a, (x, y, z) in zip(stamps.tolist(), yaw.tolist(), org.tolist(), strict=True):
            lines.append(f"{t} {x:.6f} {y:.6f} {z:.6f} 0 0 {np.sin(a / 2):.9f} {np.cos(a / 2):.9f}")
    path.write_text("\n".join(lines) + "\n")


def simulate_suite(
    out_dir: str | Path,
    suite: str,
    seed: int,
    n_sequences: int,
    n_frames: int,
    *,
    rig: Rig | None = None,
    rgb: str | None = None,
    raw: bool = False,
    tir: str = "raw",
    workers: int = 1,
) -> list[Path]:
    """A dataset of ``n_sequences`` with a balanced scenario mix and ``list.txt``.

    Sequence seeds derive from ``(suite, seed, index)`` (:func:`~.scenarios.sequence_seed`), so
    train, val and test never share a scene. Resumable: a sequence folder that already holds
    this plan entry, complete (every frame decodes, written with the same command and rig), is
    kept; an unfinished or damaged one is written again (the log says why); one written with
    other settings is an error (use another ``out_dir``), never overwritten.
    """
    from tirdtrack.io.dataset import write_dataset_list

    if n_sequences < 1:
        raise ValueError(f"simulate: --sequences must be >= 1, got {n_sequences}")
    root = Path(out_dir)
    root.mkdir(parents=True, exist_ok=True)
    paths = []
    rig = rig or Rig()
    for name, scenario, seq_seed in suite_plan(suite, seed, n_sequences):
        folder = root / name
        if folder.exists():
            why = _unfinished(
                folder, _command(scenario, seq_seed, n_frames, rgb, raw, tir), rig, raw
            )
            if why is None:
                log.info("%s: finished earlier, kept", folder)
                paths.append(folder)
                continue
            log.warning("%s: %s; simulating it again", folder, why)
            shutil.rmtree(folder)
        paths.append(
            simulate_sequence(
                root / name,
                scenario,
                seq_seed,
                n_frames,
                rig=rig,
                rgb=rgb,
                raw=raw,
                name=name,
                extra_tags=(suite,),
                tir=tir,
                workers=workers,
            )
        )
    write_dataset_list(root, [p.name for p in paths])
    # The simulator version, so that training caches of another version are never mixed in.
    tmp = root / "sim_version.txt.partial"
    tmp.write_text(f"{SIM_VERSION}\n")
    tmp.replace(root / "sim_version.txt")
    return paths


def _unfinished(folder: Path, command: str, rig: Rig, raw: bool) -> str | None:
    """Why ``folder`` is not the finished output of ``command`` (``None``: it is).

    Raises:
        ValueError: the folder holds a complete sequence written with other settings.
    """
    from tirdtrack.io import DatasetError
    from tirdtrack.io.sequence_folder import read_sequence

    if not (folder / "meta.json").is_file():
        return "no meta.json (an interrupted write)"
    try:
        seq = read_sequence(folder, check_all_frames=True)
    except DatasetError as exc:
        return f"damaged ({exc})"
    prov = seq.meta.provenance
    rig_now = json.loads(json.dumps(rig.to_dict()))
    # the scenario adapts the camera per sequence (viewpoint, lens); the rig asked for is compared
    recorded = prov.get("rig_requested", prov.get("rig"))
    if prov.get("command") != command or recorded != rig_now:
        raise ValueError(
            f"{folder}: holds a sequence written by {prov.get('command')!r} (or another rig), "
            f"this suite would write {command!r}; use another --out"
        )
    true_dir = folder / DEPTH_TRUE_DIR
    n_true = sum(1 for p in true_dir.glob("*.png") if not p.name.startswith("."))
    if n_true != len(seq):
        return f"{DEPTH_TRUE_DIR}/ holds {n_true} of {len(seq)} frames"
    if raw and not (folder / "raw" / "odometry.txt").is_file():
        return "raw streams unfinished (no raw/odometry.txt)"
    return None
