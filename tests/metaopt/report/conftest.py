"""The report's fixtures: a sweep of six mission jobs written by hand (tests/support/sweep_files.py)."""

import pytest
from sweep_files import write_sweep


@pytest.fixture
def sweep(tmp_path):
    return write_sweep(tmp_path / "sweep", failed=False)
