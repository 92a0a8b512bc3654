# Sweeps on a Ray cluster through Hydra's Ray launcher: `python -m metaopt -m hydra/launcher=ray_cluster ...`
# (the cluster extra: pip install -e ".[cluster]"; docs/cluster.md). Use this rather than the plugin's own
# `ray`: that one cannot join a running cluster (see object_store_memory) and passes no plugins on.
defaults:
  - ray

ray:
  init:  # the keyword arguments of ray.init
    # The cluster named by RAY_ADDRESS, else the one `ray start` left running on this machine (with Ray's
    # default temporary folder) if it answers, else a local cluster started for this sweep and stopped at
    # its end (metaopt.app.schema.ray_address). `auto`: an existing cluster or an error; HOST:PORT: that one.
    address: ${metaopt_ray_address:}
    # Explicitly null: the launcher would otherwise ask for a 75 MB object store, which Ray refuses when it
    # joins an existing cluster. The jobs pass only configs and summaries through it.
    object_store_memory: null
    include_dashboard: false  # only read when a local cluster is started
    runtime_env:
      # The workers of a cluster started elsewhere do not inherit this shell's environment: the plugins
      # (absolute paths by now, see metaopt/sweep.py) are passed on. Add your own variables with
      # +hydra.launcher.ray.init.runtime_env.env_vars.NAME=value.
      env_vars:
        METAOPT_PLUGINS: ${oc.env:METAOPT_PLUGINS,""}
  remote:  # the options of ray.remote for every job
    num_cpus: 1  # the optimizers are single-threaded: one job per core
