import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def quad_frame():
    from pyharness.render import render

    return render("quad")


@pytest.fixture(scope="session")
def teapot_frame():
    from pyharness.render import render

    return render("teapot")
