"""Real-vs-simulated probe for person crops, and image statistics (used by sim_realism.py).

A linear classifier (L2-regularised logistic regression, Newton steps, in numpy) tries to tell
simulated person crops from real thermal ones. Crops are the annotated box widened to a fixed
1:2 aspect with 20 % context, resized to 16×32 and standardised (zero mean, unit deviation per
crop); features are the 512 pixels plus a 2×4-cell, 8-orientation gradient histogram. Every
score is out of sample, with whole sequences (a real sequence, a HIT-UAV flight condition, a
simulated sequence) held out together. 0.5 balanced accuracy = the probe cannot tell them apart.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

CROP_W, CROP_H = 16, 32
MIN_BOX_H = 12.0
STATS_SIZE = (256, 192)  # whole frames are compared at the simulator's resolution


@dataclass
class CropSet:
    """Crops of one source: ``crops (N, 32, 16)`` float32, ``groups`` (N,) str, frames for stats."""

    source: str
    crops: list[np.ndarray] = field(default_factory=list)
    groups: list[str] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)  # uint8 (192, 256) for statistics
    boxes: list[np.ndarray] = field(default_factory=list)  # box per stats frame, (4,) scaled

    def add(self, img: np.ndarray, box: np.ndarray, group: str) -> bool:
        c = person_crop(img, box)
        if c is None:
            return False
        self.crops.append(c)
        self.groups.append(group)
        return True

    def add_frame(self, img: np.ndarray, box: np.ndarray) -> None:
        h, w = img.shape[:2]
        sx, sy = STATS_SIZE[0] / w, STATS_SIZE[1] / h
        self.frames.append(cv2.resize(img, STATS_SIZE, interpolation=cv2.INTER_AREA))
        self.boxes.append(np.array([box[0] * sx, box[1] * sy, box[2] * sx, box[3] * sy]))


def person_crop(img: np.ndarray, box: np.ndarray) -> np.ndarray | None:
    """``(32, 16)`` float32 standardised crop of ``box`` (x, y, w, h) in an 8-bit image."""
    x, y, w, h = (float(v) for v in box)
    if not np.all(np.isfinite([x, y, w, h])) or h < MIN_BOX_H or w < 3:
        return None
    ch = max(h, 2 * w) * 1.2
    cw = ch / 2
    cx, cy = x + w / 2, y + h / 2
    x0, y0 = round(cx - cw / 2), round(cy - ch / 2)
    x1, y1 = round(cx + cw / 2), round(cy + ch / 2)
    pad = max(0, -x0, -y0, x1 - img.shape[1], y1 - img.shape[0])
    src = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_REPLICATE) if pad else img
    patch = src[y0 + pad : y1 + pad, x0 + pad : x1 + pad].astype(np.float32)
    interp = cv2.INTER_AREA if patch.shape[0] > CROP_H else cv2.INTER_LINEAR
    c = cv2.resize(patch, (CROP_W, CROP_H), interpolation=interp)
    return ((c - c.mean()) / (c.std() + 1.0)).astype(np.float32)


def features(crops: np.ndarray) -> np.ndarray:
    """``(N, 32, 16)`` crops → ``(N, 576)``: pixels + 2×4 cells × 8 orientation histogram."""
    n = len(crops)
    gy, gx = np.gradient(crops, axis=(1, 2))
    mag = np.hypot(gx, gy)
    ori = np.mod(np.arctan2(gy, gx), np.pi)
    b = np.minimum((ori / np.pi * 8).astype(int), 7)
    hog = np.zeros((n, 4, 2, 8), np.float32)
    cell_r = np.arange(CROP_H) // 8
    cell_c = np.arange(CROP_W) // 8
    rr = np.broadcast_to(cell_r[None, :, None], crops.shape)
    cc = np.broadcast_to(cell_c[None, None, :], crops.shape)
    nn = np.broadcast_to(np.arange(n)[:, None, None], crops.shape)
    np.add.at(hog, (nn, rr, cc, b), mag)
    hog = hog.reshape(n, -1)
    hog /= np.linalg.norm(hog, axis=1, keepdims=True) + 1e-6
    return np.concatenate([crops.reshape(n, -1), hog], axis=1)


def fit_logistic(X: np.ndarray, y: np.ndarray, lam: float = 1.0, iters: int = 12) -> np.ndarray:
    """Class-balanced L2 logistic regression by Newton steps; returns weights (D + 1,)."""
    Xb = np.hstack([X, np.ones((len(X), 1))])
    w_cls = np.where(y == 1, 0.5 / max(y.mean(), 1e-9), 0.5 / max(1 - y.mean(), 1e-9))
    w = np.zeros(Xb.shape[1])
    reg = lam * np.eye(Xb.shape[1])
    reg[-1, -1] = 0.0
    for _ in range(iters):
        p = 1 / (1 + np.exp(-np.clip(Xb @ w, -30, 30)))
        g = Xb.T @ (w_cls * (p - y)) + reg @ w
        H = (Xb * (w_cls * p * (1 - p))[:, None]).T @ Xb + reg
        w -= np.linalg.solve(H, g)
    return w


def predict(w: np.ndarray, X: np.ndarray) -> np.ndarray:
    return (X @ w[:-1] + w[-1]) > 0


def balanced_accuracy(y: np.ndarray, pred: np.ndarray) -> float:
    tpr = float(np.mean(pred[y == 1])) if np.any(y == 1) else np.nan
    tnr = float(np.mean(~pred[y == 0])) if np.any(y == 0) else np.nan
    return (tpr + tnr) / 2


def _fold_of(groups: np.ndarray, k: int, salt: int) -> np.ndarray:
    uniq = sorted(set(groups.tolist()))
    rng = np.random.default_rng(salt)
    perm = rng.permutation(len(uniq))
    fold = {g: int(perm[i] % k) for i, g in enumerate(uniq)}
    return np.array([fold[g] for g in groups.tolist()])


def run_probe(real: list[CropSet], sim: CropSet, k: int = 5, lam: float = 10.0) -> dict[str, float]:
    """Balanced accuracies: pooled grouped k-fold, and each real source held out whole.

    Pooled: real and simulated groups are dealt into ``k`` folds (a real source with a single
    sequence is one group); each fold is scored by a classifier fitted on the others.
    Held-out source S: fitted on the other real sources and ``k−1`` folds of simulated sequences,
    scored on S against the remaining simulated fold (mean over the ``k`` folds).
    """
    Xs = features(np.stack(sim.crops))
    gs = np.array(sim.groups)
    fs = _fold_of(gs, k, 1)
    Xr = {r.source: features(np.stack(r.crops)) for r in real}
    gr = {r.source: np.array([f"{r.source}:{g}" for g in r.groups]) for r in real}
    out: dict[str, float] = {}

    def fit(Xa: np.ndarray, ya: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        mu, sd = Xa.mean(0), Xa.std(0) + 1e-3
        return fit_logistic((Xa - mu) / sd, ya, lam), mu, sd

    # Pooled grouped k-fold.
    X_all = np.vstack([Xs, *Xr.values()])
    y_all = np.concatenate([np.zeros(len(Xs)), np.ones(sum(len(v) for v in Xr.values()))])
    g_all = np.concatenate([gs, *gr.values()])
    f_all = _fold_of(g_all, k, 2)
    pred = np.zeros(len(y_all), bool)
    for f in range(k):
        tr, te = f_all != f, f_all == f
        if not te.any() or len(set(y_all[tr].tolist())) < 2:
            continue
        w, mu, sd = fit(X_all[tr], y_all[tr])
        pred[te] = predict(w, (X_all[te] - mu) / sd)
    out["pooled"] = balanced_accuracy(y_all, pred)
    per_src = []
    for name in Xr:
        src = y_all == 1
        src_mask = np.concatenate(
            [np.zeros(len(Xs), bool)] + [np.full(len(v), n == name) for n, v in Xr.items()]
        )
        # The pooled predictions restricted to this source + all simulated crops.
        m = ~src | src_mask
        per_src.append(balanced_accuracy(y_all[m], pred[m]))
        out[f"pooled:{name}"] = per_src[-1]
    # Each real source held out whole.
    for name in Xr:
        others = [v for n, v in Xr.items() if n != name]
        accs = []
        for f in range(k):
            Xa = np.vstack([Xs[fs != f], *others])
            ya = np.concatenate([np.zeros(int((fs != f).sum())), np.ones(sum(map(len, others)))])
            w, mu, sd = fit(Xa, ya)
            Xt = np.vstack([Xs[fs == f], Xr[name]])
            yt = np.concatenate([np.zeros(int((fs == f).sum())), np.ones(len(Xr[name]))])
            accs.append(balanced_accuracy(yt, predict(w, (Xt - mu) / sd)))
        out[f"held_out:{name}"] = float(np.mean(accs))
    return out


# -- real data --
def _read_gray(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ValueError(f"{path}: not a readable image")
    return img


def _boxes(path: Path) -> np.ndarray:
    rows = []
    for line in path.read_text().splitlines():
        if line.strip():
            rows.append(
                [float(v) for v in line.replace("\t", ",").replace(" ", ",").split(",")[:4]]
            )
    return np.asarray(rows)


def load_real(
    shared: Path, step: int = 3, hituav_max: int = 600, hituav_splits: tuple[str, ...] = ("val",)
) -> list[CropSet]:
    """Person crops of the three real thermal sources in ``shared`` (``../shared/data``).

    HIT-UAV crops come from ``hituav_splits``: the simulator was tuned looking at ``val`` only,
    so ``("train",)`` gives real crops it has never been tuned on.
    """
    out = []
    birds = CropSet("vottir_birds")
    d = shared / "vottir_birds" / "birds"
    right, left = _boxes(d / "groundtruth_rect.txt"), _boxes(d / "groundtruth_left.txt")
    for i in range(0, len(right), step):
        img = _read_gray(d / "img" / f"{i + 1:04d}.png")
        birds.add(img, right[i], "birds")
        birds.add(img, left[i], "birds")
        if i % (step * 5) == 0:
            birds.add_frame(img, right[i])
    out.append(birds)
    dia = CropSet("rgbt234_diamond")
    d = shared / "rgbt234_diamond"
    boxes = _boxes(d / "infrared.txt")
    files = sorted((d / "infrared").glob("*.jpg"))
    for i in range(0, min(len(files), len(boxes)), step):
        img = _read_gray(files[i])
        dia.add(img, boxes[i], "diamond")
        if i % (step * 5) == 0:
            dia.add_frame(img, boxes[i])
    out.append(dia)
    hit = CropSet(
        "hituav_person" + ("" if hituav_splits == ("val",) else "_" + "+".join(hituav_splits))
    )
    d = shared / "hituav_person"
    cand = []
    for split in hituav_splits:
        meta = json.loads((d / f"{split}.json").read_text())
        by_img: dict[int, list] = {}
        for a in meta["annotations"]:
            if a["category_id"] == 0 and a["bbox"][3] >= MIN_BOX_H:
                by_img.setdefault(a["image_id"], []).append(a["bbox"])
        for im in meta["images"]:
            if im["id"] in by_img:
                name = im.get("file_name") or im["filename"]
                # Names are <condition fields>_<frame>: the first four fields name the flight.
                group = "_".join(Path(name).stem.split("_")[:4])
                cand.append((split, name, group, by_img[im["id"]]))
    cand.sort(key=lambda c: (c[0] != "val", c[1]))
    # Spread over all flights (not the first few alphabetically): every k-th image.
    per_img = np.mean([min(len(c[3]), 4) for c in cand]) if cand else 1.0
    stride = max(1, int(len(cand) * per_img / max(hituav_max, 1)))
    cand = cand[::stride]
    n = 0
    for j, (split, name, group, bbs) in enumerate(cand):
        if n >= hituav_max:
            break
        img = _read_gray(d / split / name)
        for bb in bbs[:4]:
            n += hit.add(img, np.asarray(bb, float), group)
        if j % 10 == 0:
            hit.add_frame(img, np.asarray(bbs[0], float))
    out.append(hit)
    return out


# -- statistics --
def _spectrum_slope(img: np.ndarray) -> float:
    """Slope of the radially averaged power spectrum (log-log, 0.02–0.3 cycles/px)."""
    a = img.astype(np.float32)
    a = (a - a.mean()) * np.outer(np.hanning(a.shape[0]), np.hanning(a.shape[1]))
    P = np.abs(np.fft.fftshift(np.fft.fft2(a))) ** 2
    h, w = a.shape
    fy = (np.arange(h) - h // 2) / h
    fx = (np.arange(w) - w // 2) / w
    r = np.hypot(fy[:, None], fx[None, :])
    bins = np.geomspace(0.02, 0.3, 12)
    idx = np.digitize(r.ravel(), bins)
    m = [(bins[i - 1] * bins[i]) ** 0.5 for i in range(1, len(bins))]
    pw = [P.ravel()[idx == i].mean() for i in range(1, len(bins))]
    return float(np.polyfit(np.log(m), np.log(np.maximum(pw, 1e-12)), 1)[0])


def frame_stats(cs: CropSet) -> dict[str, float]:
    """Median over frames of person/background statistics in 8-bit AGC space."""
    rows = []
    for img, box in zip(cs.frames, cs.boxes, strict=True):
        f = img.astype(np.float32)
        sd = f.std() + 1e-3
        x, y, w, h = (round(float(v)) for v in box)
        x0, y0 = max(x, 0), max(y, 0)
        x1, y1 = min(x + w, f.shape[1]), min(y + h, f.shape[0])
        if x1 - x0 < 2 or y1 - y0 < 2:
            continue
        person = f[y0:y1, x0:x1]
        mask = np.ones(f.shape, bool)
        mask[y0:y1, x0:x1] = False
        gy, gx = np.gradient(f / sd)
        g = np.hypot(gx, gy)
        rows.append(
            [
                (person.mean() - f[mask].mean()) / sd,
                float((person > np.percentile(f[mask], 99)).mean()),
                float(g[mask].mean()),
                float(g[y0:y1, x0:x1].mean()),
                float(np.mean((img == 0) | (img == 255))),
                float(((f - f.mean()) ** 3).mean() / sd**3),
                _spectrum_slope(img),
            ]
        )
    keys = (
        "person contrast (σ of frame)",
        "person px above bg 99th pct",
        "bg mean |∇| (σ/px)",
        "person mean |∇| (σ/px)",
        "saturated px",
        "frame skewness",
        "spectrum slope",
    )
    med = np.median(np.asarray(rows), axis=0) if rows else np.full(len(keys), np.nan)
    return dict(zip(keys, med.tolist(), strict=True))


# -- simulated data --
def load_sim(
    seeds: range | list[int],
    n_frames: int = 60,
    step: int = 4,
    scenarios: list[str] | None = None,
    rig_for=None,
) -> CropSet:
    """Target crops (8-bit AGC video) of simulated sequences, one group per sequence.

    ``rig_for(scenario, seed)`` may return the :class:`~.simulator.Rig` of a sequence (default:
    the scenario's own choice).
    """
    from .scenarios import SCENARIOS, build_scenario
    from .simulator import Simulator

    names = scenarios or list(SCENARIOS)
    cs = CropSet("simulated")
    for seed in seeds:
        name = names[seed % len(names)]
        spec = build_scenario(name, seed, n_frames / 25.0)
        rig = rig_for(name, seed) if rig_for else None
        sim = Simulator(spec, rig, seed=seed)
        # (``frame`` for simulators before thermal_frame existed: the "before" measurement)
        render = getattr(sim, "thermal_frame", sim.frame)
        for i in range(n_frames):
            f = render(i)
            if i % step or f.agc is None:
                continue
            group = f"{name}:{seed}:{spec.scene.kind}"
            added = f.visible_fraction >= 0.5 and cs.add(f.agc, f.box_xywh, group)
            if added and i % (step * 5) == 0:
                cs.add_frame(f.agc, f.box_xywh)
    return cs


def subset(cs: CropSet, keep) -> CropSet:
    """The crops of ``cs`` whose group satisfies ``keep(group)`` (frames are not kept)."""
    out = CropSet(cs.source)
    for c, g in zip(cs.crops, cs.groups, strict=True):
        if keep(g):
            out.crops.append(c)
            out.groups.append(g)
    return out
