"""A real avatar build whose worker is SIGKILLed at every stage in turn, one attempt per stage:
after the last kill a fresh worker completes it exactly once, the artifacts load, nothing
temporary is left in the data folder or the workers' temp folder, and while the build is
unfinished no avatar asset is ever served.

One job carries all the kills (MM_MAX_ATTEMPTS is raised for it), so the test costs about as
much as four builds, not one build per stage.
"""

from __future__ import annotations

import io
import time

import numpy as np
import pytest
import trimesh

from tests.integration.faults.helpers import (
    job_events,
    job_fields,
    small_photos,
    stray_files,
    upload_avatar,
    wait_state,
)

# The build's stages in the order it reports them (services/worker/handlers/avatar_build.py;
# "write" also follows "caricature" briefly), then the handler's own publishing step.
STAGES = ["landmarks", "coarse_fit", "lighting", "refinement", "blendshapes", "texture", "write",
          "caricature"]
# LiteRT writes a session marker file into TMPDIR once per process (it is in /tmp too): not a job's.
LIBRARY_MARKERS = {".ses"}
EXTRA_TRIES = 4  # kills that land past their stage (a short stage on a loaded machine) retry


def kill_at(stack, worker, job_id: str, stage: str, timeout_s: float = 120.0) -> str | None:
    """SIGKILL `worker` as soon as the job reports `stage` (or any later one); the stage the job
    was in when the worker died, or None if the job finished first."""
    order = STAGES + ["publishing", "done"]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        fields = job_fields(stack, job_id)
        current = fields.get("stage", "")
        if fields.get("state") in ("done", "failed"):
            return None
        if fields.get("state") == "running" and current in order and \
                order.index(current) >= order.index(stage) and fields.get("owner"):
            worker.kill()
            return job_fields(stack, job_id).get("stage")
        time.sleep(0.005)
    raise AssertionError(f"job never reached {stage}: {job_fields(stack, job_id)}\n{stack.logs()}")


@pytest.mark.slow
def test_worker_killed_at_each_stage_job_completes_exactly_once(stack_factory, faces_dir, tmp_path):
    photos = small_photos(faces_dir)
    worker_tmp = tmp_path / "worker-tmp"
    worker_tmp.mkdir()
    stack = stack_factory(workers=0, MM_MAX_ATTEMPTS=str(len(STAGES) + EXTRA_TRIES + 1),
                          TMPDIR=str(worker_tmp))
    with stack.client("a", timeout=60) as client:
        ids = upload_avatar(client, photos)
        job_id, avatar_id = ids["job_id"], ids["avatar_id"]
        killed_at: list[str] = []
        pending = list(STAGES)
        kills = 0
        while pending and kills < len(STAGES) + EXTRA_TRIES:
            worker = stack.start_worker()
            stage = kill_at(stack, worker, job_id, pending[0])
            assert stage is not None, "the job finished although every attempt was to be killed"
            kills += 1
            killed_at.append(stage)
            if stage in pending:
                pending.remove(stage)
            # Mid-build, the avatar is building and nothing of it can be downloaded.
            avatar = client.get(f"/v1/avatars/{avatar_id}").json()
            assert avatar["state"] == "building" and avatar["assets"] == []
            assert client.get(f"/v1/avatars/{avatar_id}/assets/regular.glb").status_code == 404
            assert stack.storage.list(f"avatars/{avatar_id}") == []
        assert not pending, f"kills landed at {killed_at}, never in {pending}"

        stack.start_worker()
        done = wait_state(stack, job_id, {"done", "failed"}, timeout_s=240)
        assert done["state"] == "done", done
        assert int(done["attempts"]) == kills + 1
        states = [e["state"] for e in job_events(stack, job_id)]
        assert states.count("done") == 1 and "failed" not in states  # completed exactly once

        avatar = client.get(f"/v1/avatars/{avatar_id}").json()
        assert avatar["state"] == "ready"
        assert {"regular.glb", "avatar.json", "blendshapes.npz"} <= set(avatar["assets"])
        assert sorted(avatar["assets"]) == sorted(
            k.rsplit("/", 1)[1] for k in stack.storage.list(f"avatars/{avatar_id}"))
        glb = client.get(f"/v1/avatars/{avatar_id}/assets/regular.glb")
        assert glb.status_code == 200
        mesh = trimesh.load(io.BytesIO(glb.content), file_type="glb", force="mesh")
        assert len(mesh.vertices) >= 468 and np.isfinite(mesh.vertices).all()
        shapes = np.load(io.BytesIO(client.get(f"/v1/avatars/{avatar_id}/assets/blendshapes.npz").content))
        assert all(np.isfinite(shapes[k]).all() for k in shapes.files if shapes[k].dtype.kind == "f")
        doc = client.get(f"/v1/avatars/{avatar_id}/assets/avatar.json").json()
        assert doc["n_views"] == len(photos)

    # Nothing orphaned: no staging folders or temporary files in the store, no temp files of the
    # killed workers, and the queue holds nothing for the job any more.
    store = stack.root / "data" / "store"
    assert stray_files(store, [f"avatars/{avatar_id}/", f"uploads/{job_id}/"]) == []
    assert sorted(p.name for p in worker_tmp.iterdir() if p.name not in LIBRARY_MARKERS) == []
    depth = client_depth(stack)
    assert depth == {"lag": 0, "pending": 0, "dead": 0}, depth
    print(f"killed at {killed_at}; completed on attempt {done['attempts']}")


def client_depth(stack) -> dict:
    from services.platform.queue import JobQueue

    return JobQueue(stack.r, "static").depth()
