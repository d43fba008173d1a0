"""Neutral calibration: the window's mean expression reads 0 afterwards, full expressions stay 1."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from magicmirror.tracking.neutral import MAX_REST, NeutralCalibration


def test_rest_becomes_zero_after_the_window_and_full_stays_one():
    cal = NeutralCalibration(window_ms=1000)
    rest = np.array([0.2, 0.0, 0.5])
    for t in range(0, 1000, 33):
        assert_allclose(cal.feed(t, rest), rest)  # passes through while collecting
    out = cal.feed(1000, rest)
    assert not cal.collecting
    assert_allclose(out, 0.0, atol=1e-12)
    assert_allclose(cal.feed(1033, np.array([1.0, 1.0, 1.0])), 1.0)
    # halfway between rest and full is 0.5; below rest clips to 0
    assert_allclose(cal.feed(1066, np.array([0.6, 0.5, 0.25])), [0.5, 0.5, 0.0])


def test_reset_recalibrates_and_keeps_the_old_rest_meanwhile():
    cal = NeutralCalibration(window_ms=100)
    for t in (0, 50, 100):
        cal.feed(t, np.array([0.4]))
    cal.reset()
    assert_allclose(cal.feed(200, np.array([0.7])), [0.5])  # old rest 0.4 while the new window runs
    cal.feed(300, np.array([0.1]))
    assert_allclose(cal.rest, [0.4])  # mean of 0.7 and 0.1
    assert_allclose(cal.feed(301, np.array([0.4])), [0.0], atol=1e-12)


def test_a_held_expression_is_capped_and_a_new_rig_size_starts_over():
    cal = NeutralCalibration(window_ms=0)
    cal.feed(0, np.array([1.0, 1.0]))
    assert_allclose(cal.rest, [MAX_REST, MAX_REST])
    assert_allclose(cal.feed(1, np.array([1.0, 0.975])), [1.0, 0.5])
    assert_allclose(cal.feed(2, np.array([0.3, 0.3, 0.3])), [0.3, 0.3, 0.3])  # other size: untouched
