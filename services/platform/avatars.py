"""Avatar records: who owns an avatar, its state and asset list, kept in Redis.

`mm:avatar:<id>` is a hash; `mm:tenant:<tenant>:avatars` a sorted set (by creation time) of the
tenant's avatar ids. A record belongs to exactly one tenant: lookups take the tenant and answer
None for another tenant's id, so callers cannot tell "someone else's" from "does not exist".
"""

from __future__ import annotations

import json
import time
from enum import StrEnum
from typing import Any

import redis
from pydantic import BaseModel, Field

from services.platform.jobs import new_id
from services.platform.keys import (  # noqa: F401 - the key names are re-exported
    InvalidId,
    avatar_jobs_key,
    avatar_key,
    tenant_avatars_key,
)


class AvatarState(StrEnum):
    building = "building"
    ready = "ready"
    failed = "failed"


class Avatar(BaseModel):
    avatar_id: str = Field(default_factory=new_id)
    tenant: str
    name: str | None = None
    state: AvatarState = AvatarState.building
    face_model: str = "builtin"
    style: str | None = None
    job_id: str | None = None
    assets: list[str] = Field(default_factory=list)
    blendshape_names: list[str] = Field(default_factory=list)
    error: str | None = None
    created_at: float = Field(default_factory=time.time)

    def to_redis(self) -> dict[str, str]:
        data = self.model_dump(mode="json")
        data["assets"] = json.dumps(self.assets)
        data["blendshape_names"] = json.dumps(self.blendshape_names)
        return {k: ("" if v is None else str(v)) for k, v in data.items()}

    @classmethod
    def from_redis(cls, fields: dict[str, str]) -> Avatar:
        data: dict[str, Any] = {k: v for k, v in fields.items() if v != ""}
        data["assets"] = json.loads(data.get("assets", "[]"))
        data["blendshape_names"] = json.loads(data.get("blendshape_names", "[]"))
        return cls.model_validate(data)

    def public(self) -> dict[str, Any]:
        return self.model_dump(mode="json", exclude={"tenant"})


class AvatarStore:
    def __init__(self, client: redis.Redis) -> None:
        self.r = client

    def create(self, avatar: Avatar, pipe: redis.client.Pipeline | None = None) -> Avatar:
        target = pipe if pipe is not None else self.r.pipeline()
        target.hset(avatar_key(avatar.avatar_id), mapping=avatar.to_redis())
        target.zadd(tenant_avatars_key(avatar.tenant), {avatar.avatar_id: avatar.created_at})
        if pipe is None:
            target.execute()
        return avatar

    def get(self, avatar_id: str, tenant: str | None = None) -> Avatar | None:
        """The avatar, or None if absent, not of the id format, or (when `tenant` is given) owned
        by another tenant."""
        try:
            fields = self.r.hgetall(avatar_key(avatar_id))
        except InvalidId:
            return None
        if not fields:
            return None
        avatar = Avatar.from_redis(fields)
        if tenant is not None and avatar.tenant != tenant:
            return None
        return avatar

    def update(self, avatar_id: str, **fields: Any) -> None:
        avatar = self.get(avatar_id)
        if avatar is None:
            return
        for name, value in fields.items():
            setattr(avatar, name, value)
        self.r.hset(avatar_key(avatar_id), mapping=avatar.to_redis())

    def rename(self, avatar_id: str, name: str | None) -> None:
        """Set the display name alone (one field: a worker's concurrent update keeps its state)."""
        if name:
            self.r.hset(avatar_key(avatar_id), "name", name)
        else:
            self.r.hdel(avatar_key(avatar_id), "name")

    def add_job(self, avatar_id: str, job_id: str) -> None:
        """Remember a job made for this avatar (its build, its video jobs) so deletion finds it."""
        self.r.sadd(avatar_jobs_key(avatar_id), job_id)

    def job_ids(self, avatar_id: str) -> list[str]:
        return sorted(self.r.smembers(avatar_jobs_key(avatar_id)))

    def list(self, tenant: str, limit: int = 1000) -> list[Avatar]:
        ids = self.r.zrevrange(tenant_avatars_key(tenant), 0, limit - 1)
        out = []
        for avatar_id in ids:
            avatar = self.get(avatar_id, tenant)
            if avatar is not None:
                out.append(avatar)
        return out

    def delete(self, avatar: Avatar) -> None:
        pipe = self.r.pipeline()
        pipe.delete(avatar_key(avatar.avatar_id), avatar_jobs_key(avatar.avatar_id))
        pipe.zrem(tenant_avatars_key(avatar.tenant), avatar.avatar_id)
        pipe.execute()
