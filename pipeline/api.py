"""The Python API: the rig, the fits and the simulator from a notebook or a script.

The command line's stages call the same functions; this module holds a connection open between
captures and hands back recordings and results as objects. ::

    from pipeline import api

    with api.Rig("sim") as rig:                  # the virtual rig; a serial port on hardware
        drop = rig.drop()
        steps = [rig.step(wheel=1, volts=v) for v in (6.0, 9.0, 12.0)]
    friction = api.fit_friction([drop])          # .summary(), .plot(), a table in Jupyter
    motor = api.fit_motor(steps, wheel=1)
    run = api.simulate("smc", friction=friction, motor=motor, theta0_deg=10)
    gains = api.tune("smc", friction=friction, motor=motor)   # .values, .cost, .equally_good

Every capture is written as the CLI writes it (``data/raw/<kind>/``, then ingested into
``data/processed/<kind>/``): nothing taken in a notebook is lost when the kernel stops.
"""

from __future__ import annotations

import contextlib
import dataclasses
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline import recording as rec_io
from pipeline.errors import RigError, UserError
from pipeline.model.params import Params
from pipeline.recording import Recording

PathLike = str | Path


def load_params(params: PathLike | Params | None = "params.yaml", **overrides: Any) -> Params:
    """Typed parameters from a params.yaml (the packaged defaults where it is absent), a
    :class:`Params` as it is, or None for the defaults; ``overrides`` as ``--set`` gives them,
    dotted keys with ``__`` for the dots (``control__smc__eta=8``)."""
    from pipeline.stages.common import compose_params

    if isinstance(params, Params) and not overrides:
        return params
    path = None if params is None or isinstance(params, Params) else Path(params)
    options = {k.replace("__", "."): v for k, v in overrides.items()}
    if isinstance(params, Params):
        from pipeline.model.params import with_values

        return with_values(params, options, "pipeline.api")
    if path is not None and not path.exists():
        path = None
    return compose_params(path, options=options).params


@dataclass(frozen=True)
class Capture:
    """One capture: the processed recording, where its raw and processed files are, and how the
    link went (frames received, lost, rejected; complete or why not)."""

    recording: Recording
    raw_path: Path
    received: int
    lost: int
    rejected: int
    complete: bool
    end_reason: str
    source: Mapping[str, Any]

    @property
    def path(self) -> Path:
        """The processed recording (what the fits and ``rwp fit`` read)."""
        return self.recording.path

    def frame(self):
        return self.recording.frame()

    def summary(self) -> str:
        state = "complete" if self.complete else f"INCOMPLETE ({self.end_reason})"
        return (f"{self.recording.meta.get('kind', '?')} on {self.source.get('kind', '?')}: {self.recording.n} samples, "
                f"{self.received} frames, {self.lost} lost, {self.rejected} rejected, {state}; {self.path}")

    def __repr__(self) -> str:
        return f"<Capture {self.summary()}>"

    def _repr_html_(self) -> str:
        return f"<p><code>{html.escape(self.summary())}</code></p>"

    def plot(self, ax=None):
        """The recorded angle (a drop or a trial) or wheel speed (a step) against time; the axes."""
        import matplotlib.pyplot as plt
        import numpy as np

        from pipeline import plotstyle

        r = self.recording
        name = next((c for c in ("theta_rad", "omega_rad_s") if c in r), None)
        if name is None:
            raise UserError(f"{self.path}: no angle or wheel speed to plot")
        with plotstyle.paper_style():
            if ax is None:
                _, ax = plt.subplots(figsize=(plotstyle.COLUMN_WIDTH_IN, plotstyle.HEIGHT_IN))
            y = np.degrees(r[name]) if name == "theta_rad" else r[name]
            ax.plot(r.t_s, y, **plotstyle.EXPERIMENTAL)
            ax.set_xlabel("Time [s]")
            ax.set_ylabel(r"$\theta$ [deg]" if name == "theta_rad" else r"$\omega$ [rad/s]")
            ax.set_title(self.path.name)
        return ax


class Rig:
    """A rig connection held open between captures: ``"sim"`` (the virtual rig, on a loopback
    socket, any OS) or a serial port (``/dev/ttyACM0``, ``COM3``) or pyserial URL.

    Parameters
    ----------
    port : ``"sim"`` or a port; default ``rig.port`` of ``params``
    params : a params.yaml path, a :class:`Params`, or None for the defaults
    out_root : where raw captures go (``<out_root>/<kind>/``)
    processed_root : where they are ingested to (``<processed_root>/<kind>/``)
    speed : the virtual rig's pace (rig seconds per wall second; 0 as fast as the host reads;
        default ``rig.speed``); a real rig runs in real time
    seed : the virtual rig's noise seed
    progress : a progress bar per capture
    """

    def __init__(self, port: str | None = None, params: PathLike | Params | None = "params.yaml", *,
                 out_root: PathLike = "data/raw", processed_root: PathLike = "data/processed",
                 speed: float | None = None, seed: int | None = None, progress: bool = False,
                 engine: str | None = None) -> None:
        self.params = load_params(params)
        self.port = str(port or self.params.rig.port)
        self.out_root, self.processed_root = Path(out_root), Path(processed_root)
        self.speed = float(self.params.rig.speed if speed is None else speed)
        self.seed, self.progress, self.engine = seed, progress, engine
        self._stack: contextlib.ExitStack | None = None
        self.hello = None

    def __enter__(self) -> Rig:
        from pipeline.rig.link import RigLink
        from pipeline.stages.rig_port import open_rig, rig_watch

        stack = contextlib.ExitStack()
        try:
            ser, source, server = stack.enter_context(
                open_rig(self.port, self.params, speed=self.speed, seed=self.seed, engine=self.engine))
            self._link, self._source, self._watch = RigLink(ser), source, rig_watch(server, self.speed)
            self.hello = self._link.handshake()
        except BaseException:
            stack.close()
            raise
        self._stack = stack
        return self

    def __exit__(self, *exc: object) -> None:
        stack, self._stack = self._stack, None
        if stack is not None:
            stack.close()

    def __repr__(self) -> str:
        h = self.hello
        state = f"{h.rig_id} firmware {h.firmware}, {h.rate_hz} Hz" if h else "closed"
        return f"<Rig {self.port}: {state}>"

    def drop(self, duration_s: float | None = None, *, hold_deg: float | None = None) -> Capture:
        """A drop test: the rod held at ``hold_deg`` from upright, released, its free swing recorded."""
        from pipeline.rig.capture import Request

        section = self.params.rig.drop
        return self._capture(Request("drop", _pick(duration_s, section.duration_s),
                                     hold_deg=_pick(hold_deg, section.hold_deg)))

    def step(self, wheel: int | None = None, volts: float | None = None, duration_s: float | None = None, *,
             pre_s: float | None = None) -> Capture:
        """A motor step: ``volts`` on ``wheel`` (1 or 2) after ``pre_s`` at rest, the wheel's speed recorded."""
        from pipeline.rig.capture import Request

        section = self.params.rig.step
        return self._capture(Request("step", _pick(duration_s, section.duration_s), motor=_pick(wheel, section.motor),
                                     volts=_pick(volts, section.volts), pre_s=_pick(pre_s, section.pre_s)))

    def trial(self, law: str | None = None, gains: Mapping[str, float] | None = None,
              duration_s: float | None = None, *, allocation: str | None = None) -> Capture:
        """A closed-loop trial of ``law`` (``pd``, ``smc``, ``pid``, ``lqr``) with ``gains`` over the
        params' (``control.<law>``), run by the rig's firmware."""
        from pipeline.control.controller import gains_of
        from pipeline.rig.capture import Request, trial_estimator

        section = self.params.rig.trial
        law = _pick(law, section.controller)
        params = self.params
        if gains:
            params = load_params(params, **{f"control__{law}__{k}": float(v) for k, v in gains.items()})
        return self._capture(Request("trial", _pick(duration_s, section.duration_s), law=law,
                                     allocation=allocation or params.control.allocation, weight=params.control.weight,
                                     gains=gains_of(params, law), window_deg=section.window_deg,
                                     hold_deg=section.hold_deg, **trial_estimator(params)))

    def _capture(self, req) -> Capture:
        from pipeline.rig.capture import capture, default_path
        from pipeline.rig.ingest import ingest

        if self._stack is None:
            raise UserError("the rig is not open: use it as `with Rig(...) as rig:`")
        path = default_path(self.out_root, req.kind, self.hello.rig_id)
        out = capture(self._link, self.hello, req, path, self._source, say=lambda m: None,
                      progress=self.progress, **self._watch)
        if out.interrupt is not None:
            raise out.interrupt
        if not out.complete:
            raise RigError(f"{out.path}: {out.problem or out.end_reason}; the raw recording is kept, marked incomplete")
        processed = ingest(out.path, processed_root=self.processed_root)
        return Capture(rec_io.read(processed), out.path, out.received, out.lost, out.rejected, out.complete,
                       out.end_reason, dict(self._source))


RecordingLike = Capture | Recording | PathLike

# the values each fit states first, with their units
FRICTION_KEYS = (("Cv", "N m s/rad"), ("Cc", "N m"), ("Cq", "N m s^2/rad^2"), ("I", "kg m^2"), ("G_over_I", "1/s^2"))
MOTOR_KEYS = (("K", "rad/(V s)"), ("tau", "s"), ("dead_time", "s"), ("Kt", "N m/A"), ("Ra", "ohm"), ("b", "N m s/rad"))


class Fit(Mapping):
    """A fit's result: ``.result``, the typed fit the command line writes
    (:class:`~pipeline.identify.fit_results.FrictionFit` or ``MotorFit``), also read as the file's
    mapping (``fit["Cv"]``, ``fit["verdict"]``, every key of the file); the recordings it was
    fitted to; ``.summary()``, ``.plot()`` and a table in Jupyter. ``.write(path)`` writes the
    file ``rwp fit`` writes, for ``rwp simulate --friction/--motor`` and the pipeline's stages."""

    def __init__(self, kind: str, result: Any, recordings: list[Recording]) -> None:
        from pipeline.identify.fit_results import FrictionFit, MotorFit
        from pipeline.precision import rounded

        cls = FrictionFit if kind == "friction" else MotorFit
        doc = result.to_dict() if hasattr(result, "to_dict") else dict(result)
        # at the written precision: the fit in hand and its file give the same model, to the bit
        self.kind, self.recordings = kind, recordings
        self.result = cls.from_dict(rounded(doc)) if hasattr(result, "to_dict") else None
        if self.result is not None:    # the checks' typed findings, which the file holds only as words
            extra = ("judgement",) if kind == "friction" else ("findings",)
            self.result = dataclasses.replace(self.result, **{k: getattr(result, k) for k in extra})
        self._result = self.result.to_dict() if self.result is not None else rounded(doc)

    def __getitem__(self, key: str) -> Any:
        return self._result[key]

    def __iter__(self):
        return iter(self._result)

    def __len__(self) -> int:
        return len(self._result)

    @property
    def keys_shown(self) -> tuple[tuple[str, str], ...]:
        return FRICTION_KEYS if self.kind == "friction" else MOTOR_KEYS

    def values(self) -> dict[str, tuple[float, float | None, str]]:  # type: ignore[override]
        """The fit's stated values: ``name -> (value, standard error or None, unit)``."""
        out = {}
        for k, unit in self.keys_shown:
            if self._result.get(k) is not None:
                out[k] = (float(self._result[k]), self._result.get(f"{k}_stderr"), unit)
        return out

    def summary(self) -> str:
        """One line: the model, the verdict and why, each value with its standard error."""
        r = self._result
        parts = [f"{k} = {v:.5g}" + (f" +- {se:.2g}" if se is not None else "") + f" {u}"
                 for k, (v, se, u) in self.values().items()]
        why = f" ({r['verdict_reason']})" if r.get("verdict") != "good" and r.get("verdict_reason") else ""
        return f"{self.kind} fit, model {r.get('model', '?')}, verdict {r.get('verdict', '?')}{why}: " + ", ".join(parts)

    def __repr__(self) -> str:
        return f"<Fit {self.summary()}>"

    def _repr_html_(self) -> str:
        r = self._result
        rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{v:.5g}</td><td>{'' if se is None else f'{se:.2g}'}</td>"
                       f"<td>{html.escape(u)}</td></tr>" for k, (v, se, u) in self.values().items())
        reason = html.escape(str(r.get("verdict_reason") or ""))
        return (f"<p><b>{html.escape(self.kind)} fit</b>, model <code>{html.escape(str(r.get('model', '?')))}</code>, "
                f"verdict <b>{html.escape(str(r.get('verdict', '?')))}</b>{': ' + reason if reason else ''}</p>"
                f"<table><tr><th>value</th><th></th><th>stderr</th><th>unit</th></tr>{rows}</table>")

    def plot(self):
        """The recordings against the fitted model, residuals below (the report's figures): a list
        of figures for a friction fit (one per drop), one figure for a motor fit."""
        from pipeline.identify.figures import drop_figure, step_figure

        if self.kind == "friction":
            return [drop_figure(self._result, rec, drop) for rec, drop in zip(self.recordings, self._result["drops"])]
        return step_figure(self._result, self.recordings)

    def write(self, path: PathLike) -> Path:
        """The fit's JSON at ``path`` (atomically, at the project's written precision)."""
        from pipeline.atomic_files import write_json

        write_json(path, self._result)
        return Path(path)


def _recordings(items: Sequence[RecordingLike] | RecordingLike, reader) -> list[Recording]:
    if isinstance(items, (Capture, Recording, str, Path)):
        items = [items]
    out = []
    for item in items:
        if isinstance(item, Capture):
            item = item.path
        out.append(item if isinstance(item, Recording) else reader(item))
    if not out:
        raise UserError("no recordings to fit")
    return out


def fit_friction(drops: Sequence[RecordingLike] | RecordingLike, params: PathLike | Params | None = "params.yaml",
                 *, model: str | None = None) -> Fit:
    """Viscous and Coulomb friction (and quadratic drag, by model choice) from drop tests: the
    function ``rwp fit friction`` calls, with ``identify.friction`` of ``params``."""
    from pipeline.identify.config import load_identify
    from pipeline.identify.friction import fit_friction as fit
    from pipeline.identify.fit_recordings import read_drop

    p = load_params(params)
    recs = _recordings(drops, read_drop)
    out = fit(recs, p, load_identify(p).friction, model=model)
    return Fit("friction", dataclasses.replace(out, parameters=_provenance(params)), recs)


def fit_motor(steps: Sequence[RecordingLike] | RecordingLike, wheel: int | None = None,
              params: PathLike | Params | None = "params.yaml", *, ra_measured: float | None = None) -> Fit:
    """``K``, ``tau`` (and ``Ra``, ``Kt``, ``b`` from them) from motor steps: the function
    ``rwp fit motor`` calls. ``wheel`` defaults to the recordings' sidecars."""
    from pipeline.identify.config import load_identify
    from pipeline.identify.motor_fit import fit_motor as fit
    from pipeline.identify.fit_recordings import read_step, step_wheel

    p = load_params(params)
    recs = _recordings(steps, read_step)
    settings = load_identify(p)
    ra = ra_measured if ra_measured is not None else (settings.ra_measured or None)
    out = fit(recs, p, step_wheel(recs, wheel), ra_measured=ra, settings=settings.motor)
    return Fit("motor", dataclasses.replace(out, parameters=_provenance(params)), recs)


def _provenance(params: PathLike | Params | None) -> dict[str, Any]:
    from pipeline.atomic_files import library_versions

    where = "a Params object" if isinstance(params, Params) else str(params or "the packaged defaults")
    return {"from": "pipeline.api", "params": where, "libraries": library_versions()}


def identified(params: PathLike | Params | None = "params.yaml", friction: Fit | PathLike | None = None,
               motor: Fit | PathLike | None = None, **overrides: Any) -> Params:
    """``params`` with the fits' values applied (as ``--friction`` and ``--motor`` apply them)."""
    from pipeline.model.fit_overrides import identified_overrides, read_fit
    from pipeline.model.params import with_values

    p = load_params(params, **overrides)

    def as_dict(fit: Fit | PathLike | None) -> dict | None:
        if fit is None or isinstance(fit, Fit):
            return None if fit is None else dict(fit)
        return read_fit(Path(fit))

    fr, mo = as_dict(friction), as_dict(motor)
    if fr is None and mo is None:
        return p
    return with_values(p, identified_overrides(p, fr, mo), "identified")


def simulate(law: str, params: PathLike | Params | None = "params.yaml", *, friction: Fit | PathLike | None = None,
             motor: Fit | PathLike | None = None, theta0_deg: float | None = None, **overrides: Any):
    """One closed-loop simulation of ``law`` on ``params`` (with the fits' values when given):
    the simulator ``rwp simulate`` runs. Returns its :class:`~pipeline.sim.runner.SimResult`
    (every channel on the ``dt`` grid, ``.metrics``)."""
    from pipeline.sim.runner import simulate as run

    return run(identified(params, friction, motor, **overrides), law, theta0_deg=theta0_deg)


def tune(law: str, mode: str = "tuned", params: PathLike | Params | None = "params.yaml", *,
         friction: Fit | PathLike | None = None, motor: Fit | PathLike | None = None,
         estimator: PathLike | None = None, **overrides: Any):
    """The robust tuning ``rwp tune`` runs (``tune:`` of ``params``, on the fits' model): mode
    ``tuned`` (gains, estimator and rest together) or ``paper`` (the paper's gains; the estimator
    alone). Returns the :class:`~pipeline.tune.tuned_file.TunedGains` the command writes
    (``.values``, ``.cost``, ``.equally_good``; ``pipeline.tune.tuned_file.write(path, it)``).
    A full search takes tens of seconds of CPU; ``tune__draws=8, tune__validation__draws=16``
    (and the like) make a quick one."""
    import tempfile

    from pipeline.stages.common import compose_params
    from pipeline.stages.tune import tune_gains, tune_options
    from pipeline.tune import tuned_file

    base = load_params(params, **overrides)
    options = {**tune_options(base, mode), **{k.replace("__", "."): v for k, v in overrides.items()}}
    with tempfile.TemporaryDirectory(prefix="rwp-api-") as tmp:
        files = {}
        for name, fit in (("friction", friction), ("motor", motor)):
            if isinstance(fit, Fit):
                files[name] = fit.write(Path(tmp) / f"{name}.json")
            elif fit is not None:
                files[name] = Path(fit)
        path = params if isinstance(params, (str, Path)) and Path(params).exists() else None
        if isinstance(params, Params):
            import yaml

            path = Path(tmp) / "params.yaml"
            path.write_text(yaml.safe_dump(params.to_file_dict(), sort_keys=False))
        composed = compose_params(path, files.get("friction"), files.get("motor"),
                                  [estimator] if estimator else [], options=options)
        gains = tune_gains(composed, law, mode, params_file=str(path or "the packaged defaults"))
        # at the written precision, as the file gives it: the gains in hand are the file's
        tuned_file.write(Path(tmp) / "tune.yaml", gains)
        return tuned_file.read(Path(tmp) / "tune.yaml")


def _pick(value: Any, default: Any) -> Any:
    return default if value is None else value


def read(path: PathLike) -> Recording:
    """A recording (a processed capture, or any CSV with a sidecar in the project's schema)."""
    return rec_io.read(path)


__all__ = ["Capture", "Fit", "Rig", "fit_friction", "fit_motor", "identified", "load_params", "read", "simulate",
           "tune"]
