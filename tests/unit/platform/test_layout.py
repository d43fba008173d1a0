"""The storage layout is spelled in services/platform/layout.py only."""

from __future__ import annotations

import re
from pathlib import Path

from services.platform import layout

REPO = Path(__file__).resolve().parents[3]
# A string literal that starts with one of the layout's roots: "avatars/…", f"jobs/{…}", 'uploads/…'.
SPELLED = re.compile(r"""(?<![\w/])[fr]?["'](avatars|jobs|uploads)/""")


def test_no_other_module_spells_a_storage_root():
    offenders = [f"{path.relative_to(REPO)}:{n}" for top in ("magicmirror", "services", "bench", "clients/python")
                 for path in sorted((REPO / top).rglob("*.py")) if path != Path(layout.__file__)
                 for n, line in enumerate(path.read_text().splitlines(), 1) if SPELLED.search(line)]
    assert not offenders, "\n".join(offenders)


def test_the_layout():
    assert layout.avatar_file("a" * 32, "blendshapes.npz") == f"avatars/{'a' * 32}/blendshapes.npz"
    assert layout.job_prefix("b" * 32) == f"jobs/{'b' * 32}"
    assert layout.upload_prefix("c" * 32) == f"uploads/{'c' * 32}"
