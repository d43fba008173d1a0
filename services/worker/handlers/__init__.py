"""Job kinds the worker runs, by name."""

from __future__ import annotations

from services.worker.context import Handler
from services.worker.handlers.avatar_build import AvatarBuildHandler
from services.worker.handlers.canary import CanaryHandler
from services.worker.handlers.video import VideoHandler


def handlers() -> dict[str, Handler]:
    found: list[Handler] = [CanaryHandler(), AvatarBuildHandler(), VideoHandler()]
    return {h.kind: h for h in found}
