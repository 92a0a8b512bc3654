"""``python -m metaopt.report SWEEP_DIR...``: the command line of the report.

Options are checked before anything is read or written: a bad value exits with status 2 and one line
naming it and what is allowed. Exit status 1 when no job of the sweeps succeeded (the report then lists
the failures), 0 otherwise.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from metaopt.report.build import build_report
from metaopt.report.jobs import ReportError


def _finite(name: str, positive: bool = False):  # noqa: ANN202 - an argparse type
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={text!r}: not a number") from None
        if not math.isfinite(v) or (positive and not v > 0):
            what = "a finite number > 0" if positive else "a finite number"
            raise argparse.ArgumentTypeError(f"{name}={text}: must be {what}")
        return v

    return parse


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed-for-figures={text!r}: not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"--seed-for-figures={v}: must be >= 0")
    return v


def check_output_dir(option: str, path: Path) -> None:
    """``path`` can be made, or replaced when the report is complete (it is an earlier report or IOH
    export, or empty), and its parent is a writable directory; else :class:`ReportError`."""
    from metaopt.report.build import looks_like_ioh, looks_like_report

    if path.exists() and not path.is_dir():
        raise ReportError(f"{option} {path}: exists and is not a directory")
    if path.exists() and not (looks_like_ioh(path) if option == "--ioh" else looks_like_report(path)):
        what = "an IOH export" if option == "--ioh" else "a report (no report.md, or it holds jobs)"
        raise ReportError(f"{option} {path}: exists and is not {what}; it would be replaced: choose another "
                          "directory, or remove it")
    parent = next((p for p in path.absolute().parents if p.exists()), Path("."))
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise ReportError(f"{option} {path}: {parent} is not a writable directory")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not argparse's usage block
        print(f"metaopt.report: error: {message}", file=sys.stderr)
        sys.exit(2)


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m metaopt.report",
                 description="Tables, tests and figures from metaopt sweep directories.")
    ap.add_argument("sweeps", nargs="+", type=Path, metavar="SWEEP_DIR")
    ap.add_argument("--out", type=Path, default=None, help="report directory (default: FIRST_SWEEP/report)")
    ap.add_argument("--target-gap", type=_finite("--target-gap", positive=True), default=0.01,
                    help="a relative target gap added to 0.1, 0.01, 0.001 for problems without a declared "
                         "optimum (default 0.01); a declared optimum gets COCO's targets f - f_opt in "
                         "1e2 ... 1e-8")
    ap.add_argument("--seed-for-figures", type=_seed, default=None,
                    help="optimizer seed of the per-seed mission and convergence figures "
                         "(default: the smallest)")
    ap.add_argument("--lower-bound", type=_finite("--lower-bound"), default=None,
                    help="reference of the gaps of a report of one problem (default: its declared optimum, "
                         "a convex lower bound, else the best found)")
    ap.add_argument("--arm-by", default=None, metavar="KEY[,KEY...]",
                    help="configuration keys that define an arm (default: what the sweep varies), e.g. "
                         "optimizer,problem.threat_margin_m")
    ap.add_argument("--ioh", type=Path, default=None, metavar="OUT",
                    help="also write the convergence records in IOHprofiler's format into OUT (IOHanalyzer)")
    ap.add_argument("--no-figures", action="store_true", help="tables only")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (2 for a user error, 1 when no job succeeded)."""
    try:
        args = parser().parse_args(argv)
    except SystemExit as e:  # --help, or a bad option (already reported in one line)
        return int(e.code or 0)
    out = args.out if args.out is not None else args.sweeps[0] / "report"
    arm_by = [k.strip() for k in args.arm_by.split(",") if k.strip()] if args.arm_by is not None else None
    try:
        if arm_by == []:
            raise ReportError(f"--arm-by {args.arm_by!r}: name at least one configuration key")
        check_output_dir("--out", out)
        if args.ioh is not None:
            check_output_dir("--ioh", args.ioh)
        rep = build_report(args.sweeps, out, args.target_gap, args.seed_for_figures, args.lower_bound,
                           figures=not args.no_figures, arm_by=arm_by, ioh=args.ioh)
    except ReportError as e:
        print(f"metaopt.report: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # the report directory became unwritable half-way
        print(f"metaopt.report: error: cannot write the report: {e}", file=sys.stderr)
        return 2
    if not any(j.ok for j in rep.jobs):
        print("metaopt.report: no job succeeded; the report lists the failures", file=sys.stderr)
        return 1
    return 0
