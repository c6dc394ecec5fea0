import pytest

from tiny_models import write_tiny_models


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory):
    """role -> Path of the three tiny models (default constant detector), written once per session."""
    return write_tiny_models(tmp_path_factory.mktemp("tiny_models"))
