"""The command line starts without loading the sub-commands it does not run."""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys

from pipeline import cli
from tests.paths import ROOT


def _registered(module: str) -> dict[str, str]:
    sub = argparse.ArgumentParser().add_subparsers()
    importlib.import_module(module).register(sub)
    return {a.dest: a.help for a in sub._choices_actions}


def test_the_command_table_names_every_sub_command_its_module_registers():
    # a sub-command added to a module but not to cli.COMMANDS would load every module at start
    table = {}
    for module in cli.COMMAND_MODULES:
        for name, help_ in _registered(module).items():
            table[name] = (module, help_)
    assert cli.COMMANDS == table


def test_help_and_version_load_no_sub_command_and_hash_no_sources():
    probe = (
        "import sys\n"
        "from pipeline import cli, _jitcache\n"
        "for argv in (['--help'], ['--version']):\n"
        "    try:\n"
        "        cli.main(argv)\n"
        "    except SystemExit:\n"
        "        pass\n"
        "heavy = ('numba', 'matplotlib', 'scipy', 'numpy', 'pandas', 'yaml')\n"
        "print(repr(sorted(m for m in sys.modules if m.split('.')[0] in heavy or m in cli.COMMAND_MODULES)))\n"
        "print(_jitcache.cache_dir.cache_info().currsize)\n")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    *_, loaded, hashed = out.stdout.strip().splitlines()
    assert loaded == "[]" and hashed == "0"


def test_a_sub_command_loads_only_its_own_module():
    probe = ("import sys, json\nfrom pipeline import cli\n"
             "try:\n    cli.main(['ports', '--help'])\nexcept SystemExit:\n    pass\n"
             "print(json.dumps(sorted(m for m in sys.modules if m in cli.COMMAND_MODULES)))\n")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    # its own module (and the helpers that module imports), no other sub-command's module
    assert "pipeline.stages.rig_command" in loaded
    assert not loaded & (set(cli.COMMAND_MODULES) - {"pipeline.stages.rig_command"}), loaded
