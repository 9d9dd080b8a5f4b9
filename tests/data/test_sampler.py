"""Pair sampler: gap, visibility, negatives, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.data import PairSampler, sample_rng, synthetic_sequence


def test_positives_are_visible_and_within_gap() -> None:
    seq = synthetic_sequence(n_frames=60, absent=tuple(range(20, 30)))
    sampler = PairSampler([[seq]], max_gap=5, num_templates=2)
    for i in range(300):
        s = sampler.sample(sample_rng(0, 0, i))
        assert s.label == 1.0
        frames = (*s.templates, s.search_frame)
        assert all(not seq.absent[f] for f in frames)
        assert abs(s.templates[0] - s.search_frame) <= 5
        assert abs(s.templates[1] - s.search_frame) <= 5
        assert s.templates[0] != s.search_frame
        np.testing.assert_array_equal(s.search_box_xywh, seq.gt_xywh[s.search_frame])


def test_negatives_use_absent_frames_or_other_sequences() -> None:
    with_absent = synthetic_sequence("a", n_frames=30, absent=(3, 4, 5), seed=1)
    sampler = PairSampler([[with_absent]], negative_prob=1.0)
    s = sampler.sample(sample_rng(0, 0, 0))
    assert s.label == 0.0 and s.search_frame in (3, 4, 5)
    w, h = with_absent.meta.width, with_absent.meta.height
    # STARK's centre box: W/8 x H/8 at the image centre
    np.testing.assert_allclose(s.search_box_xywh, [w * 7 / 16, h * 7 / 16, w / 8, h / 8])
    b = synthetic_sequence("b", n_frames=30, seed=2)
    c = synthetic_sequence("c", n_frames=30, seed=3)
    sampler = PairSampler([[b, c]], negative_prob=1.0)
    for i in range(50):
        s = sampler.sample(sample_rng(0, 0, i))
        assert s.label == 0.0 and s.search_sequence != s.sequence
    with pytest.raises(ValueError, match="second sequence"):
        PairSampler([[b]], negative_prob=1.0).sample(sample_rng(0, 0, 0))


def test_dataset_weights_and_determinism() -> None:
    d1 = [synthetic_sequence("x", seed=4)]
    d2 = [synthetic_sequence("y", seed=5)]
    sampler = PairSampler([d1, d2], weights=[3.0, 1.0])
    picks = [sampler.sample(sample_rng(1, 0, i)).dataset for i in range(4000)]
    assert np.mean(np.asarray(picks) == 0) == pytest.approx(0.75, abs=0.03)
    assert sampler.sample(sample_rng(1, 2, 3)) == sampler.sample(sample_rng(1, 2, 3))
    assert sampler.sample(sample_rng(1, 2, 3)) != sampler.sample(sample_rng(1, 3, 3))


def test_ineligible_sequences_rejected() -> None:
    empty = synthetic_sequence(n_frames=5, absent=(0, 1, 2, 3))
    with pytest.raises(ValueError, match="visible frames"):
        PairSampler([[empty]], min_visible=2)
    with pytest.raises(ValueError, match="weight"):
        PairSampler([[synthetic_sequence()]], weights=[0.0])


def test_one_frame_sequences_pair_with_themselves() -> None:
    # an object of a still image (COCO / HIT-UAV) is its own template and search frame
    import numpy as _np

    from tirdtrack.core.sequence import Sequence as _Seq
    from tirdtrack.core.sequence import SequenceMeta as _Meta

    still = _Seq(_Meta("still", 1, 32, 32), _np.array([[4.0, 4.0, 8.0, 8.0]]), {})
    other = _Seq(_Meta("other", 1, 32, 32), _np.array([[10.0, 4.0, 8.0, 8.0]]), {})
    sampler = PairSampler([[still, other]], negative_prob=0.0)
    rng = _np.random.default_rng(0)
    for _ in range(20):
        spec = sampler.sample(rng)
        assert spec.templates == (0,) and spec.search_frame == 0
        assert spec.search_sequence == spec.sequence
    # a multi-frame sequence with a single visible frame is still refused
    short = _Seq(_Meta("short", 2, 32, 32), _np.array([[4.0, 4.0, 8.0, 8.0], [_np.nan] * 4]), {})
    with pytest.raises(ValueError, match="visible"):
        PairSampler([[short]])


def _with_others(seq, others):  # type: ignore[no-untyped-def]
    from tirdtrack.core.sequence import Sequence

    return Sequence(
        seq.meta,
        seq.gt_xywh,
        {m: seq._loaders[m] for m in seq.modalities},
        per_frame={"others_xywh": others},
    )


def test_distractor_pairs_centre_between_the_two_people() -> None:
    base = synthetic_sequence("d", n_frames=20, seed=6)
    gt = base.gt_xywh
    others = np.full((20, 2, 4), np.nan)
    # frames 0-9: one person 10 px right of the target (within reach 1.5 * sqrt(w h)), one far
    # away; frames 10-19: only the far one
    others[:10, 0] = np.add(gt[:10], [10.0, 0, 0, 0])
    others[:, 1] = np.add(gt, [500.0, 0, 0, 0])
    assert np.all(1.5 * np.sqrt(gt[:, 2] * gt[:, 3]) >= 10.0)
    seq = _with_others(base, others)
    sampler = PairSampler([[seq]], max_gap=30, distractor_prob=1.0)
    n_near = 0
    for i in range(200):
        s = sampler.sample(sample_rng(0, 0, i))
        assert s.label == 1.0
        t = gt[s.search_frame]
        box = np.asarray(s.search_box_xywh)
        np.testing.assert_array_equal(box[2:], t[2:])  # the target's size
        if s.search_frame < 10 and box[0] != t[0]:
            # centred between the target and the near person (10 px right), never the far one
            assert t[0] < box[0] <= t[0] + 10.0 and box[1] == t[1]
            n_near += 1
        elif s.search_frame >= 10:  # nobody within reach: an ordinary pair
            np.testing.assert_array_equal(box, t)
    assert 50 < n_near < 150
    # off (the default): the same draws as a sampler of a sequence without the list
    plain = PairSampler([[base]], max_gap=30)
    listed = PairSampler([[seq]], max_gap=30)
    for i in range(50):
        assert plain.sample(sample_rng(0, 0, i)) == listed.sample(sample_rng(0, 0, i))
    with pytest.raises(ValueError, match="others_xywh must be"):
        PairSampler([[_with_others(base, np.zeros((20, 4)))]])


def test_distractor_prob_without_listed_people_warns(caplog) -> None:  # type: ignore[no-untyped-def]
    seq = synthetic_sequence("plain", n_frames=10, seed=7)
    with caplog.at_level("WARNING", logger="tirdtrack.data.sampler"):
        PairSampler([[seq]], distractor_prob=0.5)
    assert "lists other people" in caplog.text and "plain" in caplog.text
