"""Where the repository is, for tests that read its pages, examples and sources: found from this file's
own place (tests/support/), so a test file's depth in tests/ does not matter."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
