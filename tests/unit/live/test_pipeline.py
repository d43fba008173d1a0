"""One session's pipeline on real pieces: builtin avatar, LiteRT landmarker, the tracker."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from magicmirror.facemodel.arkit import APPLE_NAMES, ArkitMap
from magicmirror.live.pipeline import FailureCap, SessionFailed, TrackingPipeline
from magicmirror.live.wire import decode_vertices
from magicmirror.proto_gen import live_pb2 as pb
from magicmirror.settings import get_settings


@pytest.fixture(scope="module")
def pipeline_parts():
    from magicmirror.facemodel.library import builtin_blendshapes
    from magicmirror.perception import VideoFaceTracker, create_landmarker
    from magicmirror.tracking.tracker import Tracker

    try:
        landmarker = create_landmarker(get_settings().model_dir, threads=1)
    except Exception as exc:  # model files not fetched
        pytest.skip(f"perception models unavailable: {exc}")
    model = builtin_blendshapes()
    return model, lambda: VideoFaceTracker(landmarker, max_faces=1), Tracker(model)


def entry(index: int, seq: int, image: np.ndarray, age_ms: float = 0.0, **frame) -> bytes:
    jpeg = cv2.imencode(".jpg", image[:, :, ::-1])[1].tobytes()
    f = pb.LiveFrame(seq=seq, image=jpeg, width=image.shape[1], height=image.shape[0], **frame)
    return pb.BusInput(index=index, received_ts_ms=time.time() * 1000 - age_ms,
                       message=pb.ClientMessage(frame=f)).SerializeToString()


def control(index: int, mode: int, strength: float) -> bytes:
    return pb.BusInput(index=index, received_ts_ms=time.time() * 1000, message=pb.ClientMessage(
        control=pb.LiveControl(mode=mode, strength=strength))).SerializeToString()


def make(parts, **kw) -> TrackingPipeline:
    model, follower, tracker = parts
    return TrackingPipeline(model, follower(), tracker, None, pb.VERTEX_FLOAT32, **kw)


def test_newest_frame_is_tracked_and_older_ones_counted(pipeline_parts, astronaut):
    p = make(pipeline_parts)
    outputs = p.handle([entry(1, 10, astronaut), control(2, pb.MODE_REGULAR, 0.5), entry(3, 11, astronaut)])
    assert len(outputs) == 1 and outputs[0][0] == "out"
    result = pb.ServerMessage.FromString(outputs[0][1]).result
    assert result.seq == 11 and result.dropped == 1 and not result.lost
    assert result.mode == pb.MODE_REGULAR and result.strength == pytest.approx(0.5)
    v = decode_vertices(result.vertices, result.vertex_encoding)
    model = pipeline_parts[0]
    assert len(result.weights) == 52  # Apple's, whatever the rig's names; the split pairs merged by mean
    apple = np.array(result.weights)
    rig_weights = ArkitMap.of(model.names).weights_from_apple(apple).astype(np.float32)
    # A rig pair Apple names once (cheekPuff_L/_R) comes back as its mean: each side can differ
    # from it by at most min(mean, 1 - mean), moving vertices by at most that times its delta.
    split = 0.0
    for j, name in enumerate(APPLE_NAMES):
        if name not in model.names and f"{name}_L" in model.names:
            sides = [model.names.index(f"{name}_{s}") for s in "LR"]
            split += min(apple[j], 1 - apple[j]) * sum(np.abs(model.deltas[i]).max() for i in sides)
    assert np.abs(v - model.evaluate(rig_weights)).max() <= 0.01 + split
    assert p.checkpoint() == {"last_index": 3, "dropped": 1, "mode": pb.MODE_REGULAR, "strength": 0.5,
                              "shape_style": -1.0}


def test_stale_frames_are_dropped_not_processed(pipeline_parts, astronaut):
    p = make(pipeline_parts, max_age_ms=100)
    assert p.handle([entry(1, 1, astronaut, age_ms=500)]) == []
    assert p.drops.dropped == 1


def test_entries_a_previous_owner_handled_are_skipped(pipeline_parts, astronaut):
    p = make(pipeline_parts, checkpoint={"last_index": 5, "dropped": 2})
    assert p.handle([entry(4, 4, astronaut), entry(5, 5, astronaut)]) == []
    out = p.handle([entry(7, 7, astronaut)])
    assert pb.ServerMessage.FromString(out[0][1]).result.dropped == 3  # index 6 never arrived


def test_no_face_is_lost_and_bad_image_is_an_error(pipeline_parts, astronaut):
    p = make(pipeline_parts)
    blank = np.full((240, 320, 3), 127, np.uint8)
    result = pb.ServerMessage.FromString(p.handle([entry(1, 1, blank)])[0][1]).result
    assert result.lost and not result.vertices and not result.weights
    bad = pb.BusInput(index=2, received_ts_ms=time.time() * 1000, message=pb.ClientMessage(
        frame=pb.LiveFrame(seq=2, image=b"\xff\xd8\xff garbage", width=10, height=10)))
    error = pb.ServerMessage.FromString(p.handle([bad.SerializeToString()])[0][1]).error
    assert error.code == pb.Error.BAD_IMAGE and error.seq == 2 and not error.fatal


def test_failure_cap_ends_after_the_limit():
    cap = FailureCap(limit=3)
    cap.failed("x")
    cap.ok()
    cap.failed("x")
    cap.failed("x")
    with pytest.raises(SessionFailed, match="3 frames in a row"):
        cap.failed("last reason")


def test_translation_pipeline_keeps_newest_and_reencodes():
    from magicmirror.live.pipeline import TranslationPipeline

    styles = []

    def widen(v: np.ndarray, strength: float, shape_style: str) -> np.ndarray:  # a known map, to check the plumbing
        styles.append(shape_style)
        return v * np.float32(1 + strength)

    regular = np.arange(12, dtype=np.float32).reshape(4, 3)

    def tracked(seq: int, mode: int, age_ms: float = 0.0) -> bytes:
        result = pb.LiveResult(seq=seq, vertices=regular.astype("<f4").tobytes(),
                               vertex_encoding=pb.VERTEX_FLOAT32, dropped=2)
        return pb.BusTracked(result=result, received_ts_ms=time.time() * 1000 - age_ms, mode=mode,
                             strength=0.5, shape_style="wide_face").SerializeToString()

    p = TranslationPipeline(widen, pb.VERTEX_FLOAT16)
    (stream_name, payload), = p.handle([tracked(1, pb.MODE_CARICATURE), tracked(2, pb.MODE_CARICATURE)])
    result = pb.ServerMessage.FromString(payload).result
    assert stream_name == "out" and result.seq == 2 and result.mode == pb.MODE_CARICATURE
    assert result.dropped == 3  # tracking's 2 plus the one translation skipped
    assert np.allclose(decode_vertices(result.vertices, result.vertex_encoding), regular * 1.5, atol=1e-2)
    assert styles == ["wide_face"]
    regular_out = pb.ServerMessage.FromString(p.handle([tracked(3, pb.MODE_REGULAR)])[0][1]).result
    assert regular_out.mode != pb.MODE_CARICATURE
    assert np.allclose(decode_vertices(regular_out.vertices, regular_out.vertex_encoding), regular, atol=1e-2)
    assert p.handle([tracked(4, pb.MODE_CARICATURE, age_ms=1000)]) == []


def test_shape_style_control_and_checkpoint():
    from magicmirror.live.pipeline import Controls

    c = Controls()
    c.apply(pb.LiveControl(strength=1.5, shape_style="long_face"))
    assert (c.shape_style, c.strength) == ("long_face", 1.5)
    c.apply(pb.LiveControl(strength=1.0))  # "" keeps the style
    assert c.shape_style == "long_face"
    assert Controls.from_checkpoint(c.checkpoint()) == c  # a new owner continues in the same style
    assert Controls.from_checkpoint({"strength": 1.0}).shape_style == ""


def test_the_live_translator_switches_shape_style_mid_session():
    from magicmirror.facemodel.library import builtin_blendshapes
    from services.common.settings import LiveServiceSettings
    from services.tracking.main import make_translator

    model = builtin_blendshapes()
    translate = make_translator(model, LiveServiceSettings(threads=1))
    frame = model.evaluate(np.zeros(len(model.names), np.float32))
    classic = translate(frame, 1.0, "")
    np.testing.assert_allclose(translate(frame, 1.0, "classic"), classic, atol=1e-5)  # "" is the default
    wide = translate(frame, 1.0, "wide_face")
    assert np.ptp(wide[:, 0]) > np.ptp(classic[:, 0]) + 0.2  # cm: the next frame is in the new style
    np.testing.assert_allclose(translate(frame, 0.0, "wide_face"), frame, atol=1e-5)


def test_a_calibrate_control_restarts_the_drivers_calibration_window(pipeline_parts, astronaut):
    p = make(pipeline_parts)
    p.handle([entry(1, 1, astronaut)])
    p.driver._collecting = False  # as after the first second's fit
    ask = pb.BusInput(index=2, received_ts_ms=time.time() * 1000, message=pb.ClientMessage(
        control=pb.LiveControl(mode=pb.MODE_REGULAR, strength=1.0, calibrate=True))).SerializeToString()
    outputs = p.handle([ask, entry(3, 2, astronaut)])
    assert len(outputs) == 1 and not pb.ServerMessage.FromString(outputs[0][1]).result.lost
    assert p.driver._collecting and not p.controls.calibrate  # asked once, started once


def test_decode_at_half_size_for_jpeg_only(astronaut):
    from magicmirror.live import steps

    odd = astronaut[:301, :255]
    jpeg = pb.LiveFrame(seq=1, image=cv2.imencode(".jpg", odd[:, :, ::-1])[1].tobytes(), width=255, height=301)
    webp = pb.LiveFrame(seq=2, image=cv2.imencode(".webp", odd[:, :, ::-1])[1].tobytes(), width=255, height=301)
    half = steps.decode_frame(jpeg, 10**6, reduction=2)
    assert half.shape == (151, 128, 3)
    full = steps.decode_frame(jpeg, 10**6)
    pairs = cv2.resize(full[:300, :254], (127, 150), interpolation=cv2.INTER_AREA)  # the even part: 2x2 blocks
    assert np.abs(pairs.astype(int) - half[:150, :127]).mean() < 3
    assert steps.decode_frame(webp, 10**6, reduction=2).shape == (301, 255, 3)


def test_a_big_face_is_decoded_at_half_size_with_the_same_result(pipeline_parts, astronaut):
    """The 1536-px astronaut (perception's half-size test): from the second frame on the pipeline
    decodes at half size, and its weights are within 0.1 of a full-size pipeline's."""
    big = cv2.resize(astronaut, (1536, 1536), interpolation=cv2.INTER_CUBIC)
    half, full = make(pipeline_parts), make(pipeline_parts)
    full.face_tracker.reduction = lambda: 1
    results = {}
    for name, p in (("half", half), ("full", full)):
        for i in range(1, 4):
            results[name] = pb.ServerMessage.FromString(p.handle([entry(i, i, big)])[0][1]).result
    assert half.face_tracker.reduction() == 2
    np.testing.assert_allclose(results["half"].weights, results["full"].weights, atol=0.1)
    np.testing.assert_allclose(results["half"].translation, results["full"].translation, rtol=0.01)


def test_a_client_following_max_downscale_gets_the_full_size_result(pipeline_parts, astronaut):
    """Results offer a big face a smaller next frame; sent at that size (with the camera frame's
    size), the weights are within 0.1 and the head's position within 1 % of full-size frames'."""
    big = cv2.resize(astronaut, (1536, 1536), interpolation=cv2.INTER_CUBIC)
    first = pb.ServerMessage.FromString(make(pipeline_parts).handle([entry(1, 1, big)])[0][1]).result
    assert first.max_downscale >= 1.5
    follower, full = make(pipeline_parts), make(pipeline_parts)
    factor, results = 1.0, {}
    for i in range(1, 4):
        results["full"] = pb.ServerMessage.FromString(full.handle([entry(i, i, big)])[0][1]).result
        side = round(1536 / factor)
        small = cv2.resize(big, (side, side), interpolation=cv2.INTER_AREA)
        frame = {"frame_width": 1536, "frame_height": 1536} if factor > 1 else {}
        out = pb.ServerMessage.FromString(follower.handle([entry(i, i, small, **frame)])[0][1]).result
        factor, results["follower"] = out.max_downscale, out
    assert factor >= 1.5 and not results["follower"].lost
    np.testing.assert_allclose(results["follower"].weights, results["full"].weights, atol=0.1)
    np.testing.assert_allclose(results["follower"].translation, results["full"].translation, rtol=0.01)


def test_no_face_offers_no_downscale(pipeline_parts):
    out = pb.ServerMessage.FromString(make(pipeline_parts).handle(
        [entry(1, 1, np.full((240, 320, 3), 90, np.uint8))])[0][1]).result
    assert out.lost and out.max_downscale == 1.0
