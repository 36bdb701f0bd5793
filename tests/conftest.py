import numpy as np
import pytest

from chute_env.params import SystemParams


@pytest.fixture(scope="session")
def system() -> SystemParams:
    return SystemParams.default()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
