import pytest

import uavland


@pytest.fixture(scope="session")
def paper():
    return uavland.scenarios.paper()
