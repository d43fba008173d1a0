"""`magicmirror-client` / `python -m clients.python`: the REST API from a shell (JSON output).

    magicmirror-client --api-key KEY avatars create front.jpg left.jpg right.jpg --wait --out out/
    magicmirror-client jobs wait JOB_ID
    magicmirror-client videos create AVATAR_ID talk.mp4 --wait --out out/

--url and --api-key default to $MM_URL and $MM_API_KEY. Exit 2 on a 4xx reply or a failed job.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from clients.python.sdk import DEFAULT_URL, ApiError, JobFailed, MagicMirrorClient


def _print(obj) -> None:
    print(json.dumps(obj, indent=2, default=str))


def _progress(event: dict) -> None:
    print(f"{event['state']:8s} {event['progress'] * 100:5.1f}%  {event['stage']}", file=sys.stderr)


def _wait_and_fetch(mm: MagicMirrorClient, args, job_id: str, avatar_id: str | None = None) -> dict:
    job = mm.wait_job(job_id, on_event=_progress)
    if args.out:
        paths = (mm.download_avatar_assets(avatar_id, args.out) if avatar_id
                 else mm.download_job_assets(job_id, args.out))
        job["downloaded"] = [str(p) for p in paths]
    return job


def run(args) -> object:
    with MagicMirrorClient(args.url, args.api_key) as mm:
        match (args.group, args.action):
            case ("health", _):
                return {"health": mm.health(), "ready": mm.ready()}
            case ("avatars", "create"):
                created = mm.create_avatar(args.photos, style=args.style, seed=args.seed,
                                           face_model=args.face_model, texture_size=args.texture_size,
                                           reference=args.reference, shape_style=args.shape_style)
                if args.wait:
                    created["job"] = _wait_and_fetch(mm, args, created["job_id"], created["avatar_id"])
                return created
            case ("avatars", "list"):
                return mm.list_avatars()
            case ("avatars", "get"):
                return mm.get_avatar(args.id)
            case ("avatars", "jobs"):
                return mm.avatar_jobs(args.id)
            case ("avatars", "download"):
                return [str(p) for p in mm.download_avatar_assets(args.id, args.out)]
            case ("avatars", "delete"):
                mm.delete_avatar(args.id)
                return {"deleted": args.id}
            case ("photos", "check"):
                return {p: mm.check_photo(p) for p in args.photos}
            case ("videos", "create"):
                created = mm.create_video_job(args.avatar_id, args.video)
                if args.wait:
                    created["job"] = _wait_and_fetch(mm, args, created["job_id"])
                return created
            case ("jobs", "get"):
                return mm.get_job(args.id)
            case ("jobs", "wait"):
                return _wait_and_fetch(mm, args, args.id)
            case ("jobs", "events"):
                for event in mm.job_events(args.id):
                    print(json.dumps(event), flush=True)
                return None
            case ("jobs", "download"):
                return [str(p) for p in mm.download_job_assets(args.id, args.out)]
    raise SystemExit(f"unknown command {args.group} {args.action}")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="magicmirror-client", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", default=os.environ.get("MM_URL", DEFAULT_URL))
    p.add_argument("--api-key", default=os.environ.get("MM_API_KEY"))
    groups = p.add_subparsers(dest="group", required=True)
    groups.add_parser("health", help="gateway liveness and readiness").set_defaults(action=None)

    av = groups.add_parser("avatars").add_subparsers(dest="action", required=True)
    create = av.add_parser("create", help="upload 2-12 photos and build an avatar")
    create.add_argument("photos", nargs="+")
    create.add_argument("--style", help="none | random | a named style")
    create.add_argument("--reference", help="a style reference image (sets --style reference)")
    create.add_argument("--seed", type=int)
    create.add_argument("--face-model", default="builtin")
    create.add_argument("--texture-size", type=int, default=1024)
    create.add_argument("--shape-style", help="caricature shape style (classic, long_face, wide_face, big_head)")
    create.add_argument("--wait", action="store_true", help="follow the job until it finishes")
    create.add_argument("--out", help="with --wait: download the assets here")
    av.add_parser("list")
    for name in ("get", "delete", "jobs"):
        av.add_parser(name).add_argument("id")
    dl = av.add_parser("download")
    dl.add_argument("id")
    dl.add_argument("out")

    ph = groups.add_parser("photos").add_subparsers(dest="action", required=True)
    ph.add_parser("check", help="face found? yaw/pitch?").add_argument("photos", nargs="+")

    vi = groups.add_parser("videos").add_subparsers(dest="action", required=True)
    vc = vi.add_parser("create", help="offline video translation job")
    vc.add_argument("avatar_id")
    vc.add_argument("video")
    vc.add_argument("--wait", action="store_true")
    vc.add_argument("--out")

    jb = groups.add_parser("jobs").add_subparsers(dest="action", required=True)
    for name in ("get", "events"):
        jb.add_parser(name).add_argument("id")
    wait = jb.add_parser("wait")
    wait.add_argument("id")
    wait.add_argument("--out")
    jdl = jb.add_parser("download")
    jdl.add_argument("id")
    jdl.add_argument("out")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        result = run(args)
    except ApiError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2 if 400 <= exc.status < 500 else 1
    except JobFailed as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if result is not None:
        _print(result)
    return 0
