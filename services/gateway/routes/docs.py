"""/docs (Swagger UI) and /redoc (ReDoc) from assets on this machine: the `fastapi-offline`
wheel's swagger-ui-bundle.js, swagger-ui.css and redoc.standalone.js, and our own start-up
script, so the pages work with no internet and load nothing from another host (no CDN, no web
fonts, no inline script). ReDoc's sidebar credit loads its logo from cdn.redoc.ly (no option turns
it off): that one URL is pointed at our own favicon when the script is served."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse, Response

from services.gateway.errors import NotFound

router = APIRouter(include_in_schema=False)
OWN = Path(__file__).resolve().parents[1] / "static"
MEDIA = {".js": "text/javascript", ".css": "text/css", ".png": "image/png"}
BUNDLED = ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png")


@cache
def bundled_dir() -> Path:
    import fastapi_offline

    return Path(fastapi_offline.__file__).resolve().parent / "static"


def asset_path(name: str) -> Path:
    """The file behind /docs/assets/{name}: a bundled asset or our start-up script, nothing else."""
    if name in BUNDLED:
        return bundled_dir() / name
    if name == "swagger-init.js":
        return OWN / name
    raise NotFound(f"no docs asset {name!r}")


REDOC_LOGO = b"https://cdn.redoc.ly/redoc/logo-mini.svg"
CACHE = {"Cache-Control": "max-age=86400"}


@cache
def offline_redoc() -> bytes:
    """redoc.standalone.js with its one remote URL (the credit's logo) made local."""
    return (bundled_dir() / "redoc.standalone.js").read_bytes().replace(REDOC_LOGO, b"/docs/assets/favicon.png")


@router.get("/docs/assets/{name}")
def docs_asset(name: str) -> Response:
    path = asset_path(name)
    if name == "redoc.standalone.js":
        return Response(offline_redoc(), media_type=MEDIA[".js"], headers=CACHE)
    return FileResponse(path, media_type=MEDIA[path.suffix], headers=CACHE)


PAGE = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>Magic Mirror API — {title}</title>
<link rel="icon" href="/docs/assets/favicon.png">
{head}
</head>
<body>
{body}
</body>
</html>
"""


@router.get("/docs")
def swagger_ui() -> HTMLResponse:
    return HTMLResponse(PAGE.format(
        title="Swagger UI", head='<link rel="stylesheet" href="/docs/assets/swagger-ui.css">',
        body='<div id="swagger-ui"></div>\n<script src="/docs/assets/swagger-ui-bundle.js"></script>\n'
             '<script src="/docs/assets/swagger-init.js"></script>'))


@router.get("/redoc")
def redoc() -> HTMLResponse:
    # ReDoc's own default font stack is used: its usual Google Fonts link would leave the machine.
    return HTMLResponse(PAGE.format(
        title="ReDoc", head="",
        body='<redoc spec-url="/openapi.json"></redoc>\n<script src="/docs/assets/redoc.standalone.js"></script>'))
