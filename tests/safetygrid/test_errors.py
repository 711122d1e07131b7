"""The shared input checks of safetygrid.errors: one message per kind of bad value."""

import numpy as np
import pytest

from safetygrid.errors import InputError, check_count, check_positive


class _MyError(InputError):
    pass


@pytest.mark.parametrize("value", [1, 2, np.int64(7), 10**12])
def test_check_count_accepts_whole_numbers(value):
    assert check_count("threads", value) == int(value)
    assert isinstance(check_count("threads", value), int)


@pytest.mark.parametrize("value", [0, -3, 1.0, 2.5, "2", None, True, np.bool_(True)])
def test_check_count_names_the_field(value):
    with pytest.raises(_MyError, match=r"^threads: must be a whole number >= 1, got "):
        check_count("threads", value, error=_MyError)


def test_check_count_minimum_and_check_positive():
    assert check_count("n", 0, minimum=0) == 0
    with pytest.raises(InputError, match=">= 2"):
        check_count("n", 1, minimum=2)
    assert check_positive("r", "0.5") == 0.5
    with pytest.raises(InputError, match="r: must be > 0"):
        check_positive("r", 0)
