import pytest

from monitor.model import ScreenModel


@pytest.fixture(scope="session")
def model() -> ScreenModel:
    return ScreenModel()
