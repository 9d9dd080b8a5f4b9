"""The real-vs-simulated probe: crops, features, the classifier and its grouped scoring."""

from __future__ import annotations

import numpy as np

from tirdtrack.sim.realism import (
    CROP_H,
    CROP_W,
    CropSet,
    balanced_accuracy,
    features,
    fit_logistic,
    person_crop,
    predict,
    run_probe,
)


def test_balanced_accuracy_hand_values() -> None:
    y = np.array([1, 1, 1, 1, 0, 0])
    pred = np.array([True, True, True, False, True, False])
    # TPR 3/4, TNR 1/2 -> 0.625 (plain accuracy would be 4/6).
    assert balanced_accuracy(y, pred) == 0.625


def test_person_crop_is_standardised_and_fixed_size() -> None:
    img = np.zeros((100, 100), np.uint8)
    img[30:70, 45:55] = 200
    c = person_crop(img, np.array([45.0, 30.0, 10.0, 40.0]))
    assert c.shape == (CROP_H, CROP_W)
    assert abs(float(c.mean())) < 1e-4
    # Box 40 px high -> crop 48 px high, 24 wide: the bright bar is the centre 10/24 columns.
    assert c[16, 8] > 0 > c[16, 0]
    # Boxes below the minimum height are skipped; boxes over the border are padded.
    assert person_crop(img, np.array([0.0, 0.0, 5.0, 8.0])) is None
    assert person_crop(img, np.array([-5.0, 80.0, 10.0, 40.0])).shape == (CROP_H, CROP_W)


def test_features_gradient_histogram_of_a_vertical_edge() -> None:
    crops = np.zeros((1, CROP_H, CROP_W), np.float32)
    crops[0, :, 8:] = 1.0
    f = features(crops)
    assert f.shape == (1, CROP_H * CROP_W + 64)
    hog = f[0, CROP_H * CROP_W :].reshape(4, 2, 8)
    # A vertical edge has horizontal gradients: orientation bin 0 only, in every cell.
    assert np.all(hog[..., 1:] == 0) and np.all(hog[..., 0] > 0)
    assert abs(np.linalg.norm(hog) - 1.0) < 1e-4


def test_logistic_separates_and_probe_scores() -> None:
    rng = np.random.default_rng(0)
    X = rng.standard_normal((200, 5))
    y = (X[:, 0] + 0.1 * X[:, 1] > 0).astype(float)
    w = fit_logistic(X, y, lam=0.1)
    assert balanced_accuracy(y, predict(w, X)) > 0.95

    def cropset(name: str, n_groups: int, bright: float) -> CropSet:
        cs = CropSet(name)
        for g in range(n_groups):
            for _ in range(20):
                c = rng.standard_normal((CROP_H, CROP_W)).astype(np.float32)
                c[:, 6:10] += bright
                cs.crops.append(c)
                cs.groups.append(str(g))
        return cs

    # Same distribution: the probe cannot tell (near 0.5); a stripe it can (near 1).
    same = run_probe([cropset("a", 4, 0.0), cropset("b", 4, 0.0)], cropset("sim", 10, 0.0))
    assert all(abs(v - 0.5) < 0.2 for v in same.values())
    diff = run_probe([cropset("a", 4, 3.0), cropset("b", 4, 3.0)], cropset("sim", 10, 0.0))
    assert diff["pooled"] > 0.95 and diff["held_out:a"] > 0.95
