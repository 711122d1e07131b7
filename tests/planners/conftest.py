import numpy as np
import pytest

from safetygrid import LEVEL, SafetyMap


def make_map(shape=(40, 60), res=0.1, origin=(0.0, 0.0), fill=LEVEL, height=None):
    labels = np.full(shape, fill, dtype=np.uint8)
    return SafetyMap(labels, origin, res, height=height)


@pytest.fixture
def open_map():
    return make_map()
