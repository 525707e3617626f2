import pytest

from monitor.physics.model import ScreenModel


@pytest.fixture(scope="session")
def model() -> ScreenModel:
    return ScreenModel()
