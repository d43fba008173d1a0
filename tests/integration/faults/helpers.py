"""What the fault tests share: uploading a small photo set, reading a job's record and events,
CPU time of a process, and the check that a data folder holds nothing a crash left behind."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

PHOTO_SET = "multiview/facegeo_S3_man_phone"  # six 256x256 views: the quickest real build


def small_photos(faces_dir: Path) -> list[Path]:
    import pytest

    photos = sorted((faces_dir / PHOTO_SET).glob("*.png"))
    if len(photos) < 2:
        pytest.skip(f"{PHOTO_SET} photos not found")
    return photos


def upload_avatar(client, photos: list[Path], **options) -> dict:
    """POST /v1/avatars with `photos`; the {avatar_id, job_id} reply."""
    files = [("photos", (p.name, p.read_bytes(), "image/png")) for p in photos]
    data = {"style": "none", "face_model": "builtin", "texture_size": "256", **options}
    reply = client.post("/v1/avatars", files=files, data=data)
    assert reply.status_code == 202, reply.text
    return reply.json()


def job_fields(stack, job_id: str) -> dict:
    return stack.r.hgetall(f"mm:job:{job_id}")


def job_events(stack, job_id: str) -> list[dict]:
    return [json.loads(f["data"]) for _, f in stack.r.xrange(f"mm:job:{job_id}:events")]


def wait_state(stack, job_id: str, states: set[str], timeout_s: float = 120.0) -> dict:
    deadline = time.monotonic() + timeout_s
    fields: dict = {}
    while time.monotonic() < deadline:
        fields = job_fields(stack, job_id)
        if fields.get("state") in states:
            return fields
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not in {states} after {timeout_s} s: {fields}\n{stack.logs()}")


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds a process has used (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_bytes(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


def stray_files(store: Path, allowed_prefixes: list[str]) -> list[str]:
    """Files under the artifact store outside `allowed_prefixes` (health probes aside), plus
    anything in its staging folder: what a crashed or failed attempt would leave behind."""
    out = []
    for path in store.rglob("*"):
        if not path.is_file():
            continue
        rel = path.relative_to(store).as_posix()
        if rel.startswith("health/"):
            continue
        if rel.startswith(".staging/") or not any(rel.startswith(p) for p in allowed_prefixes):
            out.append(rel)
    out += [f".staging/{p.name}" for p in (store / ".staging").iterdir() if p.is_dir()]
    return sorted(set(out))
