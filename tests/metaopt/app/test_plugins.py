"""metaopt.app.plugins: loading once per process, a broken plugin, a plugin taking a built-in name, a failing
import, a missing file and relative paths."""

from __future__ import annotations

import os
import textwrap

import pytest

import metaopt
from metaopt.app import plugins

# --- faults: plugins ----------------------------------------------------------------------------------------


COUNTING = textwrap.dedent("""
    import builtins
    from dataclasses import dataclass
    import metaopt

    builtins.metaopt_plugin_runs = getattr(builtins, "metaopt_plugin_runs", 0) + 1

    @metaopt.register_problem("plugin_counted")
    @dataclass
    class Counted:
        dim: int = 2
        lower = -1.0
        upper = 1.0
        def evaluate(self, X):
            return (X ** 2).sum(axis=1)
""")


def test_plugins_load_once_per_process(tmp_path, monkeypatch):
    import builtins

    path = tmp_path / "counted.py"
    path.write_text(COUNTING)
    monkeypatch.setenv(plugins.PLUGINS_ENV, f"{path}, {path}")
    before = getattr(builtins, "metaopt_plugin_runs", 0)
    plugins.load_plugins()
    plugins.load_plugins()  # a second job in the same worker
    assert builtins.metaopt_plugin_runs == before + 1
    assert metaopt.make_problem("plugin_counted").dim == 2


def test_a_broken_plugin_is_not_left_half_loaded(tmp_path, monkeypatch):
    path = tmp_path / "broken.py"
    path.write_text("raise RuntimeError('broken plugin')\n")
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(path))
    for _ in range(2):  # the next job sees the same error, not a silently empty module
        with pytest.raises(plugins.PluginError, match="broken plugin"):
            plugins.load_plugins()


TAKES_DE = textwrap.dedent("""
    from dataclasses import dataclass
    import metaopt

    @metaopt.register("de")
    @dataclass(kw_only=True)
    class MyDE(metaopt.Optimizer):
        def _search(self, ev, rng):
            pass
""")


def test_a_plugin_taking_a_builtin_name_is_one_line_naming_its_file(tmp_path, monkeypatch):
    path = tmp_path / "takes_de.py"
    path.write_text(TAKES_DE)
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(path))
    with pytest.raises(plugins.PluginError) as info:
        plugins.load_plugins()
    msg = str(info.value)
    assert "\n" not in msg and f"plug-in {path}:" in msg
    assert "'de' is already registered by metaopt.optimizers.de.DE; choose another name for MyDE" in msg
    assert msg.endswith(f"(line 5 of {path})"), msg  # the decorator's line in the plug-in, not ours


def test_a_plugin_whose_import_fails_names_its_file_and_line(tmp_path, monkeypatch):
    path = tmp_path / "bad_import.py"
    path.write_text("import numpy\nimport not_a_module_metaopt_test\n")
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(path))
    with pytest.raises(plugins.PluginError, match=r"No module named 'not_a_module_metaopt_test' "
                                                   rf"\(line 2 of {path}\)"):
        plugins.load_plugins()
    (tmp_path / "plugmod_metaopt_test.py").write_text("\nimport not_a_module_metaopt_test\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(plugins.PLUGINS_ENV, "plugmod_metaopt_test")
    with pytest.raises(plugins.PluginError, match=rf"line 2 of {tmp_path / 'plugmod_metaopt_test.py'}"):
        plugins.load_plugins()
    monkeypatch.setenv(plugins.PLUGINS_ENV, "no_such_plugin_module_metaopt")
    with pytest.raises(plugins.PluginError, match="no module of that name on sys.path"):
        plugins.load_plugins()


def test_missing_plugin_and_relative_paths(tmp_path, monkeypatch):
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(tmp_path / "nope.py"))
    with pytest.raises(plugins.PluginError, match="nope.py"):
        plugins.load_plugins()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(plugins.PLUGINS_ENV, "rel.py,json")
    plugins.absolute_plugin_paths()
    assert os.environ[plugins.PLUGINS_ENV] == f"{tmp_path / 'rel.py'},json"
