"""User plug-ins: ``METAOPT_PLUGINS`` (comma-separated module names or ``.py`` paths) is imported before the
configs are built and again, idempotently, at the start of every job (a joblib worker or a submitit job is
another process), so an optimizer, problem or task defined in the user's own file is registered wherever
it runs. The built-in plug-ins (:data:`metaopt.registry.BUILTIN_PLUGINS`) are loaded first, so that a
plug-in taking a built-in name is the one refused.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from pathlib import Path

from metaopt.registry import load_builtins

PLUGINS_ENV = "METAOPT_PLUGINS"


class PluginError(Exception):
    """A plug-in that cannot be loaded; the message names it (one line)."""


def _plugin_items() -> list[str]:
    return [s.strip() for s in os.environ.get(PLUGINS_ENV, "").split(",") if s.strip()]


def absolute_plugin_paths() -> None:
    """Rewrite the ``.py`` paths of ``METAOPT_PLUGINS`` as absolute paths, so that jobs started in
    another directory (submitit, a cluster) load the same files."""
    items = [str(Path(i).resolve()) if i.endswith(".py") else i for i in _plugin_items()]
    if items:
        os.environ[PLUGINS_ENV] = ",".join(items)


def load_plugins() -> list[str]:
    """Import the modules named in ``METAOPT_PLUGINS`` (each once per process: a module already
    imported is not executed again) after the built-in ones; returns their names. A plug-in that cannot
    be imported is a :class:`PluginError` naming it and what went wrong."""
    load_builtins()
    loaded = []
    for item in _plugin_items():
        if item.endswith(".py"):
            path = Path(item).resolve()
            if not path.is_file():
                raise PluginError(f"{PLUGINS_ENV}: no such file {item!r}")
            digest = hashlib.sha256(str(path).encode()).hexdigest()[:8]
            name = f"metaopt_plugin_{path.stem}_{digest}"  # one module per file, whatever its name
            if name not in sys.modules:
                spec = importlib.util.spec_from_file_location(name, path)
                assert spec is not None and spec.loader is not None
                module = importlib.util.module_from_spec(spec)
                sys.modules[name] = module
                try:
                    spec.loader.exec_module(module)
                except BaseException as e:
                    del sys.modules[name]  # a broken plugin is not half-loaded for the next job
                    what = _what(e, str(path)).replace(f"{name}.", "")  # the class, not our module name
                    raise PluginError(f"{PLUGINS_ENV}: plug-in {item}: {what}") from e
        else:
            try:
                importlib.import_module(item)
            except Exception as e:
                if isinstance(e, ModuleNotFoundError) and e.name == item:
                    raise PluginError(f"{PLUGINS_ENV}: plug-in {item}: no module of that name on sys.path "
                                      "(give a module name or the path of a .py file)") from e
                raise PluginError(f"{PLUGINS_ENV}: plug-in {item}: {_what(e, _origin(item))}") from e
        loaded.append(item)
    return loaded


def _origin(module: str) -> str | None:
    """The file of ``module`` (what a plug-in named by module is loaded from), or None."""
    try:
        spec = importlib.util.find_spec(module)
    except Exception:  # a parent package that fails to import: the traceback's frames say where
        return None
    return spec.origin if spec is not None else None


def _what(e: BaseException, plugin_file: str | None) -> str:
    """The error of a plug-in on one line, with the line of the plug-in that raised it: the last frame in
    the plug-in's own file, else the last one outside metaopt, the standard library and packages."""
    import traceback

    from metaopt.app.errors import one_line

    ours = str(Path(__file__).resolve().parent.parent)  # metaopt's own modules
    frames = traceback.extract_tb(e.__traceback__)
    own = [f for f in frames if plugin_file is not None and f.filename == plugin_file]
    user = own or [f for f in frames if not f.filename.startswith((sys.prefix, sys.base_prefix, ours, "<"))]
    where = f" (line {user[-1].lineno} of {user[-1].filename})" if user else ""
    return one_line(e, typed=True) + where
