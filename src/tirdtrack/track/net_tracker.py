"""``NetTracker``: the learned tracker around a :class:`~tirdtrack.models.TrackerNet`.

Per frame (stark.md §2.3): crop the search region around the previous state with the one crop
geometry of :mod:`tirdtrack.core.crop` (the same for every modality, depth resized by nearest
neighbour), encode each modality with the model's fixed ``InputEncoding``, run the network
against the cached template tokens, map the box back to the image and clip it (STARK
``clip_box``, margin 10 px). STARK-ST template update: every ``update_interval`` frames, if
the presence score exceeds ``update_threshold``, the dynamic template slot is re-encoded around the
new box. Lost handling: when the score falls below ``lost_threshold`` the state keeps the last
confident box, the reported score is the low network score, and the search factor grows by
``widen_factor`` per lost frame (up to ``max_search_factor``) until the target is found again.

Depth window (``depth_window_m`` > 0; centre-head models): the target's depth is followed from
frame to frame (``localize`` on each chosen box, with the last depth as its prior, so a nearer
occluder's mode is not taken for it; a new depth is taken only within ``depth_window_m`` plus
``DEPTH_GROWTH_M`` per frame since the last one). Every heat-map cell is weighted, on top of the
Hanning window, by ``DEPTH_WINDOW_FLOOR + (1 - floor) * share``, where ``share`` is the fraction of
the cell's LiDAR returns within that tolerance of the target's surface (cells without returns: 1).
A person of the same temperature crossing in front, or a wall, then loses the arg-max to the
target wherever the heat map alone hesitates; nothing is held or rejected outright.

Long-term tracking (``redetect``, ``distractor_memory``, ``score_calibration``; all off by
default): re-detection from thermal person proposals after ``redetect_after`` lost frames, a
memory of the other people in view, and a calibrated reported score live in
:mod:`tirdtrack.track.redetect`; this class only calls it at the marked places.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np
import torch

from tirdtrack.config.schema import TrackConfig, resolve_track_config
from tirdtrack.core.crop import (
    CropParams,
    box_from_crop,
    clip_box_margin,
    crop_image,
    crop_mask,
    crop_modalities,
    crop_params,
)
from tirdtrack.core.modality import InputEncoding, encode, tir_as_rgb8
from tirdtrack.core.sequence import Frame

from .base import Tracker
from .localize import Localization, localize
from .redetect import LongTerm, PresenceCalibration

__all__ = ["DEPTH_GROWTH_M", "DEPTH_WINDOW_FLOOR", "NetTracker"]

log = logging.getLogger(__name__)

#: depth-window tolerance growth per frame without a confirmed depth: a walking person covers up
#: to about 2.5 m/s, i.e. 0.1 m per frame at 25 fps
DEPTH_GROWTH_M = 0.1
#: depth window: weight of a heat-map cell none of whose returns are at the target's depth
DEPTH_WINDOW_FLOOR = 0.3
#: localize's default body half-depth: followed depths are body centres, crops show surfaces
_BODY_HALF_DEPTH_M = 0.10


class NetTracker(Tracker):
    """Track with a ``TrackerNet``.

    Args:
        net: the network (``tirdtrack.models.build_model`` / ``load_checkpoint``). It is moved to
            ``device`` and put in eval mode in place: a trainer validating with it must call
            ``net.train()`` again afterwards.
        encoding: the model config's input encoding (``ModelConfig.encoding``).
        device: where the network runs (``"cpu"``, ``"cuda:0"``, a ``torch.device``); injected.
        config: the tracker settings (:class:`~tirdtrack.config.TrackConfig`, their one
            definition and documentation); default: its defaults.
        **settings: single ``TrackConfig`` fields over ``config`` (``lost_threshold=0.0``),
            merged and checked by :func:`~tirdtrack.config.resolve_track_config`.

    The network is used through its interface only (``models.TrackerNet``'s docstring; the
    ONNX backend offers the same): crop sizes and factors, ``stride``, ``feature_size``,
    ``dynamic_slot``, ``encode_template`` / ``update_template`` and ``search``, whose typed
    output ``decode(window)`` gives boxes and scores. The window (Hanning) and depth-window priors
    are the tracker's, handed to ``decode``; they act where the output has a score map
    (``has_score_map``: centre-head networks). ``update_interval`` applies to networks with a
    ``dynamic_slot``.
    """

    name = "net"

    def __init__(
        self,
        net: Any,
        encoding: InputEncoding,
        device: str | torch.device = "cpu",
        config: TrackConfig | None = None,
        **settings: Any,
    ) -> None:
        super().__init__()
        cfg = resolve_track_config(config, settings, where="net tracker")
        #: the resolved settings this tracker runs with
        self.config = cfg
        self.device = torch.device(device)
        self.net = net.to(self.device).eval()
        self.encoding = encoding
        #: network modality → the frame modality its image is read from
        self._sources = {m: cfg.rgb_source if m == "rgb" else m for m in net.modalities}
        self.modalities = tuple(dict.fromkeys(self._sources.values()))
        #: modalities the network can do without (trained with them dropped): a frame lacking
        #: one, or a depth frame without a single return, is tracked with that stream masked
        self._optional = frozenset(getattr(net, "optional_modalities", ()))
        self._absent_logged = False
        self.update_interval = cfg.update_interval
        self.update_threshold = cfg.update_threshold
        self.lost_threshold = cfg.lost_threshold
        self.widen_factor = cfg.widen_factor
        self.max_search_factor = float(max(cfg.max_search_factor, net.search_factor))
        self.clip_margin_px = cfg.clip_margin_px
        window_influence = cfg.window_influence
        side = int(net.feature_size)
        hann = torch.hann_window(side + 2, periodic=False, dtype=torch.float32)[1:-1]
        weights = (1.0 - window_influence) + window_influence * (hann[:, None] * hann[None, :])
        #: the Hanning motion prior over the search map's cells (None = off)
        use_window = cfg.window and window_influence > 0
        self._window = weights.to(self.device) if use_window else None
        self.depth_window_m = cfg.depth_window_m
        #: followed target depth (m, body centre) and frames since it was last confirmed
        self._target_depth: float | None = None
        self._depth_age = 0
        #: (frame index, box, localisation) of the last followed box, reused for the range
        self._loc_cache: tuple[int, np.ndarray, Localization] | None = None
        self._crops: tuple[CropParams | None, dict[str, np.ndarray]] = (None, {})
        self._state = np.zeros(4)
        self._cache: Any = None
        self._frame_id = 0
        self._lost = 0
        #: seconds spent inside the network on the last frame (for the overhead benchmark)
        self.last_net_time_s = 0.0
        self._present: dict[str, torch.Tensor] | None = None
        # --- long-term tracking (tirdtrack.track.redetect) ---
        self._longterm: LongTerm | None = None
        if cfg.redetect or cfg.distractor_memory or cfg.score_calibration:
            self._longterm = LongTerm(
                redetect=cfg.redetect,
                after=cfg.redetect_after,
                k=cfg.redetect_k,
                distractors=cfg.distractor_memory,
                calibration=PresenceCalibration(tuple(cfg.score_calibration)),
                accept=cfg.redetect_threshold,
            )

    def _absent(self, frame: Frame, frames: dict[str, np.ndarray | None]) -> set[str]:
        """The modalities this frame lacks, all optional (logged once per sequence).

        Raises:
            ValueError: the frame lacks a modality the network cannot do without.
        """
        missing = [m for m, v in frames.items() if v is None and m not in self._optional]
        if missing:
            raise ValueError(
                f"net tracker: frame {frame.index} lacks {missing}; the model needs "
                f"{list(m for m in self.modalities if m not in self._optional)}"
            )
        absent = {m for m, v in frames.items() if v is None}
        depth = frames.get("depth")
        if "depth" in self._optional and depth is not None and not np.any(depth > 0):
            absent.add("depth")  # a LiDAR dropout: not a single return in the frame
        if absent and not self._absent_logged:
            self._absent_logged = True
            name = self.meta.name if self.meta is not None else "sequence"
            log.warning(
                "%s: frame %d has no %s; tracking on without it (logged once per sequence)",
                name,
                frame.index,
                "/".join(sorted(absent)),
            )
        return absent

    def _inputs(
        self, frame: Frame, params: CropParams
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor | None]:
        frames = {m: frame.get(m) for m in self.modalities}
        absent = self._absent(frame, frames)
        if absent:
            shape = frames[self.modalities[0]].shape[:2]  # type: ignore[union-attr]
            frames = {
                m: np.zeros(shape, np.float32) if m in absent else v for m, v in frames.items()
            }
        #: per network modality, False where this frame lacks it (None: all present)
        self._present = (
            {
                m: torch.tensor([src not in absent], device=self.device)
                for m, src in self._sources.items()
            }
            if absent
            else None
        )
        images = {
            m: tir_as_rgb8(frames[src]) if m == "rgb" and src == "tir" else frames[src]
            for m, src in self._sources.items()
        }
        crops = crop_modalities(images, params)
        #: the last search crops, reused by the depth window (same geometry)
        self._crops = (params, crops)
        tir_enc = self.meta.tir if self.meta is not None else None
        tensors = {m: encode(m, crops[m], self.encoding, tir_enc).to(self.device) for m in images}
        width, height = self.image_size
        left, top, right, bottom = params.padding(width, height)
        mask = None
        if left or top or right or bottom:
            mask = torch.from_numpy(crop_mask(params, width, height))[None].to(self.device)
        return tensors, mask

    def _template(self, frame: Frame, box: np.ndarray) -> tuple[dict[str, torch.Tensor], Any]:
        params = crop_params(box, self.net.template_factor, self.net.template_size)
        return self._inputs(frame, params)

    @torch.inference_mode()
    def _initialize(self, frame: Frame, box_xywh: np.ndarray) -> None:
        self._absent_logged = False
        template, mask = self._template(frame, box_xywh)
        if self._present is not None:
            self._cache = self.net.encode_template(template, mask, self._present)
        else:
            self._cache = self.net.encode_template(template, mask)
        self._state = box_xywh.copy()
        self._frame_id = 0
        self._lost = 0
        self._target_depth, self._depth_age, self._loc_cache = None, 0, None
        if self.depth_window_m > 0:
            self._follow(frame, box_xywh)
        if self._longterm is not None:  # long-term
            self._longterm.reset(box_xywh, self._target_depth)

    @property
    def search_factor(self) -> float:
        """The current search factor (the model's, widened while the target is lost)."""
        return min(self.net.search_factor * self.widen_factor**self._lost, self.max_search_factor)

    def _search(self, frame: Frame, params: CropParams) -> tuple[np.ndarray, float, dict[str, Any]]:
        """One network search step on the crop ``params``: ``(box_cxcywh_norm, raw score, out)``."""
        search, mask = self._inputs(frame, params)
        t0 = time.perf_counter()
        if self._present is not None:
            out = self.net.search(self._cache, search, mask, present=self._present)
        else:
            out = self.net.search(self._cache, search, mask)
        net_s = time.perf_counter() - t0
        window = None
        if out.has_score_map:  # the priors act on a score map only
            window = self._window
            if self.depth_window_m > 0:
                weights = self._depth_weights(frame, params)
                if weights is not None:
                    window = weights if window is None else window * weights
        t0 = time.perf_counter()
        found = out.decode(window)
        box_norm = found.boxes_cxcywh_norm[0].detach().float().cpu().numpy()
        score = float(found.scores[0].cpu())
        self.last_net_time_s += net_s + time.perf_counter() - t0
        # the heat map for the long-term helper (distractor peaks), when the head has one
        maps = {"center_logits": out.center_logits} if out.has_score_map else {}
        return box_norm, score, maps

    @torch.inference_mode()
    def _track(self, frame: Frame) -> tuple[np.ndarray, float]:
        self._frame_id += 1
        width, height = self.image_size
        params = crop_params(self._state, self.search_factor, self.net.search_size)
        self.last_net_time_s = 0.0
        box_norm, score, out = self._search(frame, params)
        box = box_from_crop(box_norm.astype(np.float64), params)
        if not np.all(np.isfinite(box)) or not math.isfinite(score):
            # a diverged network must never leak NaN into results: treat as lost
            score, box = 0.0, self._state.copy()
        box = clip_box_margin(box, width, height, self._margin())
        lt = self._longterm
        # long-term: a confident box on a remembered distractor counts as lost
        held = score < self.lost_threshold or (lt is not None and lt.suspect(self, frame, box))
        # a low score means the box is probably on a distractor or background: moving the
        # state there would make the next crop lose the target for good, so hold it
        if held:
            self._lost += 1
            self._depth_age += 1
            found = None
            if lt is not None and lt.due(self._lost):  # long-term: re-detection
                found = lt.recover(self, frame, self._lost, params)
            if found is None:
                reported = min(score, self.lost_threshold)
                return self._state.copy(), self._report(reported)
            box, score = found
            out = {}
        elif lt is not None and lt.redetect:  # long-term: challenge an unsupported box
            found = lt.challenge(self, frame, box, score, params)
            if found is not None:
                box, score = found
                out = {}
        self._lost = 0
        self._state = box
        if self.depth_window_m > 0:
            self._follow(frame, box)
        if lt is not None:
            lt.confident(self, frame, box, self._target_depth)
        slot = self.net.dynamic_slot
        if (
            slot is not None
            and self.update_interval > 0
            and self._frame_id % self.update_interval == 0
            and score > self.update_threshold
            and (lt is None or not lt.ambiguous(out, box))
        ):
            # STARK-ST crops the new template around the clipped box it reports
            template, tmask = self._template(frame, box)
            present = self._present
            if present is not None:
                self._cache = self.net.update_template(self._cache, slot, template, tmask, present)
            else:
                self._cache = self.net.update_template(self._cache, slot, template, tmask)
        return box.copy(), self._report(score)

    def _report(self, score: float) -> float:
        """The reported presence: the raw score, through the calibration when one is set."""
        return score if self._longterm is None else self._longterm.calibration(score)

    def _follow(self, frame: Frame, box: np.ndarray) -> None:
        """Update the followed target depth from the chosen box when it agrees."""
        if frame.depth_m is None or self.camera is None:
            return
        loc = localize(box, frame.depth_m, self.camera, prior_depth_m=self._target_depth)
        self._loc_cache = (frame.index, box.copy(), loc)
        tol = self.depth_window_m + DEPTH_GROWTH_M * self._depth_age
        if loc.valid and (
            self._target_depth is None or abs(loc.depth_m - self._target_depth) <= tol
        ):
            self._target_depth, self._depth_age = loc.depth_m, 1
        else:
            self._depth_age += 1

    def _localize(self, frame: Frame, box: np.ndarray) -> Localization:
        # the reported range comes from the followed depth's mode, not the nearest one, so an
        # occluder passing in front of the target does not take over the follower's range
        cached = self._loc_cache
        if cached is not None and cached[0] == frame.index and np.array_equal(cached[1], box):
            return cached[2]
        assert frame.depth_m is not None and self.camera is not None
        return localize(box, frame.depth_m, self.camera, prior_depth_m=self._target_depth)

    def _depth_weights(self, frame: Frame, params: CropParams) -> torch.Tensor | None:
        """Per heat-map cell: ``floor + (1 - floor) * share of its depth at the target's``."""
        if frame.depth_m is None or self._target_depth is None:
            return None
        side, cell = int(self.net.feature_size), int(self.net.stride)
        last_params, crops = self._crops
        crop = crops.get("depth") if last_params == params else None
        if crop is None:  # a model without a depth stream: crop it here, as the stream would
            crop = crop_image(frame.depth_m, params, 0.0, "nearest")
        crop = crop[: side * cell, : side * cell]
        cells = crop.reshape(side, cell, side, cell)
        valid = cells > 0
        tol = self.depth_window_m + DEPTH_GROWTH_M * self._depth_age
        surface = self._target_depth - _BODY_HALF_DEPTH_M
        near = valid & (np.abs(cells - surface) <= tol)
        n_valid = valid.sum(axis=(1, 3))
        share = np.where(n_valid > 0, near.sum(axis=(1, 3)) / np.maximum(n_valid, 1), 1.0)
        weights = DEPTH_WINDOW_FLOOR + (1.0 - DEPTH_WINDOW_FLOOR) * share
        return torch.from_numpy(weights.astype(np.float32)).to(self.device)

    def _margin(self) -> float:
        # STARK's 10 px margin is meant for large images; never more than a quarter of a small
        # one, and never under 1 px: a zero-size state box could not be cropped around next frame
        return max(1.0, min(self.clip_margin_px, 0.25 * min(self.image_size)))
