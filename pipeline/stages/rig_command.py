"""``rwp ports``, ``rwp rig sim``, ``rwp capture drop|step|trial|recover``, ``rwp ingest``."""

from __future__ import annotations

import argparse
import json
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any

from pipeline.stages import common
from pipeline.stages.rig_port import open_rig, rig_watch
from pipeline.control.controller import gains_of
from pipeline.errors import EXIT_OK, EXIT_RIG, RigError, UserError, interrupt_code
from pipeline.model.params import ALLOCATIONS, CONTROLLERS, ENGINES
from pipeline.atomic_files import check_output
from pipeline.rig.rawfile import RawWriter, meta_path, recover

TRANSPORTS = ("socket", "pty")      # pipeline.vrig.transport.TRANSPORTS: socket on any OS, pty on POSIX


def _speed(text: str) -> float:
    if text in ("max", "0"):
        return 0.0
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: a number, or max") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be positive (or max)")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ports", help="list serial ports", description="List serial ports (a rig on USB "
                       "shows up as /dev/ttyACM* or /dev/ttyUSB*); --port sim is the virtual rig.")
    p.set_defaults(func=run_ports)

    _register_rig(sub)
    _register_capture(sub)
    _register_ingest(sub)


def _register_rig(sub: argparse._SubParsersAction) -> None:
    """``rwp rig calibrate|check|sim``."""
    rig = sub.add_parser("rig", help="the rig itself: calibrate it, check it, or serve the virtual one",
                         description="The rig itself (a serial port, or --port sim): calibrate its pot, "
                                     "check its wiring and link, or serve the virtual rig for other "
                                     "programs.").add_subparsers(dest="rig_command", metavar="WHAT", required=True)
    from pipeline.stages.operator import register_rig

    register_rig(rig, _speed)         # rig calibrate, rig check
    p = rig.add_parser("sim", help="serve the virtual rig on a local socket (or a pty) for other programs",
                       description="Serve a virtual rig (same protocol, modes and safety as the firmware; "
                                   "simulated physics) and print its port: a socket://127.0.0.1:PORT URL "
                                   "(any OS; pyserial opens it, as --port does), or with --transport pty a "
                                   "pseudo-terminal any serial program opens (Linux, macOS).")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="N|max",
                   help="N times real time (default 1); max = as fast as the host reads")
    p.add_argument("--seed", type=int, help="noise and operator seed (default rig.seed)")
    p.add_argument("--print-port", action="store_true", help="print only the port path (for scripts)")
    p.add_argument("--for", dest="for_s", type=common.positive_float, metavar="S", help="stop after S seconds of wall time")
    p.add_argument("--engine", choices=ENGINES, help="python, or firmware: the compiled firmware/build/"
                   "rwp.elf in simavr (make -C firmware sim); default rig.engine")
    p.add_argument("--transport", choices=TRANSPORTS, default="socket",
                   help="socket (default; any OS) or pty (a /dev/pts device; Linux, macOS)")
    p.add_argument("--tcp-port", type=int, default=0, metavar="N",
                   help="socket: the TCP port on 127.0.0.1 (default: any free one, printed)")
    common.add_params_args(p)
    p.set_defaults(func=run_sim)


def _register_capture(sub: argparse._SubParsersAction) -> None:
    """``rwp capture drop|step|trial|recover``."""
    cap = sub.add_parser("capture", help="record a drop test, motor step or trial from the rig",
                         description="Record a drop test, a motor step or a trial from the rig (a serial "
                                     "port, a socket:// URL, or sim for the virtual rig) into data/raw/, "
                                     "or finalise what a crash left partial (recover).")
    kinds = cap.add_subparsers(dest="kind", metavar="KIND", required=True)
    for kind, text in (("drop", "drop test: motors off, the rod released from horizontal"),
                       ("step", "motor step: rod clamped, a voltage step on one motor"),
                       ("trial", "closed-loop trial of a controller")):
        p = kinds.add_parser(kind, help=text, description=f"Capture a {text}.")
        common.add_port_arg(p)
        p.add_argument("--duration", type=common.positive_float, metavar="S", help=f"length of the mode [s] (default rig.{kind}.duration_s)")
        p.add_argument("--out", type=Path, metavar="FILE.csv", help="destination (default "
                       "data/raw/<kind>/<UTC time>_<rig>.csv); never overwritten")
        p.add_argument("--out-root", type=Path, default=Path("data/raw"), metavar="DIR")
        p.add_argument("--speed", type=_speed, metavar="N|max", help="virtual rig pace (default 1 = real time)")
        p.add_argument("--seed", type=int, help="virtual rig seed (default rig.seed)")
        p.add_argument("--engine", choices=ENGINES, help="virtual rig engine (default rig.engine)")
        p.add_argument("--yes", action="store_true", help="do not wait for Enter before starting")
        common.add_progress_arg(p, "progress bar or live readout")
        p.add_argument("--from-params", action="store_true",
                       help="the pipeline's capture (dvc stages): speed from rig.speed; on hardware a new "
                            "archive file under --out-root copied to --out, or rig.<kind>.file reused")
        if kind == "drop":
            p.add_argument("--hold-deg", type=float, help="virtual operator's hold angle [deg] (default 90)")
        if kind == "step":
            p.add_argument("--motor", type=int, choices=(1, 2), help="motor to step (default 2)")
            p.add_argument("--volts", type=float, help="step voltage [V] (default 6)")
            p.add_argument("--pre", type=float, metavar="S", help="0 V lead-in [s] (default 1)")
        if kind == "trial":
            p.add_argument("--controller", choices=CONTROLLERS, help="law (default smc); gains from params")
            p.add_argument("--allocation", choices=ALLOCATIONS, help="default control.allocation")
            p.add_argument("--window-deg", type=float, help="start window [deg] (default 10)")
            p.add_argument("--hold-deg", type=float, help="virtual operator's hold angle [deg] (default 5)")
        common.add_params_args(p)
        p.set_defaults(func=run_capture)
    p = kinds.add_parser("recover", help="finalise recordings a crash left partial (marked incomplete)",
                         description="Finalise the partial files of captures that a crash, a power cut or "
                                     "a killed process left behind: every whole row written is kept, the "
                                     "recording is marked incomplete in its .meta.json. A partial file "
                                     "whose capture is still running (its lock held) is left alone. "
                                     "Every capture runs this on its --out-root first.")
    p.add_argument("folder", type=Path, nargs="?", default=Path("data/raw"),
                   help="where to look, sub-folders included (default data/raw)")
    p.set_defaults(func=run_recover)


def _register_ingest(sub: argparse._SubParsersAction) -> None:
    """``rwp ingest``: the rig's raw captures, or another lab's log."""
    p = sub.add_parser("ingest", help="raw recordings to data/processed/",
                       description="Convert raw captures (with their sidecars) into the recording schema "
                                   "(t_s, theta_rad, v_alpha_V, v_beta_V, omega_rad_s, ...: README, "
                                   "'Recordings: columns and units'). With --columns, another lab's log "
                                   "(any delimited text) instead: a drop test needs t_s [s] (or --rate) and "
                                   "theta_rad [rad, 0 = upright, pi = hanging]; a motor step t_s, voltage_V [V] "
                                   "and omega_rad_s [rad/s].",
                       epilog="e.g. rwp ingest galileo.csv --columns t_s=Time,theta=Angle --angle-unit deg "
                              "--zero hanging; rwp ingest swing.txt --skip-rows 2 --no-header --columns theta=1 "
                              "--angle-unit deg --zero hanging --rate 976.5625")
    p.add_argument("raw", type=Path, nargs="+", metavar="RAW.csv")
    p.add_argument("--out", type=Path, metavar="FILE.csv", help="destination (one input only)")
    p.add_argument("--processed-root", type=Path, default=Path("data/processed"), metavar="DIR")
    g = p.add_argument_group("another logger's file (pipeline/rig/foreign.py)")
    g.add_argument("--columns", metavar="NAME=COL,...",
                   help="map the log's columns (header names, or numbers from 1) to the schema: t_s, theta, "
                        "omega, voltage, e.g. t_s=Time,theta=Angle")
    g.add_argument("--angle-unit", choices=("deg", "rad", "counts"), help="the log's angle unit (default deg)")
    g.add_argument("--counts-per-rev", type=common.positive_float, metavar="N", help="with --angle-unit counts")
    g.add_argument("--zero", choices=("upright", "hanging"),
                   help="where the log's angle reads 0 (default upright; hanging: theta_rad = pi + angle)")
    g.add_argument("--angle-scale", type=common.positive_float, metavar="K",
                   help="multiply the log's angles by K first (a logger's wrong counts per degree); default 1")
    g.add_argument("--rate", type=common.positive_float, metavar="HZ",
                   help="sample rate of a log without time stamps: t_s = row / HZ")
    g.add_argument("--time-unit", choices=("s", "ms", "us"), help="unit of the time column (default s)")
    g.add_argument("--speed-unit", choices=("rad/s", "rpm", "deg/s"), help="unit of omega (default rad/s)")
    g.add_argument("--skip-rows", type=int, default=0, metavar="N", help="lines before the header (or the data)")
    g.add_argument("--no-header", action="store_true", help="the log has no header row: columns by number")
    p.set_defaults(func=run_ingest)


# --------------------------------------------------------------------------- handlers

def run_ports(args: argparse.Namespace) -> int:
    from serial.tools import list_ports

    from pipeline.stages.operator import uno_name

    ports = sorted(list_ports.comports(), key=lambda p: p.device)
    for port in ports:
        uno = uno_name(port.vid, port.pid)
        mark = f"\t<- likely the rig: {uno}" if uno else ""
        print(f"{port.device}\t{port.description or ''}\t{port.hwid or ''}{mark}")
    if not ports:
        print("no serial ports found", file=sys.stderr)
    print("(--port sim runs the virtual rig)", file=sys.stderr)
    return 0


def run_sim(args: argparse.Namespace) -> int:
    from pipeline.vrig.bench import spec_of
    from pipeline.vrig.serve import start_bench
    from pipeline.vrig.transport import open_transport

    if not 0 <= args.tcp_port <= 65535:
        raise UserError(f"--tcp-port {args.tcp_port}: must lie in 0..65535 (0: any free port)")
    if args.tcp_port and args.transport != "socket":
        raise UserError("--tcp-port is the socket's port: it needs --transport socket")
    params = common.compose(args).params
    spec = spec_of(params, seed=args.seed)
    pace = "as fast as the host reads" if args.speed == 0 else f"{args.speed:g} x real time"
    engine = args.engine or params.rig.engine
    transport = open_transport(args.transport, tcp_port=args.tcp_port)
    try:
        server = start_bench(params, engine=engine, speed=args.speed, seed=args.seed, transport=transport)
    except BaseException:
        transport.close()
        raise
    what = f"virtual rig {server.rig_id}" + (" (firmware/build/rwp.elf in simavr)" if engine == "firmware" else "")
    if args.print_port:
        print(server.path, flush=True)
    else:
        print(f"{what} on {server.path} ({spec.cfg.rate_hz} Hz, {pace}, seed {spec.seed}); Ctrl-C stops it",
              flush=True)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    t_end = time.monotonic() + args.for_s if args.for_s else None
    try:
        while t_end is None or time.monotonic() < t_end:
            time.sleep(0.1)
            if server.error is not None:
                raise RigError(f"the virtual rig's engine stopped ({server.error!r}); the port is closed: "
                               f"start it again (a simavr engine: check `make -C firmware sim`)")
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return 0


def _request(args: argparse.Namespace, params):
    """The capture's request: the flags, else params.yaml's ``rig.<kind>`` (defaults: the schema's)."""
    from pipeline.rig.capture import Request

    kind = args.kind
    section = getattr(params.rig, kind)

    def pick(flag: str | None, key: str) -> Any:
        value = getattr(args, flag, None) if flag else None
        return value if value is not None else getattr(section, key)

    duration = pick("duration", "duration_s")
    if kind == "drop":
        return Request("drop", duration, hold_deg=pick("hold_deg", "hold_deg"))
    if kind == "step":
        return Request("step", duration, motor=pick("motor", "motor"), volts=pick("volts", "volts"),
                       pre_s=pick("pre", "pre_s"))
    from pipeline.rig.capture import trial_estimator

    law = pick("controller", "controller")
    allocation = args.allocation or params.control.allocation
    return Request("trial", duration, law=law, allocation=allocation, weight=params.control.weight,
                   gains=gains_of(params, law), window_deg=pick("window_deg", "window_deg"),
                   hold_deg=pick("hold_deg", "hold_deg"), **trial_estimator(params))


def run_capture(args: argparse.Namespace) -> int:
    from pipeline.rig.capture import capture, default_path, to_operator
    from pipeline.rig.link import RigLink

    params = common.compose(args).params
    rig = params.rig
    port = str(args.port or rig.port)
    speed = args.speed if args.speed is not None else (rig.speed if args.from_params else 1.0)
    seed = args.seed
    req = _request(args, params)
    # A pipeline stage on hardware records a new archive file and hands the stage a copy,
    # or, with rig.<kind>.file set, only copies that earlier recording (no re-capture).
    hardware_stage = args.from_params and port != "sim"
    earlier = getattr(rig, args.kind).file.strip() if args.kind != "trial" else ""
    if hardware_stage and earlier:
        return _copy_recording(Path(earlier), args.out)
    # every destination is checked before the rig is opened (a raw file is never overwritten)
    if args.out is not None:
        check_output(args.out, overwrite=hardware_stage)
        if not hardware_stage:
            RawWriter.check(args.out)
    check_output(Path(args.out_root) / req.kind / "x.csv")
    busy: list[tuple[Path, str]] = []
    for stale in recover(args.out_root, busy):
        print(f"rwp: recovered an interrupted capture as incomplete: {stale}", file=sys.stderr)
    for partial, holder in busy:
        print(f"rwp: left alone {partial}: a capture still writing it ({holder})", file=sys.stderr)
    interactive = port != "sim" and not args.yes and sys.stdin.isatty()
    with open_rig(port, params, speed=speed, seed=seed, engine=args.engine) as (ser, source, _server):
        link = RigLink(ser)
        hello = link.handshake()
        if args.out is not None and not hardware_stage:
            path = args.out
        else:
            path = default_path(args.out_root, req.kind, hello.rig_id)
        print(f"{hello.rig_id} firmware {hello.firmware}, {hello.rate_hz} Hz, "
              f"{hello.rad_per_count:.6g} rad/count, upright {hello.upright_counts:g}", file=sys.stderr)
        from pipeline.rig.readout import capture_live

        live, prompt = capture_live(link, hello, req, enabled=not args.no_progress)
        out = capture(link, hello, req, path, source, prompt=prompt if interactive else None,
                      say=to_operator, progress=not args.no_progress, live=live,
                      **rig_watch(_server, speed))
    if hardware_stage and args.out is not None and out.complete:
        _copy_recording(out.path, args.out)
    state = "complete" if out.complete else f"INCOMPLETE ({out.end_reason})"
    print(f"{out.path}: {out.received} frames, {out.lost} lost, {out.rejected} rejected, {state}")
    if out.problem and not out.complete:
        print(f"rwp: {out.problem}; the recording is kept, marked incomplete", file=sys.stderr)
    if out.interrupt is not None:
        return interrupt_code(out.interrupt)
    return EXIT_OK if out.complete else EXIT_RIG


def _copy_recording(src: Path, dst: Path | None) -> int:
    """The pipeline's copy of a hardware recording (the archive itself stays untouched)."""
    if dst is None:
        raise UserError("--from-params with rig.<kind>.file needs --out")
    if not src.exists() or not meta_path(src).exists():
        raise UserError(f"{src}: no such raw recording (with its .meta.json)")
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    shutil.copyfile(meta_path(src), meta_path(dst))
    print(f"{dst}: copy of {src}")
    return 0


def run_recover(args: argparse.Namespace) -> int:
    if not Path(args.folder).is_dir():
        raise UserError(f"{args.folder}: no such folder")
    busy: list[tuple[Path, str]] = []
    done = recover(args.folder, busy)
    for path in done:
        print(f"{path}: recovered (incomplete)")
    for partial, holder in busy:
        print(f"{partial}: left alone, a capture is still writing it ({holder})", file=sys.stderr)
    if not done and not busy:
        print(f"{args.folder}: nothing to recover", file=sys.stderr)
    return 0


def run_ingest(args: argparse.Namespace) -> int:
    from pipeline.rig.ingest import ingest

    if args.out is not None and len(args.raw) > 1:
        raise UserError("--out takes one input; use --processed-root for several")
    foreign = ("angle_unit", "counts_per_rev", "zero", "angle_scale", "rate", "time_unit", "speed_unit")
    if args.columns is not None or args.no_header or args.skip_rows:
        return _ingest_foreign(args)
    given = [f"--{k.replace('_', '-')}" for k in foreign if getattr(args, k) is not None]
    if given:
        raise UserError(f"{' '.join(given)}: for another logger's file, with --columns (a raw capture's sidecar "
                        "says all of that)")
    for raw in args.raw:
        out = ingest(raw, args.out, args.processed_root)
        print(f"{out}")
        fixed = json.loads(meta_path(out).read_text()).get("repaired")
        if fixed:
            print(f"rwp: warning: {raw}: {fixed['duplicate_rows_dropped']} repeated rows dropped (lines "
                  f"{', '.join(map(str, fixed['lines'][:5]))}{', ...' if len(fixed['lines']) > 5 else ''})",
                  file=sys.stderr)
    return 0


def _ingest_foreign(args: argparse.Namespace) -> int:
    from pipeline.rig.foreign import ForeignFormat, ingest_foreign, parse_columns

    if args.columns is None:
        raise UserError("--no-header and --skip-rows read another logger's file: give --columns too")
    if args.skip_rows < 0:
        raise UserError(f"--skip-rows {args.skip_rows}: must be 0 or more")
    fmt = ForeignFormat(columns=parse_columns(args.columns), angle_unit=args.angle_unit or "deg",
                        zero=args.zero or "upright", rate_hz=args.rate, angle_scale=args.angle_scale or 1.0,
                        counts_per_rev=args.counts_per_rev, time_unit=args.time_unit or "s",
                        speed_unit=args.speed_unit or "rad/s", skip_rows=args.skip_rows, header=not args.no_header)
    for log in args.raw:
        print(f"{ingest_foreign(log, fmt, args.out, args.processed_root)}")
    return 0
