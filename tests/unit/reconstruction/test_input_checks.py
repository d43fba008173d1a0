import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.reconstruction.input_checks import (
    check_parallax,
    check_photo_count,
    check_same_person,
    check_sizes,
)


def test_photo_count_limits():
    with pytest.raises(InputError, match="2 to 12"):
        check_photo_count(["a.jpg"])
    with pytest.raises(InputError, match="got 13"):
        check_photo_count([f"{i}.jpg" for i in range(13)])
    check_photo_count(["a.jpg", "b.jpg"])


def test_very_different_size_names_the_photo():
    with pytest.raises(InputError, match="small.jpg"):
        check_sizes([(1000, 1000), (1024, 1000), (200, 180)], ["a.jpg", "b.jpg", "small.jpg"])
    warnings = check_sizes([(1000, 1000), (1024, 1000), (600, 600)], ["a.jpg", "b.jpg", "c.jpg"])
    assert len(warnings) == 1 and warnings[0].startswith("c.jpg")
    assert check_sizes([(1000, 1000), (998, 1000)], ["a", "b"]) == []


def test_parallax_warning_only_when_views_agree(cameras):
    names = ["a", "b", "c"]
    assert "same angle" in check_parallax(cameras((0, 2, -3)), names, 8.0)
    assert check_parallax(cameras((0, 15, -20)), names, 8.0) is None


def test_odd_skin_colour_is_another_person():
    same = np.array([[-3.0, 14.5], [-3.0, 14.3], [-3.0, 16.2], [-2.5, 14.0]])
    check_same_person(same, list("abcd"), 12.0)
    odd = np.concatenate([same, [[15.0, 13.2]]])
    with pytest.raises(InputError, match="^e: the face does not match"):
        check_same_person(odd, list("abcde"), 12.0)
    check_same_person(odd[[0, 4]], ["a", "e"], 12.0)  # two photos: no majority, no verdict
