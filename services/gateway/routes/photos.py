"""Quick check of one photo (a face? which way does it turn?) for the browser's capture guide."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, UploadFile
from fastapi.concurrency import run_in_threadpool

from magicmirror.media.images import decode_image
from services.gateway.deps import ServicesDep, TenantDep
from services.gateway.photo_check import check_photo
from services.gateway.schemas import PhotoCheck
from services.gateway.uploads import read_upload

router = APIRouter(prefix="/v1/photos", tags=["photos"])


@router.post("/check", response_model=PhotoCheck, responses={401: {}, 413: {}, 422: {}},
             summary="Find the face in one photo and estimate its yaw and pitch")
async def check(services: ServicesDep, tenant: TenantDep,
                photo: Annotated[UploadFile, File(description="one photo")]) -> PhotoCheck:
    limits = services.settings.limits

    def run() -> dict:
        name = f"photo ({photo.filename or 'unnamed'})"
        data = read_upload(photo, limits.max_photo_bytes, name)
        with services.decode_slots:  # the landmarker finds a face as well at 1280 as at 6000
            image = decode_image(data, max_pixels=services.settings.max_photo_pixels, name=name, max_side=1280)
        return check_photo(image, services.settings.model_dir)

    return PhotoCheck(**await run_in_threadpool(run))
