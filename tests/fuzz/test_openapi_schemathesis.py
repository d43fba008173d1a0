"""schemathesis against the gateway's own OpenAPI schema, in process on a real Redis: every
operation, with generated (valid and invalid) paths, queries, forms and files, never answers 5xx.

The cases are drawn from schemathesis' strategy for each operation and run by hypothesis here
(schemathesis' pytest plugin does not load under this pytest version).
"""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error

from bench.testing_avatar import make_builtin_avatar
from tests.unit.services.conftest import auth, png_bytes

EXAMPLES_PER_OPERATION = 25


@pytest.fixture
def api_schema(make_client, astronaut):
    """The schema, plus real ids of tenant a (a ready avatar, a queued build job) that half the
    cases use in their paths so the fuzzer reaches past the 404."""
    client = make_client(requests_per_minute=0)  # the fuzzer sends far more than a person would
    services = client.app.state.services
    ready = make_builtin_avatar(services.redis, services.storage, "tenant-a")
    photos = [("photos", (f"p{i}.png", png_bytes(astronaut), "image/png")) for i in range(2)]
    job_id = client.post("/v1/avatars", files=photos, headers=auth("a")).json()["job_id"]
    real = {"avatar_id": ready.avatar_id, "job_id": job_id}
    return schemathesis.openapi.from_asgi("/openapi.json", client.app), real


def operations(schema) -> list:
    ops = [result.ok() for result in schema.get_all_operations()]
    return sorted(ops, key=lambda op: (op.label.startswith("DELETE"), op.label))  # deletes last


# Id-shaped strings that once reached Redis as part of a key (`<id>:jobs` is the avatar's job set,
# `<id>:events` a job's stream: WRONGTYPE, a 500), or a path: every one must answer 404.
HOSTILE_SUFFIXES = st.sampled_from([":jobs", ":events", ":x", "/jobs", "%00", "\x00", "/../x", ":" * 3])
HOSTILE = st.one_of(st.tuples(st.just("real+"), HOSTILE_SUFFIXES),
                    st.tuples(st.just("long"), st.sampled_from(["a", "0", ":", "%"])))


def hostile_id(real_id: str, how: tuple[str, str]) -> str:
    kind, part = how
    return real_id + part if kind == "real+" else (real_id + part * 1000)[:1000]


def fuzz(op, real: dict[str, str]) -> set[int]:
    """Run hypothesis over one operation's cases; the status codes seen."""
    seen: set[int] = set()

    @settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=op.as_strategy(), ids=st.sampled_from(["generated", "real", "hostile"]), how=HOSTILE)
    def run(case, ids, how):
        names = set(real) & set(case.path_parameters or {})
        # A real queued job's event stream stays open (that is its purpose): not fuzzed.
        if ids == "real" and not op.label.endswith("/events"):
            for name in names:
                case.path_parameters[name] = real[name]
        elif ids == "hostile":
            for name in names:
                case.path_parameters[name] = hostile_id(real[name], how)
        response = case.call_and_validate(headers=auth("a"), checks=[not_a_server_error])
        seen.add(response.status_code)

    run()
    return seen


def test_no_operation_answers_a_server_error(api_schema, bounded_memory):
    schema, real = api_schema
    ops = operations(schema)
    labels = {op.label for op in ops}
    assert {"POST /v1/avatars", "GET /v1/jobs/{job_id}/events", "POST /v1/photos/check",
            "DELETE /v1/avatars/{avatar_id}", "POST /v1/avatars/{avatar_id}/videos"} <= labels
    statuses = {op.label: fuzz(op, real) for op in ops}
    assert all(statuses.values()), statuses
    assert not any(code >= 500 for codes in statuses.values() for code in codes), statuses
    print({label: sorted(codes) for label, codes in statuses.items()})
