import pytest

from tea_cosim.plant import Plant


@pytest.fixture(scope="session")
def plant():
    """One plant instance shared by the whole session (opening the FMU costs a few ms)."""
    with Plant() as p:
        yield p
