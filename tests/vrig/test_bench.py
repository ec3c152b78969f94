"""The virtual bench seen from the host and from the design model it runs.

The host side (``pipeline/rig`` outside its command modules) opens ports and
never starts a simulator; the compiled-firmware engine refuses a trial whose
design model it would not run (its own is compiled in from params.yaml).
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from pipeline.errors import UserError
from pipeline.model.params import params_from_dict
from pipeline.vrig.serve import firmware_ignores

from tests.paths import ROOT
COMMAND_MODULES: set[str] = set()   # the commands that start a bench live in pipeline/stages


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_host_side_of_the_rig_never_imports_the_virtual_bench():
    offenders = {p.name: sorted(m for m in _imports(p) if m.startswith("pipeline.vrig"))
                 for p in (ROOT / "pipeline/rig").glob("*.py") if p.name not in COMMAND_MODULES}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_firmware_ignores_the_identified_model_but_not_what_a_trial_frame_carries():
    data = {"friction": {"Cv": 0.0042, "Cc": 0.0085}, "control": {"smc": {"eta": 1.0}, "weight": 0.5},
            "rig": {"engine": "firmware"}}
    gains_only = {"friction": {"Cv": 0.0042, "Cc": 0.0085},
                  "control": {"smc": {"eta": 2.5}, "lqr": {"q_theta": 500.0}, "weight": 0.3},
                  "estimate": {"accel_psd": 0.02}, "rig": {"engine": "firmware"}}
    identified = {**gains_only, "friction": {"Cv": 0.0060, "Cc": 0.0085}, "motor": {"Ra": 2.5}}
    assert firmware_ignores(params_from_dict(data), None) == []
    assert firmware_ignores(params_from_dict(data), params_from_dict(gains_only)) == []          # gains (the LQR's from its weights), weight,
    #                                                          estimator: in every TRIAL
    assert firmware_ignores(params_from_dict(data), params_from_dict(identified)) == ["friction.Cv", "motor.Ra"]


def test_trial_on_the_firmware_engine_refuses_an_identified_model_in_one_line(tmp_path, monkeypatch, capsys):
    """`rwp trial --friction F` with rig.engine=firmware: exit 2 naming the ignored keys, nothing written.

    The refusal comes before simavr is started, so it needs no AVR toolchain.
    """
    from pipeline.cli import main

    monkeypatch.chdir(tmp_path)
    fit = tmp_path / "friction.json"
    fit.write_text(json.dumps({"Cv": 0.0060, "Cc": 0.0120}))          # a rebuilt bearing's friction
    rc = main(["trial", "--controller", "smc", "--repeats", "1", "--no-progress", "--friction", str(fit),
               "--set", "rig.engine=firmware", "--raw-dir", str(tmp_path / "raw"),
               "--processed-dir", str(tmp_path / "proc"), "--params", str(ROOT / "params.yaml")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "friction.Cc, friction.Cv" in err[0] and "rig.engine=python" in err[0], err
    assert not (tmp_path / "raw").exists() and not (tmp_path / "proc").exists()


def test_bench_source_says_which_virtual_rig_served_the_port():
    from pipeline.model.params import read_yaml
    from pipeline.vrig.serve import start_bench

    data = read_yaml(ROOT / "params.yaml")
    with start_bench(params_from_dict(data), engine="python", speed=0, seed=3) as server:
        assert server.source["kind"] == "virtual_rig" and server.source["seed"] == 3
        assert server.rig_id.startswith("VRIG")


def test_held_wheel_follows_the_first_order_motor_and_a_half_conducting_board_averages():
    """The one held-rod drive model: fully driven it is pipeline.model.motor's first-order step
    (K v (1 - exp(-t/tau))); conducting half of each step it settles where the averaged torque
    d (Kt/Ra)(v - Kv w) balances the bearing drag b w."""
    import math

    from pipeline.model.motor import first_order_constants
    from pipeline.model.params import params_from_dict, read_yaml
    from pipeline.model.plant import J2
    from pipeline.vrig.bench import RodAndWheels

    truth = params_from_dict(read_yaml(ROOT / "params.yaml"))
    mo, dt = truth.motor, truth.sim.dt
    rod = RodAndWheels(truth, dt)
    rod.x[:] = 0.3, 0.0, 0.0, 0.0
    n = round(0.2 / dt)
    rod.advance(0.0, 6.0, 0.0, 1.0, 0.3, n)
    K, tau = first_order_constants(rod.p[J2], mo.Kt, mo.Kv, mo.Ra, mo.b)
    # exact solution of the same linear ODE: only float rounding separates them
    assert rod.x[3] == pytest.approx(K * 6.0 * (1 - math.exp(-n * dt / tau)), rel=1e-9)
    assert rod.x[0] == 0.3 and rod.x[1] == 0.0 and rod.x[2] == 0.0       # held; wheel 1 open circuit
    drag = 0.5 * mo.Kt * mo.Kv / mo.Ra + mo.b                            # [N m s/rad], half conducting
    rod.advance(0.0, 6.0, 0.0, 0.5, 0.3, round(20 * rod.p[J2] / drag / dt))   # 20 time constants: settled
    w_inf = 0.5 * mo.Kt / mo.Ra * 6.0 / drag
    assert rod.x[3] == pytest.approx(w_inf, rel=1e-6)


def test_the_firmware_engine_finds_a_checkouts_build_from_any_install(tmp_path, monkeypatch):
    """RWP_FIRMWARE_BUILD, else the checkout an editable install runs from, else ./firmware/build
    (a non-editable install sits in site-packages, which has no firmware/)."""
    from pipeline.vrig import simavr_firmware as S

    monkeypatch.delenv(S.BUILD_ENV, raising=False)
    assert S.firmware_build_dir() == ROOT / "firmware" / "build"          # this checkout (editable)
    site = tmp_path / "site-packages"
    (site / "pipeline").mkdir(parents=True)
    monkeypatch.setattr(S, "ROOT", site)                                   # installed without its checkout
    monkeypatch.chdir(tmp_path)
    assert S.firmware_build_dir() == tmp_path / "firmware" / "build"
    monkeypatch.setenv(S.BUILD_ENV, str(tmp_path / "elsewhere"))
    assert S.firmware_build_dir() == tmp_path / "elsewhere"
    with pytest.raises(UserError) as err:
        S.Simulator()
    text = str(err.value)
    assert str(tmp_path / "elsewhere" / "sim" / "rwp_sim") in text and "RWP_FIRMWARE_BUILD" in text
    assert "make -C firmware sim" in text and "rig.engine=python" in text


def test_the_engines_are_the_schemas_in_the_bench_and_the_command_line():
    import argparse
    import importlib
    import typing

    from pipeline import cli
    from pipeline.model.params import ENGINES, Rig
    from pipeline.vrig import serve

    assert typing.get_args(Rig.__pydantic_fields__["engine"].annotation) == ENGINES == serve.ENGINES
    sub = argparse.ArgumentParser().add_subparsers()
    importlib.import_module(cli.COMMANDS["rig"][0]).register(sub)   # the module of `rwp rig`
    rig = next(a for a in sub.choices["rig"]._actions if isinstance(a, argparse._SubParsersAction))
    for what in ("sim", "calibrate", "check"):
        parser = rig.choices[what]
        assert tuple(next(a.choices for a in parser._actions if a.dest == "engine")) == ENGINES, what


def test_the_virtual_rigs_built_in_calibration_is_the_schemas_in_float32():
    import numpy as np

    from pipeline.model.params import Params, load_params
    from pipeline.vrig.python_firmware import RigConfig
    from tests.paths import ROOT

    nominal = RigConfig()
    p = Params()
    assert nominal == RigConfig.from_params(p, p.virtual_rig.rig_id)
    assert nominal.rad_per_count == float(np.float32(p.sensor.rad_per_count)) != p.sensor.rad_per_count
    other = load_params(ROOT / "params.yaml", ["sensor.pot_turns=10.0", "sensor.adc_bits=12", "control.rate_hz=250.0"])
    cfg = RigConfig.from_params(other, "VRIG-02")
    assert (cfg.rate_hz, cfg.adc_bits, cfg.rad_per_count) == (250, 12, float(np.float32(2 * np.pi * 10 / 4096)))
    with pytest.raises(UserError, match="whole number of Hz"):
        RigConfig.from_params(load_params(ROOT / "params.yaml", ["control.rate_hz=333.5"]), "VRIG-02")
