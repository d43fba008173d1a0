"""The storage layout, spelled once: where each kind of artifact lives under the storage root
(services.platform.storage keys, slash-separated).

  avatars/<avatar_id>/   an avatar's published folder (avatar.json, GLBs, textures, blendshapes.npz)
  jobs/<job_id>/         a job's published results (a video job's take, animated rig, preview)
  uploads/<job_id>/      a job's uploaded inputs (photos, reference, video), deleted once it succeeds
"""

from __future__ import annotations


def avatar_prefix(avatar_id: str) -> str:
    return f"avatars/{avatar_id}"


def avatar_file(avatar_id: str, name: str) -> str:
    return f"{avatar_prefix(avatar_id)}/{name}"


def job_prefix(job_id: str) -> str:
    return f"jobs/{job_id}"


def upload_prefix(job_id: str) -> str:
    return f"uploads/{job_id}"
