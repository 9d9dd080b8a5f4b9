"""The experiment schema: frozen dataclasses holding every default.

``ExperimentConfig`` has four sections: ``model`` (:class:`~tirdtrack.config.model.ModelConfig`,
owned by the models package), ``data`` (pair sampling, jitter, augmentation, datasets), ``train``
(optimiser, schedule, loop, checkpoints) and ``track`` (the online tracker's update and
re-detection rules). YAML experiment files are deltas over these defaults (``docs/config.md``).
Bump :data:`SCHEMA_VERSION` when a field changes meaning; old files then fail loudly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from .model import ModelConfig
from .values import merge_config

__all__ = [
    "SCHEMA_VERSION",
    "AugmentConfig",
    "DataConfig",
    "DatasetSpec",
    "ExperimentConfig",
    "JitterConfig",
    "TrackConfig",
    "TrainConfig",
    "resolve_track_config",
]

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class DatasetSpec:
    """One training or validation dataset.

    Attributes:
        path: a dataset folder (``list.txt`` of sequences), or one sequence folder in any layout
            ``tirdtrack.io.open_sequence`` detects. Relative paths resolve against the working
            directory.
        weight: sampling ratio against the other datasets of the same list (STARK uses 1:1:1:1).
        sim_suite: when set (``"train"`` or ``"val"``) and ``path`` holds no dataset yet, the
            simulator generates that suite into ``path`` first (a cache folder).
        sim_sequences: number of sequences to simulate (every scenario appears equally often
            in each block of nine).
        sim_frames: frames per simulated sequence (25 fps).
        sim_seed: simulator seed, so the cache is reproducible.
        sim_rgb: also render visible images under this lighting (``lit``, ``dim``, ``dark``,
            ``backlit``); needed by RGB and RGB-D models.
        sim_tir: ``raw`` (16-bit radiometric counts) or ``agc`` (the camera's 8-bit AGC video,
            like real thermal benchmarks) for the simulated ``tir/`` frames.
    """

    path: str = ""
    weight: float = 1.0
    sim_suite: str | None = None
    sim_sequences: int = 18
    sim_frames: int = 250
    sim_seed: int = 0
    sim_rgb: str | None = None
    sim_tir: str = "raw"

    def __post_init__(self) -> None:
        if not self.path:
            raise ValueError("dataset: 'path' is required")
        if self.weight <= 0:
            raise ValueError(f"dataset {self.path}: weight must be > 0, got {self.weight}")
        if self.sim_tir not in ("raw", "agc"):
            raise ValueError(
                f"dataset {self.path}: sim_tir must be raw or agc, got {self.sim_tir!r}"
            )


@dataclass(frozen=True)
class JitterConfig:
    """STARK box jitter (stark.md §3.2): ``wh' = wh·exp(N(0,1)·scale)``,
    ``c' = c + sqrt(w'h')·center·(U(0,1) − 0.5)`` per axis."""

    center: float = 0.0
    scale: float = 0.0


@dataclass(frozen=True)
class AugmentConfig:
    """Modality-aware augmentation; probabilities are per sample, magnitudes are ranges.

    TIR values act on the encoded crop (``core.modality`` output, ~[0, 1]); depth values act on
    metres before encoding, so augmented depth stays metric.
    """

    flip_prob: float = 0.5
    tir_gain: float = 0.2
    tir_offset: float = 0.05
    tir_noise_std: float = 0.01
    tir_blur_prob: float = 0.1
    tir_gamma: float = 0.3
    depth_beam_dropout_prob: float = 0.3
    depth_beam_dropout_frac: float = 0.15
    depth_range_noise_m: float = 0.03
    depth_missing_frac: float = 0.05
    rgb_brightness: float = 0.2
    rgb_color: float = 0.1
    grayscale_prob: float = 0.05
    #: probability that a sample's thermal crops (template and search alike) are encoded the way
    #: the model reads 8-bit AGC video (``model.encoding.tir_agc_mode``) instead of radiometrically,
    #: so one model serves radiometric and AGC cameras; 0 without a ``tir_agc_mode``
    tir_agc_prob: float = 0.0
    #: per optional modality (``model.optional_modalities``), the probability that a crop of it is
    #: blanked and flagged absent, drawn for the template and the search crop apart (issue 15:
    #: TIR-D learns to track when the LiDAR drops out); e.g. ``{depth: 0.3}``
    modality_dropout: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for m, p in self.modality_dropout.items():
            if not 0.0 <= float(p) <= 1.0:
                raise ValueError(f"data.augment.modality_dropout.{m} must be in [0, 1], got {p}")


@dataclass(frozen=True)
class DataConfig:
    """Training-time data: which datasets, how pairs are drawn, jitter and augmentation.

    Crop factors and sizes are not here: they belong to the model (``TrackerNet`` attributes), so a
    model is never fed crops of another geometry.
    """

    train: tuple[DatasetSpec, ...] = ()
    val: tuple[DatasetSpec, ...] = ()
    max_gap: int = 200
    min_visible: int = 2
    negative_prob: float = 0.0
    #: share of positive training pairs that show another person beside the target (``per_frame``
    #: ``others_xywh``: simulated sequences, COCO / HIT-UAV images) with the search crop centred
    #: between the two, the label the target: the model learns to keep its own person next to a
    #: similar one by appearance (after DaSiamRPN's distractor-aware pairs). Drawn only when > 0;
    #: sequences without ``others_xywh`` give ordinary pairs. Training pairs only.
    distractor_prob: float = 0.0
    search_jitter: JitterConfig = field(default_factory=lambda: JitterConfig(4.5, 0.5))
    template_jitter: JitterConfig = field(default_factory=JitterConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    num_workers: int = 0
    max_resample: int = 20

    def __post_init__(self) -> None:
        if self.max_gap < 1:
            raise ValueError(f"data.max_gap must be >= 1, got {self.max_gap}")
        if not 0.0 <= self.negative_prob <= 1.0:
            raise ValueError(f"data.negative_prob must be in [0, 1], got {self.negative_prob}")
        if not 0.0 <= self.distractor_prob <= 1.0:
            raise ValueError(f"data.distractor_prob must be in [0, 1], got {self.distractor_prob}")


@dataclass(frozen=True)
class TrainConfig:
    """Optimiser, schedule and loop (paper §IV-E/F, stark.md §3.1).

    Attributes:
        stage: ``"box"`` trains the box regression (5·L1 + 2·GIoU); ``"score"`` trains only the
            parameters whose names contain one of ``score_param_keys`` with BCE (STARK-ST stage 2).
        backbone_lr_mult: k in η_backbone = k·η_base; 0 freezes the backbones.
        warmup_epochs: linear warm-up length (may be fractional); cosine annealing follows to
            ``min_lr_ratio``·lr at the last iteration.
        amp: ``"auto"`` = bf16 on a CUDA device that supports it, fp16 otherwise, off on CPU.
        num_threads: torch intra-op threads of each process (0 = torch's default); on a small
            shared CPU 1 thread per process is often fastest.
        channels_last: keep convolution weights and image batches in channels-last (NHWC)
            memory, which oneDNN's CPU convolutions run faster (docs/training.md, "Training
            speed"); the same model, summed in another order (not bit-identical to NCHW).
        compile: ``torch.compile`` the network for training (inductor; on a CPU it needs a C++
            compiler). The first steps pay the compile time; numerics differ in the last bits.
        optimizer_impl: AdamW's (and gradient clipping's) implementation: ``"loop"`` (torch's
            per-tensor loop, its CPU default), ``"foreach"`` (multi-tensor ops, bit-identical to
            the loop), ``"fused"`` (one fused kernel, rounds differently); ``"auto"`` =
            ``"foreach"``.
        checkpoint_every, val_every: in epochs; 0 disables (a final checkpoint is always written).
        keep_best: also keep ``best.pt``, the checkpoint of the best validation so far
            (``val/ao``, else ``val/iou``): ``keep_last`` would otherwise prune it.
        val_samples: validation pairs for the crop-level IoU (``val/iou``).
        val_ao: also run the real tracker (``tirdtrack.track.NetTracker`` with the ``track``
            section) over the validation sequences and report GOT-10k AO / SR@0.5 (``val/ao``).
        val_ao_sequences: how many validation sequences the tracker runs on (0 = all).
        early_stop_patience: stop once this many validations in a row have not improved the
            selection score (``val/ao``, else ``val/iou``) by more than
            ``early_stop_min_delta`` over the best so far; 0 = never stop early (default).
        init_parts: what ``--init thermal:``/``stark:`` copies (``tirdtrack.models.transfer``
            parts; the paper's transfer: backbones into every stream, transformer and heads).
        init_streams: which streams receive the per-stream parts (empty = all); ``[tir]``
            leaves the depth stream freshly built (the depth-branch ablation).
    """

    stage: Literal["box", "score"] = "box"
    seed: int = 42
    epochs: int = 100
    samples_per_epoch: int = 6000
    batch_size: int = 16
    lr: float = 1e-4
    backbone_lr_mult: float = 0.1
    weight_decay: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.999)
    warmup_epochs: float = 10.0
    min_lr_ratio: float = 0.0
    grad_clip: float = 0.1
    l1_weight: float = 5.0
    giou_weight: float = 2.0
    score_weight: float = 1.0
    backbone_param_keys: tuple[str, ...] = ("backbone",)
    score_param_keys: tuple[str, ...] = ("score_head",)
    amp: Literal["auto", "off", "bf16", "fp16"] = "auto"
    device: str = "auto"
    num_threads: int = 0
    channels_last: bool = False
    compile: bool = False
    optimizer_impl: Literal["auto", "loop", "foreach", "fused"] = "auto"
    checkpoint_every: int = 10
    keep_last: int = 3
    keep_best: bool = True
    val_every: int = 10
    val_samples: int = 500
    val_ao: bool = True
    val_ao_sequences: int = 0
    early_stop_patience: int = 0
    early_stop_min_delta: float = 0.0
    log_every: int = 20
    progress: bool = True
    tensorboard: bool = True
    init_parts: tuple[str, ...] = ("backbone", "proj", "transformer", "box_head", "score_head")
    init_streams: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.samples_per_epoch < 1 or self.batch_size < 1:
            raise ValueError("train: epochs, samples_per_epoch and batch_size must be >= 1")
        if self.backbone_lr_mult < 0:
            raise ValueError(f"train.backbone_lr_mult must be >= 0, got {self.backbone_lr_mult}")
        if self.warmup_epochs < 0 or self.warmup_epochs > self.epochs:
            raise ValueError(
                f"train.warmup_epochs must be in [0, {self.epochs}], got {self.warmup_epochs}"
            )
        if self.keep_last < 1:
            raise ValueError(f"train.keep_last must be >= 1, got {self.keep_last}")
        if self.early_stop_patience < 0 or self.early_stop_min_delta < 0:
            raise ValueError(
                "train.early_stop_patience and train.early_stop_min_delta must be >= 0, got "
                f"{self.early_stop_patience} and {self.early_stop_min_delta}"
            )


@dataclass(frozen=True)
class TrackConfig:
    """Online tracker behaviour (STARK-ST template update, loss handling, map-back clipping).

    Attributes:
        update_interval: frames between dynamic-template updates (STARK-ST: 200); 0 = never.
        update_threshold: minimum presence confidence for a template update (STARK-ST: 0.5).
        lost_threshold: below this confidence the target counts as lost: the tracker keeps the
            last box, reports the low confidence and (with ``widen_factor`` > 1) widens the search.
        widen_factor: search factor multiplier per consecutive lost frame, re-detection aid
            (1 = off; worth turning on only with a trained score head, else the score says little).
        max_search_factor: cap on the widened search factor.
        clip_margin_px: STARK ``clip_box`` margin keeping the state inside the image.
        window: centre-head models: Hanning-window motion prior on the heat map (OSTrack).
        window_influence: how much of that prior: the heat map is weighted by
            ``(1 - w) + w * hann`` (SiamFC/pysot's ``window_influence``); 1 = the full window
            (OSTrack), 0 = none. Tune on the val suite.
        depth_window_m: centre-head models: follow the target's depth and weight each heat-map
            cell by the share of its LiDAR returns within this many metres of it (floor 0.3), a
            depth prior beside the Hanning one against same-temperature people crossing; 0 =
            off. Needs depth frames and a camera.
        rgb_source: where an RGB stream's image comes from: ``"rgb"`` (the frame's visible
            image) or ``"tir"`` (the thermal frame as 8-bit grey in all three channels, as the
            paper ran its RGB-D baselines on TIR-D data; ``core.modality.tir_as_rgb8``).

        redetect: long-term tracking (``tirdtrack.track.redetect``): after ``redetect_after``
            consecutive lost frames, verify the ``redetect_k`` best thermal person proposals of
            the frame with the network (depth- and motion-consistent ones first) and resume
            from the best one the network confirms.
        redetect_after: lost frames before re-detection starts (>= 1).
        redetect_k: proposals verified per re-detection frame (>= 1; a frame then costs up to
            1 + k network steps plus the proposals; 1 keeps it under 3 x a normal frame).
        redetect_threshold: raw presence score a re-detected candidate needs (stricter than
            ``lost_threshold``: adopting the wrong person is worse than waiting a frame).
        distractor_memory: remember the other people in view (proposals beside the confident
            target) and treat a box that jumps onto one of them as lost.
        score_calibration: flat ``(x0, y0, x1, y1, ...)`` knots mapping the raw presence score
            to P(present) by linear interpolation (fitted on val by
            ``benchmarks/fit_longterm.py``); empty = report the raw score. Thresholds act on
            the raw score.

    This is the only definition of the tracker's settings: ``NetTracker`` reads them from a
    ``TrackConfig`` built by :func:`resolve_track_config`, which every entry point uses.
    """

    update_interval: int = 200
    update_threshold: float = 0.5
    lost_threshold: float = 0.3
    widen_factor: float = 1.0
    max_search_factor: float = 8.0
    clip_margin_px: float = 10.0
    window: bool = True
    window_influence: float = 1.0
    depth_window_m: float = 0.0
    rgb_source: str = "rgb"
    redetect: bool = False
    redetect_after: int = 5
    redetect_k: int = 1
    redetect_threshold: float = 0.35
    distractor_memory: bool = False
    score_calibration: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.rgb_source not in ("rgb", "tir"):
            raise ValueError(f"track.rgb_source must be 'rgb' or 'tir', got {self.rgb_source!r}")
        if self.redetect_after < 1 or self.redetect_k < 1:
            raise ValueError(
                f"track.redetect_after and track.redetect_k must be >= 1, got "
                f"{self.redetect_after}, {self.redetect_k}"
            )
        if len(self.score_calibration) % 2 or len(self.score_calibration) == 2:
            raise ValueError(
                f"track.score_calibration needs an even number (>= 4) of values x0, y0, x1, "
                f"y1, ..., got {len(self.score_calibration)}"
            )
        if not self.depth_window_m >= 0.0:
            raise ValueError(f"track.depth_window_m must be >= 0, got {self.depth_window_m}")
        if not 0.0 <= self.window_influence <= 1.0:
            raise ValueError(
                f"track.window_influence must be in [0, 1], got {self.window_influence}"
            )


def resolve_track_config(
    *layers: TrackConfig | Mapping[str, Any] | None, where: str = ""
) -> TrackConfig:
    """The tracker settings, from lowest to highest priority: ``TrackConfig`` defaults < the
    settings a model carries (its checkpoint's ``track`` section, an export's track config) <
    an experiment config's ``track`` section < the user's options (``--opt``, ``--set``).

    Each layer is ``None``, a whole ``TrackConfig`` (it replaces all lower layers) or a partial
    mapping (raw command-line strings allowed; coerced by the annotations, unknown keys
    rejected with the nearest names). ``where`` prefixes error messages.
    """
    return merge_config(TrackConfig, *layers, where=where)


@dataclass(frozen=True)
class ExperimentConfig:
    """A complete experiment; saved resolved in every run directory and checkpoint."""

    schema_version: int = SCHEMA_VERSION
    name: str = ""
    model: ModelConfig = field(default_factory=ModelConfig)
    data: DataConfig = field(default_factory=DataConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    track: TrackConfig = field(default_factory=TrackConfig)

    def __post_init__(self) -> None:
        if self.schema_version != SCHEMA_VERSION:
            raise ValueError(
                f"schema_version {self.schema_version} is not supported (this build reads "
                f"{SCHEMA_VERSION}); see docs/config.md for the changes"
            )
