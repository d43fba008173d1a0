"""Prometheus metrics: request counts and latencies per route, queue depth, job states."""

from __future__ import annotations

import time

from fastapi import APIRouter, Request, Response
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)

from services.gateway.deps import ServicesDep
from services.platform.connection import UNAVAILABLE

router = APIRouter(tags=["health"])


class Metrics:
    """One registry per app, so several apps in one process (tests) do not collide."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter("mm_http_requests_total", "HTTP requests", ["method", "route", "status"],
                                registry=self.registry)
        self.latency = Histogram("mm_http_request_seconds", "HTTP request latency", ["method", "route"],
                                 registry=self.registry)
        self.queue = Gauge("mm_queue_entries", "job queue entries", ["queue", "kind"], registry=self.registry)
        self.jobs_created = Counter("mm_jobs_created_total", "jobs enqueued", ["kind"], registry=self.registry)

    async def middleware(self, request: Request, call_next):
        started = time.perf_counter()
        response = await call_next(request)
        route = request.scope.get("route")
        path = getattr(route, "path", "unmatched")
        self.requests.labels(request.method, path, str(response.status_code)).inc()
        self.latency.labels(request.method, path).observe(time.perf_counter() - started)
        return response


@router.get("/metrics", summary="Prometheus metrics", response_class=Response)
def metrics(request: Request, services: ServicesDep) -> Response:
    m: Metrics = request.app.state.metrics
    try:
        for kind, value in services.queue.depth().items():
            m.queue.labels(services.queue.name, kind).set(value)
    except UNAVAILABLE:
        pass
    return Response(generate_latest(m.registry), media_type=CONTENT_TYPE_LATEST)
