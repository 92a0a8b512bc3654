"""``python -m metaopt``: see :mod:`metaopt.app.cli` (kept there, in an importable module, so that worker
processes of a sweep import the task function rather than rebuild it)."""

from metaopt.app.cli import main

if __name__ == "__main__":
    main()
