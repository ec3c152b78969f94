"""A rebuilt bearing: the pivot's friction changes, and `dvc repro` re-fits it, reports it and retunes on it.

The README's path after rebuilding a rig ("After rebuilding a rig"): save the
current fits as the previous fit, name them in ``params.yaml``
``report.previous_fit``, run ``dvc repro``. The virtual rig stands in for the
rebuilt rig: its hidden truth (``virtual_rig.truth.friction``) gets the
friction a rebuilt bearing showed, Cv 0.0042 -> 0.0060 N m s/rad and
Cc 0.0085 -> 0.0120 N m, and every stage from the capture to the report runs.

It runs in a copy of the working tree (tracked and untracked, not ignored,
files) with its own DVC cache, so the checkout and the shared cache are left
alone. The copy is made cheap where the story does not depend on it: the
robust tuning gets 4 Monte Carlo draws and one generation (the full search is
what takes most of a full ``dvc repro``'s 6-13 minutes), the trials 2 repeats
and the simulated trials 4; ``firmware_timing`` (the compiled firmware's cycle
counts, which no friction reaches) is frozen. The check uses only the ``rwp``
and ``dvc`` commands and the files they write: the fits' JSON, the tuning
YAML, the trial summaries, ``dvc.lock`` and the report.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pipeline.precision import RESULT_DIGITS, rounded

from tests.paths import ROOT
LAWS = ("pd", "smc", "pid")
# the rebuilt bearing's friction, as measured on a rebuilt rig [N m s/rad], [N m]
REBUILT = {"Cv": 0.0060, "Cc": 0.0120}
# The fit's stderr is one standard error (residual correlation included): if it is honest, a
# parameter lands beyond 3 of them with probability 0.3 %. The run is seeded, so this is one fixed
# draw; a bias or a stderr too small to cover it fails.
Z_MAX = 3.0
# A number the report prints (4 significant digits) read back: at least 3 of them agree.
PRINTED_REL = 5e-3
CHEAP_PARAMS = {
    "tune.draws": "4",        # Monte Carlo draws per candidate
    "tune.budget": "1",       # generations of differential evolution
    "tune.popsize": "3",      # x the tuned dimensions (2 at least): scipy wants 5 members or more
    "tune.validation.draws": "4",        # the draws the answer is settled on: 2 replicates of 2
    "tune.validation.replicates": "2",
    "tune.validation.shortlist": "2",
}
# the README's re-fit: the previous fit named, the rig rebuilt; then the cheap configuration
EDITS = {"report.previous_fit.friction": "data/previous_fit/friction.json",
         "report.previous_fit.motor": "data/previous_fit/motor.json",
         **{f"virtual_rig.truth.friction.{k}": repr(v) for k, v in REBUILT.items()}, **CHEAP_PARAMS}
CHEAP_COMMANDS = ((r"--repeats \d+", "--repeats 2"),     # two repeats: the trials' spread is defined
                  (r"--as-trial \d+", "--as-trial 4"))


KEY = re.compile(r"( *)([^\s#:-][^#:]*):(\s|$)")     # a mapping key's line: indent, key


def set_param(text: str, path: str, value: str) -> str:
    """``text`` (a params.yaml) with the scalar at the dotted ``path`` replaced, as an edit by hand would:
    the layout and the comments stay. ``KeyError`` naming the path when it is not there."""
    lines = text.splitlines(keepends=True)
    start, end, parent, line_no = 0, len(lines), -1, -1
    for key in path.split("."):
        line_no, child, own = -1, None, 0
        for i in range(start, end):
            m = KEY.match(lines[i])
            if not m or len(m.group(1)) <= parent:
                continue
            indent = len(m.group(1))
            child = indent if child is None else child
            if line_no < 0 and indent == child and m.group(2).strip() == key:
                line_no, own = i, indent
            elif line_no >= 0 and indent <= own:
                end = i
                break
        if line_no < 0:
            raise KeyError(f"params.yaml has no {path}")
        start, parent = line_no + 1, own
    m = re.match(r"(\s*[^#:]+:[ \t]*)([^#\n]*?)([ \t]*#[^\n]*)?(\n?)$", lines[line_no])
    assert m and m.group(2), f"params.yaml {path} is not a scalar: {lines[line_no]!r}"
    lines[line_no] = m.group(1) + value + (m.group(3) or "") + m.group(4)
    return "".join(lines)


def test_set_param_edits_one_nested_scalar_and_keeps_the_comments():
    text = "a:\n  c:\n    b: 2 # two\n  b: 1   # one\nb: 3\n"
    assert set_param(text, "a.c.b", "9") == "a:\n  c:\n    b: 9 # two\n  b: 1   # one\nb: 3\n"
    assert set_param(text, "a.b", "0.5") == "a:\n  c:\n    b: 2 # two\n  b: 0.5   # one\nb: 3\n"
    assert set_param(text, "b", "4").endswith("b: 4\n")
    with pytest.raises(KeyError, match="a.d"):
        set_param(text, "a.d", "1")


def test_the_rebuilt_rigs_edits_change_only_their_keys_of_params_yaml():
    text = (ROOT / "params.yaml").read_text()
    edited = text
    for path, value in EDITS.items():
        edited = set_param(edited, path, value)
    before, after = yaml.safe_load(text), yaml.safe_load(edited)
    for path, value in EDITS.items():
        node_b, node_a = before, after
        *parents, leaf = path.split(".")
        for k in parents:
            node_b, node_a = node_b[k], node_a[k]
        assert node_a[leaf] == yaml.safe_load(value)
        node_a[leaf] = node_b[leaf]
    assert after == before


def _copy_tree(dest: Path) -> None:
    """The working tree's tracked and untracked (not ignored) files, as a fresh clone would hold them
    plus the edits not yet committed; a git repository (DVC needs one) with no commit."""
    if shutil.which("git") is None:
        pytest.skip("git is not on PATH")
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=ROOT, capture_output=True, check=False)
    if listed.returncode != 0:
        pytest.skip(f"{ROOT} is not a git checkout")
    for rel in filter(None, listed.stdout.decode().split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel, follow_symlinks=False)
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)


def _run(cmd: list[str], cwd: Path, env: dict[str, str], say, log: list[str]) -> None:
    """Run ``cmd``, streaming its stage lines through ``say``; fail with the output's tail."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, bufsize=1)
    assert proc.stdout is not None
    for line in proc.stdout:
        log.append(line.rstrip())
        if line.startswith(("Running stage", "ERROR", "WARNING")) or "rwp: error" in line:
            say(f"[{time.perf_counter() - t0:5.0f} s] {line.rstrip()}")
    code = proc.wait()
    tail = "\n".join(log[-40:])
    assert code == 0, f"{' '.join(cmd)} exited {code}:\n{tail}"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]


@pytest.mark.slow
def test_rebuilt_bearing_friction_is_recovered_reported_and_retuned_on(tmp_path, capsys):
    def say(msg: str) -> None:
        with capsys.disabled():
            print(f"rebuilt rig: {msg}", flush=True)

    t_start, cpu_start = time.perf_counter(), os.times()
    work = tmp_path / "rig"
    _copy_tree(work)
    proc = work / "data" / "processed"
    old_params = yaml.safe_load((work / "params.yaml").read_text())
    # float(): PyYAML (YAML 1.1) reads an exponent without a dot, such as 7e-5, as a string
    old_truth = {k: float(old_params["virtual_rig"]["truth"]["friction"][k]) for k in REBUILT}
    assert all(old_truth[k] != v for k, v in REBUILT.items()), "params.yaml's truth is the rebuilt one already"
    for name in ("friction.json", "motor.json"):
        assert (proc / name).is_file(), f"data/processed/{name} (git-tracked) is missing: no previous fit"
    old_tunes = {law: yaml.safe_load((proc / "tune" / f"{law}_tuned.yaml").read_text()) for law in LAWS}

    # the README's steps: save the current fits as the previous fit, name them, change the rig
    prev = work / "data" / "previous_fit"
    prev.mkdir(parents=True)
    for name in ("friction.json", "motor.json"):
        shutil.copy2(proc / name, prev / name)
    text = (work / "params.yaml").read_text()
    for path, value in EDITS.items():
        text = set_param(text, path, value)
    (work / "params.yaml").write_text(text)
    stages = (work / "dvc.yaml").read_text()
    for pattern, repl in CHEAP_COMMANDS:
        stages = re.sub(pattern, repl, stages)
    (work / "dvc.yaml").write_text(stages)

    bin_dir = str(Path(sys.executable).parent)        # rwp, beside this interpreter
    env = {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", ""), "DVC_NO_ANALYTICS": "1"}
    dvc = [sys.executable, "-m", "dvc"]
    log: list[str] = []
    for args in (["config", "--local", "cache.dir", str(tmp_path / "dvc-cache")],
                 ["config", "--local", "core.site_cache_dir", str(tmp_path / "dvc-site")]):
        _run(dvc + args, work, env, say, log)
    if "firmware_timing" in (yaml.safe_load(stages).get("stages") or {}):
        _run(dvc + ["freeze", "firmware_timing"], work, env, say, log)
    say(f"dvc repro in {work} (truth Cv {REBUILT['Cv']}, Cc {REBUILT['Cc']})")
    _run(dvc + ["repro", "--no-run-cache"], work, env, say, log)
    _run(dvc + ["status"], work, env, say, log)
    assert any("up to date" in ln for ln in log[-3:]), "a second repro would run:\n" + "\n".join(log[-20:])

    # 1. the drop fit recovers the rebuilt friction within its own stderr, and tells it from the old
    fit = json.loads((proc / "friction.json").read_text())
    b = float(old_params["virtual_rig"]["truth"]["motor"]["b"])
    # free wheels: the rod's apparent viscous friction carries twice the wheels' bearing drag
    # (docs/model.md section 3); the drop runs with the motors off, so the wheels are free
    assert fit["wheels"] == "free", fit["wheels"]
    truth = {"Cv": REBUILT["Cv"] + 2 * b, "Cc": REBUILT["Cc"]}
    before = {"Cv": old_truth["Cv"] + 2 * b, "Cc": old_truth["Cc"]}
    for k in ("Cv", "Cc"):
        se = fit[f"{k}_stderr"]
        z_new, z_old = (fit[k] - truth[k]) / se, (fit[k] - before[k]) / se
        say(f"{k} = {fit[k]:.5g} +- {se:.2g}: z {z_new:+.2f} against the rebuilt truth {truth[k]:.5g}, "
            f"{z_old:+.1f} against the old {before[k]:.5g}")
        assert abs(z_new) < Z_MAX, (k, fit[k], se, truth[k])
        assert abs(z_old) > Z_MAX, (k, fit[k], se, before[k])

    # 2. the report shows the new values: metrics.json, the identification table, the re-fit section
    metrics = json.loads((work / "reports" / "metrics.json").read_text())
    previous = json.loads((prev / "friction.json").read_text())
    for k in ("Cv", "Cc"):
        row = metrics["identification"][k]
        assert row["identified"] == fit[k] and row["stderr"] == fit[f"{k}_stderr"], row
        assert row["truth"] == pytest.approx(truth[k], rel=1e-12), row
        assert row["previous"] == rounded(previous[k]), row
    refit = {r["parameter"]: r for r in metrics["summary"]["refit"]["parameters"]}
    for k in ("Cv", "Cc"):
        assert refit[k]["new"] == fit[k] and refit[k]["previous"] == rounded(previous[k]), refit[k]
        assert refit[k]["significant"] == "yes", refit[k]
    say(f"re-fit section: {metrics['summary']['refit'].get('why', '')}")
    report = (work / "reports" / "report.md").read_text()
    for k in ("Cv", "Cc"):
        rows = [ln for ln in report.splitlines() if ln.startswith(f"| {k} ")]
        assert rows, f"report.md has no table row for {k}"
        shown = _numbers(rows[0].split("|", 2)[2])
        for want in (fit[k], truth[k]):
            assert any(abs(x / want - 1) < PRINTED_REL for x in shown if x), (k, want, rows[0])

    # 3. the tuning reran on the new fit, and the trials run its gains
    lock = yaml.safe_load((work / "dvc.lock").read_text())["stages"]
    friction_md5 = hashlib.md5((proc / "friction.json").read_bytes()).hexdigest()
    drop_sha = _sha256(proc / "drop" / "drop.csv")
    plant = {k: float(old_params["plant"][k]) for k in ("m1", "m2", "g", "l")}
    v_max = float(old_params["motor"]["v_max"])
    G = (plant["m1"] - plant["m2"]) * plant["g"] * plant["l"] / 2      # docs/model.md section 1
    for law in LAWS:
        tuned = yaml.safe_load((proc / "tune" / f"{law}_tuned.yaml").read_text())
        ident = tuned["provenance"]["identified"]
        assert ident["friction"]["Cv"] == fit["Cv"] and ident["friction"]["Cc"] == fit["Cc"], ident["friction"]
        assert drop_sha in [s["sha256"] for s in ident["friction"]["sources"]]
        # the Monte Carlo draws spread friction by the new fit's uncertainty
        assert tuned["draws"]["validation"]["uncertainty"]["Cv"] == fit["Cv_stderr"]
        assert tuned["draws"]["validation"]["uncertainty"]["Cc"] == fit["Cc_stderr"]
        deps = {d["path"]: d["md5"] for d in lock[f"retune@{law}-tuned"]["deps"]}
        assert deps["data/processed/friction.json"] == friction_md5
        assert tuned["values"] != old_tunes[law]["values"], f"{law}: the tuned values are the old run's"
        # holding the rod from rest needs G sin(theta0) + Cc < 2 Kt V_max / Ra (docs/model.md
        # section 4): the tuning's bound is the rebuilt bearing's (1.8 % of G higher Cc: 1.4 deg)
        stall2 = 2 * ident["motor"]["Kt"] * v_max / ident["motor"]["Ra"]
        bound = tuned["region_of_attraction"]["physical_bound_deg"]
        # the bound is written at RESULT_DIGITS significant digits: half a unit of its last digit,
        # carried through the sine, is how far the file's bound may lie from the exact one
        half_unit = math.radians(0.5 * 10.0 ** (math.floor(math.log10(bound)) - (RESULT_DIGITS - 1)))
        rel = half_unit / math.tan(math.radians(bound)) + 1e-12
        assert math.sin(math.radians(bound)) * G == pytest.approx(stall2 - fit["Cc"], rel=rel), bound
        trial = json.loads((proc / "trial" / f"tuned_{law}.json").read_text())
        used = {f"control.{law}.{k}": v for k, v in trial["gains"].items()}
        common = used.keys() & tuned["values"].keys()
        assert common and all(used[k] == tuned["values"][k] for k in common), (trial["gains"], tuned["values"])
        assert trial["firmware_model"]["identified"]["friction.Cc"] == fit["Cc"]
        gains = ", ".join(f"{k.rsplit('.', 1)[-1]} {v:.4g}" for k, v in tuned["values"].items())
        say(f"{law} retuned: {gains}; "
            f"bound {bound:.2f} deg (was {old_tunes[law]['region_of_attraction']['physical_bound_deg']:.2f})")

    cpu = os.times()
    say(f"{time.perf_counter() - t_start:.0f} s wall, "
        f"{cpu.children_user + cpu.children_system - cpu_start.children_user - cpu_start.children_system:.0f} s "
        "CPU in the commands")
