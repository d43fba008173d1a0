"""The limits this deployment enforces, so that clients check input before sending it."""

from __future__ import annotations

from fastapi import APIRouter

from services.gateway.deps import ServicesDep, TenantDep
from services.gateway.schemas import Limits

router = APIRouter(prefix="/v1", tags=["limits"])


@router.get("/limits", response_model=Limits, summary="Photos per avatar, upload sizes, video length, rate")
def get_limits(services: ServicesDep, _tenant: TenantDep) -> Limits:
    return Limits(**services.settings.limits.model_dump(), max_photo_pixels=services.settings.max_photo_pixels)
