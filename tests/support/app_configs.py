"""The app's configs for its tests: composed in process as the command line composes them (the job's
and a multirun's master config), built into a job, and ``python -m metaopt`` started in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from hydra import compose as hydra_compose
from hydra import initialize_config_module

from metaopt import ConfigError
from metaopt.app.job import build_job
from metaopt.app.schema import register_configs

register_configs()


def compose(overrides):
    with initialize_config_module(config_module="metaopt.conf", version_base="1.3"):
        return hydra_compose(config_name="config", overrides=overrides)


def one_line_error(overrides):
    with pytest.raises(ConfigError) as info:
        build_job(compose(overrides))
    msg = str(info.value)
    assert "\n" not in msg and msg, msg
    return msg


def master(args):
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    with initialize_config_module(config_module="metaopt.conf", version_base="1.3"):
        return GlobalHydra.instance().hydra.compose_config("config", args, run_mode=RunMode.MULTIRUN,
                                                           with_log_configuration=False)


def run_metaopt(args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.Popen([sys.executable, "-m", "metaopt", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
