# Shared by the Python module's tests: the module from the build tree (ctest sets PYTHONPATH), the real images of
# ../shared/data, and one matcher with the shipped model.
import os
import pathlib

import pytest

import superncn

SHARED_DATA = pathlib.Path(os.environ.get("SUPERNCN_SHARED_DATA_DIR", pathlib.Path(__file__).parents[1] / "../shared/data"))
BINARY_DIR = pathlib.Path(os.environ.get("SUPERNCN_BINARY_DIR", pathlib.Path(__file__).parents[1] / "build"))
COURBEVOIE = "train/webcam/courbevoie"


def shared_data(relative):
    """A path of ../shared/data; skips the test when it is absent, fails it under CI=true."""
    path = SHARED_DATA / relative
    if not path.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true but {path} is missing")
        pytest.skip(f"{path} is absent: skipping")
    return path


@pytest.fixture(scope="session")
def matcher():
    """The shipped model at 320 px, so that an extraction takes about a second."""
    return superncn.Matcher(max_image_size=320)
