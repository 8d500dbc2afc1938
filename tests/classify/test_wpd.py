"""Tests of classify._wpd: wavelet-packet node statistics."""

from __future__ import annotations

import numpy as np
import pytest
import pywt

from classify import ClassificationError, wpd_features
from classify._wpd import wpd_min_length, wpd_node_paths

STATS = {
    "std": lambda d: np.std(d, ddof=1),
    "energy": lambda d: np.sum(d * d),
    "rms": lambda d: np.sqrt(np.mean(d * d)),
}


def _reference(x: np.ndarray, wavelet: str, level: int, stat: str, mode: str) -> np.ndarray:
    """A direct per-window, per-axis pywt.WaveletPacket loop."""
    W, _, A = x.shape
    n = 2**level
    out = np.empty((W, A * n))
    for i in range(W):
        for c in range(A):
            wp = pywt.WaveletPacket(x[i, :, c], wavelet, mode=mode, maxlevel=level)
            nodes = wp.get_level(level, order="freq")
            out[i, c * n : (c + 1) * n] = [STATS[stat](node.data) for node in nodes]
    return out


@pytest.mark.parametrize("stat", sorted(STATS))
@pytest.mark.parametrize(
    ("wavelet", "level", "mode", "L"),
    [("db4", 3, "symmetric", 200), ("sym5", 2, "periodization", 117), ("haar", 4, "zero", 64)],
)
def test_matches_wavelet_packet_loop_exactly(stat, wavelet, level, mode, L):
    x = np.random.default_rng(7).standard_normal((6, L, 3))
    got = wpd_features(x, wavelet=wavelet, level=level, stat=stat, mode=mode)
    np.testing.assert_array_equal(got, _reference(x, wavelet, level, stat, mode))


def test_shapes_follow_input():
    x = np.random.default_rng(0).standard_normal((4, 200, 3))
    assert wpd_features(x).shape == (4, 24)
    np.testing.assert_array_equal(wpd_features(x[1]), wpd_features(x)[1])
    np.testing.assert_array_equal(wpd_features(x[1, :, 2]), wpd_features(x)[1, 16:])


def test_node_paths_are_pywt_frequency_order():
    wp = pywt.WaveletPacket(np.zeros(256), "db4", maxlevel=4)
    for level in (1, 2, 3, 4):
        assert wpd_node_paths(level) == [n.path for n in wp.get_level(level, order="freq")]


@pytest.mark.parametrize("k", range(8))
def test_pure_tone_lands_in_its_band(k):
    # level 3 at fs = 200 Hz: node k covers [12.5 k, 12.5 (k + 1)] Hz; tone at the centre
    fs, L = 200.0, 200
    t = np.arange(L) / fs
    f = (k + 0.5) * fs / 2 / 8
    x = np.sin(2 * np.pi * f * t + 0.3)
    feats = wpd_features(x, stat="energy")
    assert int(np.argmax(feats)) == k
    # the band holds most of the energy (db4 leaks into neighbours, not further)
    assert feats[k] > 0.5 * feats.sum()


def test_min_length_is_reported_and_enforced():
    assert wpd_min_length("db4", 3) == 56
    assert wpd_min_length("haar", 2) == 4
    wpd_features(np.ones((1, 56, 1)) + np.arange(56)[None, :, None])
    with pytest.raises(ClassificationError, match="at least 56 samples"):
        wpd_features(np.ones((2, 55, 3)))


def test_nan_names_its_position():
    x = np.random.default_rng(1).standard_normal((3, 200, 3))
    x[2, 17, 1] = np.nan
    with pytest.raises(ClassificationError, match="window 2, sample 17, axis 1"):
        wpd_features(x)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"wavelet": "nope"}, "pywt.wavelist"),
        ({"stat": "mean"}, r"\['energy', 'rms', 'std'\]"),
        ({"mode": "mirror"}, "parameter 'mode'"),
        ({"level": 0}, "parameter 'level'"),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(ClassificationError, match=match):
        wpd_features(np.zeros((1, 200, 1)), **kwargs)


def test_bad_shape():
    with pytest.raises(ClassificationError, match=r"shape \(W, L, a\)"):
        wpd_features(np.zeros((1, 2, 200, 3)))
