"""Job arguments: one set of defaults, a recorded seed for style=random."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from magicmirror.avatar.build import BuildOptions
from services.platform.job_args import AvatarBuildArgs, VideoTranslateArgs


def test_defaults_are_the_librarys():
    args = AvatarBuildArgs(photos=["uploads/j/photo_00.png"])
    assert (args.style, args.texture_size) == (BuildOptions.style, BuildOptions.texture_size)


def test_a_seed_is_kept_chosen_for_random_and_zero_otherwise():
    assert AvatarBuildArgs(photos=[], style="random", seed=5).with_seed().seed == 5
    assert AvatarBuildArgs(photos=[], style="cel").with_seed().seed == 0
    chosen = AvatarBuildArgs(photos=[], style="random").with_seed().seed
    assert chosen is not None and 0 <= chosen < 2**31


def test_a_round_trip_through_the_job_json_and_bad_values_refused():
    args = AvatarBuildArgs(photos=["a"], style="random").with_seed()
    assert AvatarBuildArgs.model_validate(args.model_dump()) == args
    with pytest.raises(ValidationError):
        VideoTranslateArgs(video="v", avatar_id="a", fps=30.0, frames=10, calibrate_at=-1.0)
