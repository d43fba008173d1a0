"""Frame-dropping policy: latency wins over completeness.

The owner of a session reads every entry waiting on the session's input stream at once. Controls
are all applied, in order; of the frames only the newest is processed, and each older one is
skipped and counted. Frames the stream itself trimmed (its length is capped) never arrive;
they show up as gaps in the gateway's entry index and are counted too, so `dropped` is exactly
"frames the gateway accepted that got no result".
"""

from __future__ import annotations

from dataclasses import dataclass, field

from magicmirror.proto_gen import live_pb2 as pb


@dataclass
class Batch:
    """What to do with one read of the input stream: controls in order, then one frame or none."""

    controls: list[pb.LiveControl] = field(default_factory=list)
    frame: pb.BusInput | None = None
    skipped: int = 0  # frames in this read older than `frame`


def select_newest(entries: list[pb.BusInput]) -> Batch:
    """Entries in stream order -> the controls and the newest frame; older frames are skipped."""
    batch = Batch()
    for entry in entries:
        kind = entry.message.WhichOneof("msg")
        if kind == "control":
            batch.controls.append(entry.message.control)
        elif kind == "frame":
            if batch.frame is not None:
                batch.skipped += 1
            batch.frame = entry
    return batch


@dataclass
class DropCounter:
    """Counts accepted frames that got no result, from the gateway's gap-free entry index.

    `last_index` is the index of the last entry seen (frame or control); every index between it
    and the next processed frame that was not a control was a frame that was dropped.
    """

    last_index: int = 0
    dropped: int = 0

    def account(self, batch_indices: list[int], controls: int, processed: int) -> int:
        """Update from one read: the entry indices seen, how many were controls and frames
        processed (0 or 1). Returns the new total."""
        if not batch_indices:
            return self.dropped
        newest = max(batch_indices)
        if newest <= self.last_index:
            return self.dropped  # a re-read after takeover: nothing new
        arrived = newest - self.last_index  # entries the gateway accepted since the last read
        self.dropped += max(0, arrived - controls - processed)
        self.last_index = newest
        return self.dropped
