"""Python SDK and CLI for the Magic Mirror REST API.

    from clients.python import MagicMirrorClient
    with MagicMirrorClient("http://127.0.0.1:8000", api_key=open("var/data/dev-api-key").read().strip()) as mm:
        created = mm.create_avatar(["front.jpg", "left.jpg", "right.jpg"], style="sketch")
        job = mm.wait_job(created.job_id, on_event=print)
        mm.download_avatar_assets(created.avatar_id, "out/")
"""

from clients.python.sdk import ApiError, JobFailed, MagicMirrorClient

__all__ = ["ApiError", "JobFailed", "MagicMirrorClient"]
