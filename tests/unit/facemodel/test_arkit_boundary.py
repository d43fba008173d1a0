"""Apple's 52 at the export boundary: the set, the order, and the one map between it and ours."""

import numpy as np
import pytest

from magicmirror.facemodel.arkit import APPLE_NAMES, NAMES, ArkitMap, is_apple, to_apple


def test_apple_set_is_exactly_52_with_the_single_shapes_and_apple_spellings():
    assert len(APPLE_NAMES) == 52 and len(set(APPLE_NAMES)) == 52
    assert {"browInnerUp", "cheekPuff", "tongueOut", "eyeBlinkLeft", "mouthSmileRight"} <= set(APPLE_NAMES)
    assert not any("_" in n for n in APPLE_NAMES)
    assert APPLE_NAMES[:2] == ("eyeBlinkLeft", "eyeLookDownLeft") and APPLE_NAMES[-1] == "tongueOut"
    # every internal name has its Apple counterpart; only tongueOut has no internal shape
    assert set(APPLE_NAMES) - {to_apple(n) for n in NAMES} == {"tongueOut"}
    assert is_apple(APPLE_NAMES) and not is_apple(NAMES)


def test_weights_merge_split_pairs_by_mean_and_come_back_to_both_halves():
    arkit = ArkitMap.of(NAMES)
    w = np.zeros(len(NAMES))
    w[NAMES.index("browInnerUp_L")], w[NAMES.index("browInnerUp_R")] = 0.2, 0.6
    w[NAMES.index("eyeBlink_L")] = 0.9
    apple = arkit.weights_to_apple(w)
    assert apple.shape == (52,)
    assert apple[APPLE_NAMES.index("browInnerUp")] == pytest.approx(0.4)
    assert apple[APPLE_NAMES.index("eyeBlinkLeft")] == pytest.approx(0.9)
    assert apple[APPLE_NAMES.index("tongueOut")] == 0.0
    back = arkit.weights_from_apple(apple)
    assert back[NAMES.index("browInnerUp_L")] == back[NAMES.index("browInnerUp_R")] == pytest.approx(0.4)
    # Apple -> ours -> Apple is exact (a merged value goes to both halves, whose mean is itself)
    rng = np.random.default_rng(0)
    a = rng.uniform(size=(7, 52))
    a[:, APPLE_NAMES.index("tongueOut")] = 0
    np.testing.assert_allclose(arkit.weights_to_apple(arkit.weights_from_apple(a)), a, atol=1e-12)


def test_deltas_sum_split_pairs_so_the_merged_target_is_the_whole_shape():
    arkit = ArkitMap.of(NAMES)
    rng = np.random.default_rng(1)
    deltas = rng.normal(size=(len(NAMES), 5, 3)).astype(np.float32)
    apple = arkit.deltas_to_apple(deltas)
    assert apple.shape == (52, 5, 3) and apple.dtype == np.float32
    whole = deltas[NAMES.index("cheekPuff_L")] + deltas[NAMES.index("cheekPuff_R")]
    np.testing.assert_allclose(apple[APPLE_NAMES.index("cheekPuff")], whole, atol=1e-6)
    np.testing.assert_array_equal(
        apple[APPLE_NAMES.index("tongueOut")], 0
    )  # bit-exact: a rig without the shape gets a zero target
    # a face driven by Apple weights looks the same through either rig
    w = rng.uniform(size=52)
    w[APPLE_NAMES.index("tongueOut")] = 0
    np.testing.assert_allclose(np.einsum("k,knc->nc", w, apple),
                               np.einsum("k,knc->nc", arkit.weights_from_apple(w), deltas), atol=1e-5)


def test_unknown_or_repeated_names_are_refused():
    with pytest.raises(ValueError, match="notAShape"):
        ArkitMap.of(("jawOpen", "notAShape"))
    with pytest.raises(ValueError, match="repeat"):
        ArkitMap.of(("jawOpen", "jawOpen"))
