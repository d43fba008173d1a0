"""The frame-dropping policy: newest frame wins, every skipped or trimmed frame is counted."""

from __future__ import annotations

from magicmirror.live.dropping import DropCounter, select_newest
from magicmirror.proto_gen import live_pb2 as pb


def frame(index: int, seq: int) -> pb.BusInput:
    return pb.BusInput(index=index, message=pb.ClientMessage(frame=pb.LiveFrame(seq=seq)))


def control(index: int, strength: float) -> pb.BusInput:
    return pb.BusInput(index=index, message=pb.ClientMessage(control=pb.LiveControl(strength=strength)))


def test_newest_frame_wins_and_controls_keep_order():
    batch = select_newest([frame(1, 10), control(2, 0.5), frame(3, 11), control(4, 1.5), frame(5, 12)])
    assert batch.frame.message.frame.seq == 12
    assert batch.skipped == 2
    assert [c.strength for c in batch.controls] == [0.5, 1.5]


def test_empty_and_control_only_reads():
    assert select_newest([]).frame is None
    batch = select_newest([control(1, 1.0)])
    assert batch.frame is None and batch.skipped == 0 and len(batch.controls) == 1


def test_counter_counts_skipped_and_trimmed_frames():
    drops = DropCounter()
    assert drops.account([1], controls=0, processed=1) == 0
    # indices 2..4 were trimmed by the stream cap before we read; we see 5 and 6, process 6
    assert drops.account([5, 6], controls=0, processed=1) == 4
    # a read with a control and a frame, nothing lost
    assert drops.account([7, 8], controls=1, processed=1) == 4
    # a stale frame read and not processed
    assert drops.account([9], controls=0, processed=0) == 5


def test_counter_ignores_entries_already_seen():
    drops = DropCounter(last_index=10, dropped=3)  # checkpoint of a previous owner
    assert drops.account([9, 10], controls=0, processed=1) == 3
    assert drops.account([12], controls=0, processed=1) == 4
