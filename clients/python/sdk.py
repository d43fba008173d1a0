"""The SDK: one method per REST endpoint (httpx), plus waiting on jobs via server-sent events."""

from __future__ import annotations

import json
import mimetypes
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import httpx

DEFAULT_URL = "http://127.0.0.1:8000"


class ApiError(RuntimeError):
    """A 4xx/5xx reply: `status` and the server's `detail` (what to fix)."""

    def __init__(self, status: int, detail: str) -> None:
        super().__init__(f"HTTP {status}: {detail}")
        self.status, self.detail = status, detail


class JobFailed(RuntimeError):
    def __init__(self, job: dict) -> None:
        super().__init__(f"job {job['job_id']} failed: {job.get('error')}")
        self.job = job


def _check(response: httpx.Response) -> httpx.Response:
    if response.status_code >= 400:
        try:
            detail = response.json().get("detail", response.text)
        except (json.JSONDecodeError, AttributeError):
            detail = response.text
        raise ApiError(response.status_code, str(detail))
    return response


class MagicMirrorClient:
    def __init__(self, base_url: str = DEFAULT_URL, api_key: str | None = None,
                 timeout_s: float = 60.0, transport: httpx.BaseTransport | None = None) -> None:
        headers = {"X-API-Key": api_key} if api_key else {}
        self.http = httpx.Client(base_url=base_url.rstrip("/"), headers=headers, timeout=timeout_s,
                                 transport=transport)

    def __enter__(self) -> MagicMirrorClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.http.close()

    # -- health ---------------------------------------------------------------------------------
    def health(self) -> dict:
        return _check(self.http.get("/healthz")).json()

    def ready(self) -> dict:
        return self.http.get("/readyz").json()

    # -- avatars --------------------------------------------------------------------------------
    def create_avatar(self, photos: Sequence[str | Path], style: str | None = None,
                      seed: int | None = None, face_model: str = "builtin",
                      texture_size: int = 1024, reference: str | Path | None = None,
                      shape_style: str | None = None) -> dict:
        """Upload photos → {avatar_id, job_id} (202); the build runs as a job. A `reference`
        image (a caricature, a painting) sets style=reference: the texture takes on its look;
        shape_style: the caricature's shape style (`magicmirror styles`; None: classic)."""
        if reference is not None:
            style = "reference"
        form: dict[str, Any] = {"face_model": face_model, "texture_size": str(texture_size)}
        if style:
            form["style"] = style
        if seed is not None:
            form["seed"] = str(seed)
        if shape_style:
            form["shape_style"] = shape_style
        with ExitStack() as stack:
            files = [("photos", (Path(p).name, stack.enter_context(open(p, "rb")), _mime(p)))
                     for p in photos]
            if reference is not None:
                files.append(("reference", (Path(reference).name,
                                            stack.enter_context(open(reference, "rb")), _mime(reference))))
            return _check(self.http.post("/v1/avatars", data=form, files=files)).json()

    def list_avatars(self) -> list[dict]:
        return _check(self.http.get("/v1/avatars")).json()["avatars"]

    def get_avatar(self, avatar_id: str) -> dict:
        return _check(self.http.get(f"/v1/avatars/{avatar_id}")).json()

    def avatar_jobs(self, avatar_id: str) -> list[dict]:
        """The avatar's build and video jobs, newest first."""
        return _check(self.http.get(f"/v1/avatars/{avatar_id}/jobs")).json()["jobs"]

    def avatar_asset(self, avatar_id: str, name: str) -> bytes:
        return _check(self.http.get(f"/v1/avatars/{avatar_id}/assets/{name}")).content

    def download_avatar_assets(self, avatar_id: str, out_dir: str | Path) -> list[Path]:
        out = Path(out_dir)
        avatar = self.get_avatar(avatar_id)
        return [self._download(f"/v1/avatars/{avatar_id}/assets/{n}", out / n) for n in avatar["assets"]]

    def delete_avatar(self, avatar_id: str) -> None:
        _check(self.http.delete(f"/v1/avatars/{avatar_id}"))

    # -- photos ---------------------------------------------------------------------------------
    def check_photo(self, photo: str | Path) -> dict:
        with open(photo, "rb") as f:
            files = {"photo": (Path(photo).name, f, _mime(photo))}
            return _check(self.http.post("/v1/photos/check", files=files)).json()

    # -- videos ---------------------------------------------------------------------------------
    def create_video_job(self, avatar_id: str, video: str | Path) -> dict:
        with open(video, "rb") as f:
            files = {"video": (Path(video).name, f, _mime(video))}
            return _check(self.http.post(f"/v1/avatars/{avatar_id}/videos", files=files)).json()

    # -- jobs -----------------------------------------------------------------------------------
    def get_job(self, job_id: str) -> dict:
        return _check(self.http.get(f"/v1/jobs/{job_id}")).json()

    def job_events(self, job_id: str) -> Iterator[dict]:
        """Each job change as a dict, until done or failed; reconnects (resuming) if dropped."""
        last_id: str | None = None
        while True:
            headers = {"Last-Event-ID": last_id} if last_id else {}
            try:
                with self.http.stream("GET", f"/v1/jobs/{job_id}/events", headers=headers,
                                      timeout=httpx.Timeout(60.0, read=60.0)) as response:
                    if response.status_code >= 400:
                        response.read()
                        _check(response)
                    for event_id, data in _parse_sse(response.iter_lines()):
                        last_id = event_id or last_id
                        yield data
                        if data.get("state") in ("done", "failed"):
                            return
            except (httpx.TransportError, httpx.RemoteProtocolError):
                pass
            time.sleep(1.0)  # stream ended early (server restart, Redis outage): resume

    def wait_job(self, job_id: str, on_event: Callable[[dict], None] | None = None,
                 timeout_s: float = 600.0) -> dict:
        """Follow the job until it finishes; returns its final view, raises JobFailed if it failed."""
        deadline = time.monotonic() + timeout_s
        final: dict | None = None
        for event in self.job_events(job_id):
            if on_event:
                on_event(event)
            final = event
            if time.monotonic() > deadline:
                raise TimeoutError(f"job {job_id} still {event['state']} after {timeout_s} s")
        final = self.get_job(job_id) if final is None else final
        if final["state"] == "failed":
            raise JobFailed(final)
        return final

    def job_asset(self, job_id: str, name: str) -> bytes:
        return _check(self.http.get(f"/v1/jobs/{job_id}/assets/{name}")).content

    def download_job_assets(self, job_id: str, out_dir: str | Path) -> list[Path]:
        job = self.get_job(job_id)
        return [self._download(f"/v1/jobs/{job_id}/assets/{n}", Path(out_dir) / n) for n in job["assets"]]

    def _download(self, url: str, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        with self.http.stream("GET", url) as response:
            if response.status_code >= 400:
                response.read()
                _check(response)
            with open(tmp, "wb") as f:
                for chunk in response.iter_bytes():
                    f.write(chunk)
        tmp.replace(path)
        return path


def _mime(path: str | Path) -> str:
    return mimetypes.guess_type(str(path))[0] or "application/octet-stream"


def _parse_sse(lines: Iterator[str]) -> Iterator[tuple[str | None, dict]]:
    event_id, data = None, []
    for line in lines:
        if not line:
            if data:
                yield event_id, json.loads("\n".join(data))
            event_id, data = None, []
        elif line.startswith("id:"):
            event_id = line[3:].strip()
        elif line.startswith("data:"):
            data.append(line[5:].strip())
