"""``rwp export`` (pipeline/stages/export.py): the identified plant as an importable python-control module,
A B C D as JSON and .mat that agree, with where they came from; bad input is one line and no output."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from pipeline.control.lqr import design
from pipeline.atomic_files import sha256
from pipeline.precision import rounded
from pipeline.model.linear import linearise
from pipeline.stages.common import compose_params
from tests import inprocess
from tests.paths import ROOT

FRICTION = ROOT / "data/processed/friction.json"
MOTOR = ROOT / "data/processed/motor.json"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "model"
    res = inprocess.rwp("export", "--friction", FRICTION, "--motor", MOTOR, "--out-dir", out, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    return out, res


def _module(path):
    spec = importlib.util.spec_from_file_location("rwp_plant_exported", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_module_json_and_mat_hold_the_identified_linearisation(exported):
    import control as ct
    from scipy.io import loadmat

    out, _ = exported
    lin = json.loads((out / "linear.json").read_text())
    composed = compose_params(ROOT / "params.yaml", FRICTION, MOTOR)
    want = linearise(composed.params)
    # the files hold every number at the project's written precision (pipeline.precision.rounded)
    np.testing.assert_array_equal(lin["A"], rounded(want.A.tolist()))
    mat = loadmat(out / "linear.mat")
    mod = _module(out / "rwp_plant.py")
    for key in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(mat[key], np.asarray(lin[key]))
        np.testing.assert_array_equal(np.asarray(mod.LINEAR[key]), np.asarray(lin[key]))
    # the nonlinear system's own numerical linearisation (Coulomb off: no slope at rest) is the same A, B;
    # python-control differentiates with a 1e-6 step, so 1e-6 of the largest entry is its resolution
    num = ct.linearize(mod.plant(), np.zeros(4), np.zeros(2), params={"Cc": 0.0})
    np.testing.assert_allclose(num.A, want.A, atol=1e-6 * np.abs(want.A).max())
    np.testing.assert_allclose(num.B, want.B, atol=1e-6 * np.abs(want.B).max())
    assert mod.linear().nstates == 4 and [s["unit"] for s in lin["states"]] == ["rad", "rad/s", "rad/s", "rad/s"]
    # the identified values, not the paper's: the fitted Cv is in the module's parameters
    assert mod.PARAMS["Cv"] == rounded(json.loads(FRICTION.read_text())["Cv"]) != 0.0031


def test_every_file_says_where_it_came_from(exported):
    out, res = exported
    lin = json.loads((out / "linear.json").read_text())
    src = lin["source"]
    assert src["fits"]["friction"]["file"] == str(FRICTION) and src["fits"]["friction"]["sha256"] == sha256(FRICTION)
    assert src["fits"]["motor"]["sha256"] == sha256(MOTOR)
    assert src["model"] == "lagrange" and src["allocation"] == "equal_torque"
    assert src["identified_values"]["friction.Cv"] == rounded(json.loads(FRICTION.read_text())["Cv"])
    assert lin["operating_point"]["x"] == [0.0] * 4 and "Coulomb" in lin["neglected"][0]
    mod = _module(out / "rwp_plant.py")
    assert mod.PROVENANCE["fits"]["motor"]["sha256"] == sha256(MOTOR)
    lqr = json.loads((out / "lqr.json").read_text())
    want = design(compose_params(ROOT / "params.yaml", FRICTION, MOTOR).params)
    assert [lqr["gains"]["k_theta"], lqr["gains"]["k_theta_dot"]] == rounded(list(want.gains))
    assert lqr["sampled"]["stable"] and lqr["source"]["fits"] == src["fits"]
    assert "k_theta" in res.stdout and res.stderr == ""


def test_a_broken_fit_is_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "friction.json"
    fit = json.loads(FRICTION.read_text())
    del fit["Cv"]
    bad.write_text(json.dumps(fit))
    out = tmp_path / "model"
    res = inprocess.rwp("export", "--friction", bad, "--motor", MOTOR, "--out-dir", out, cwd=ROOT)
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "Cv" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


def test_without_fits_it_warns_that_the_plant_is_the_nominal_one(tmp_path):
    res = inprocess.rwp("export", "--out-dir", tmp_path / "m", cwd=ROOT)
    assert res.returncode == 0
    assert res.stderr.count("\n") == 1 and "not an identified one" in res.stderr
    lin = json.loads((tmp_path / "m" / "linear.json").read_text())
    assert lin["source"]["data_source"].startswith("no identification")


def test_a_repeated_export_writes_the_same_bytes(exported, tmp_path):
    """No clock in any file (the .mat header's creation time is replaced): a second `dvc repro` in a
    fresh clone leaves the committed export as it was."""
    first, _ = exported
    again = tmp_path / "again"
    res = inprocess.rwp("export", "--friction", FRICTION, "--motor", MOTOR, "--out-dir", again, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    for name in ("rwp_plant.py", "linear.json", "linear.mat", "lqr.json"):
        assert (again / name).read_bytes() == (first / name).read_bytes(), name
    assert (again / "linear.mat").read_bytes().startswith(b"MATLAB 5.0 MAT-file, written by rwp export")


def test_a_mat_file_reads_back_its_variables_and_is_the_same_bytes_twice(tmp_path):
    import numpy as np
    from scipy.io import loadmat

    from pipeline.stages.export import MAT_DESCRIPTION, write_mat

    A = np.array([[0.0, 1.0], [25.0, -0.1]])
    write_mat(tmp_path / "a.mat", {"A": A, "Ts": 0.002})
    write_mat(tmp_path / "b.mat", {"A": A, "Ts": 0.002})
    data = (tmp_path / "a.mat").read_bytes()
    assert data == (tmp_path / "b.mat").read_bytes() and data.startswith(MAT_DESCRIPTION)
    back = loadmat(tmp_path / "a.mat")
    np.testing.assert_array_equal(back["A"], A)     # doubles stored as doubles: exact
    assert back["Ts"][0, 0] == 0.002
