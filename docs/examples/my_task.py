"""A user's online problem for problem=moving_sphere: a task that solves a sphere whose optimum drifts,
once per stage, and is scored by how close each stage's solution lands. Loaded with METAOPT_PLUGINS."""

from dataclasses import dataclass

import numpy as np

import metaopt
from metaopt import run_files

STAGES = run_files.CsvFormat("stages.csv", (
    run_files.Column("stage", int, "stage number, from 0"),
    run_files.Column("error", float, "distance from the stage's solution to its optimum",
                     write=run_files.write_full),
    run_files.Column("evaluations", int, "evaluations spent on the stage"),
))


class Sphere:
    """The stage's problem: a sphere on [-5, 5]^dim centred on ``centre``."""

    def __init__(self, centre: np.ndarray) -> None:
        self.centre, self.dim = centre, len(centre)
        self.lower, self.upper = np.full(self.dim, -5.0), np.full(self.dim, 5.0)

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        return ((X - self.centre) ** 2).sum(axis=1)


@metaopt.register_task("tracking")
class Tracking(metaopt.Task):
    title = "Tracking a drifting optimum"
    metrics = (metaopt.Metric("mean_error", "mean error", "continuous",
                              "mean distance from each stage's solution to its optimum", test=True),)

    def __init__(self, dim: int, stages: int, drift: float) -> None:
        self.dim, self.stages, self.drift = dim, stages, drift

    def probe(self) -> Sphere:
        return Sphere(np.zeros(self.dim))

    def run(self, optimizer, budget, seed, scenario_seed, out_dir, meta):
        # the optimum's drift comes from scenario_seed, the optimizer's streams from seed (one per stage)
        walk = np.random.default_rng(scenario_seed).normal(0.0, self.drift, (self.stages, self.dim))
        streams = np.random.SeedSequence(seed).spawn(self.stages)
        rows, first = [], None
        for k, (centre, stream) in enumerate(zip(np.clip(walk.cumsum(axis=0), -4, 4), streams, strict=True)):
            res = optimizer.minimize(Sphere(centre), budget, np.random.default_rng(stream))
            rows.append((k, float(np.linalg.norm(res.x - centre)), res.evaluations))
            first = first or res
        out_dir.mkdir(parents=True, exist_ok=True)
        run_files.write_table(out_dir, STAGES, rows)
        run_files.write_convergence(out_dir, first.history)  # the first stage's record
        summary = {**meta, "mean_error": float(np.mean([r[1] for r in rows])),
                   "first_stage": {"objective": first.objective, "feasible": first.feasible}}
        run_files.write_result(out_dir, summary)
        return summary

    @classmethod
    def derive(cls, result):
        return {"mean_error": metaopt.task.num(result.get("mean_error"))}

    @classmethod
    def describe(cls, result):
        return f"mean error {result['mean_error']:.3g}"

    @classmethod
    def first_solve(cls, result):
        return result.get("first_stage") or {}

    @classmethod
    def read_run(cls, run_dir, result=None):
        run = super().read_run(run_dir, result)
        run.tables[STAGES.file_name] = run_files.read_table(run.path / STAGES.file_name, STAGES)
        return run


@metaopt.register_problem("moving_sphere")
@dataclass
class MovingSphere:
    """A sphere whose optimum drifts by a Gaussian step of scale ``drift`` at each of ``stages`` stages."""

    dim: int = 3
    stages: int = 5
    drift: float = 0.5

    def build(self) -> Tracking:
        if self.dim < 1 or self.stages < 1 or not self.drift >= 0:
            raise ValueError(f"dim={self.dim}, stages={self.stages}, drift={self.drift}: need dim >= 1, "
                             "stages >= 1, drift >= 0")
        return Tracking(self.dim, self.stages, self.drift)
