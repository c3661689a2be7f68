import numpy as np
import pytest

import paperpbd as pp


@pytest.fixture(scope="session")
def strip():
    """The bundled strip: 1 x 0.25, 41 x 11 vertices."""
    return pp.patterns.rectangle(1.0, 0.25, 40, 10)


@pytest.fixture(scope="session")
def strip_sheet(strip):
    return pp.SheetModel(strip)


def ends(pattern):
    a, _ = pattern.nearest_vertex([0, 0.125])
    b, _ = pattern.nearest_vertex([1, 0.125])
    return a, b


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
