"""Serving a stored artifact (an avatar's or a job's) as a file download, with 404s that say why."""

from __future__ import annotations

from fastapi.responses import FileResponse

from services.gateway.deps import Services
from services.gateway.errors import NotFound

MEDIA_TYPES = {".glb": "model/gltf-binary", ".vrm": "model/gltf-binary", ".png": "image/png", ".jpg": "image/jpeg",
               ".json": "application/json", ".obj": "text/plain", ".mtl": "text/plain",
               ".csv": "text/csv", ".mp4": "video/mp4", ".npz": "application/octet-stream"}


def asset_response(services: Services, owner: str, assets: list[str], state: object, prefix: str,
                   name: str) -> FileResponse:
    """`owner` names the avatar or job in messages; `assets` are the names it published under `prefix`."""
    if name not in assets:
        hint = f"one of {', '.join(assets)}" if assets else f"none yet (state {state})"
        raise NotFound(f"{owner} has no asset {name!r}: {hint}")
    path = services.storage.local_path(f"{prefix}/{name}")
    if path is None:
        raise NotFound(f"asset {name!r} of {owner} is missing from storage")
    return FileResponse(path, media_type=MEDIA_TYPES.get(path.suffix.lower(), "application/octet-stream"),
                        filename=name)
