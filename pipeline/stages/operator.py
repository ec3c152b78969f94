"""``rwp rig calibrate`` and ``rwp rig check``: the operator's tools at the rig; the USB ids ``rwp ports`` marks."""

from __future__ import annotations

import argparse
import sys

from pipeline.stages import common

# USB VID:PID of Arduino Unos and the USB-serial chips of common clones (pyserial's list_ports).
UNO_USB_IDS = {
    (0x2341, 0x0043): "Arduino Uno R3",
    (0x2341, 0x0001): "Arduino Uno",
    (0x2A03, 0x0043): "Arduino Uno (arduino.org)",
    (0x1A86, 0x7523): "CH340 (Uno clone)",
    (0x0403, 0x6001): "FTDI FT232R (Uno clone / adapter)",
    (0x10C4, 0xEA60): "CP210x (Uno clone / adapter)",
}


def uno_name(vid: int | None, pid: int | None) -> str | None:
    """The board or chip a port's USB ids name, None if not a likely Uno."""
    if vid is None or pid is None:
        return None
    return UNO_USB_IDS.get((vid, pid))


def register_rig(rig: argparse._SubParsersAction, speed_type) -> None:
    """Add ``calibrate`` and ``check`` to ``rwp rig``."""
    from pipeline.model.params import ENGINES

    for name, text in (("calibrate", "store the pot's calibration in the rig (EEPROM), guided"),
                       ("check", "check the rig before use: motors, relays, ADC noise, link, firmware")):
        p = rig.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".")
        common.add_port_arg(p)
        p.add_argument("--speed", type=speed_type, default=0.0, metavar="N|max",
                       help="virtual rig pace (default max)")
        p.add_argument("--seed", type=int, help="virtual rig seed")
        p.add_argument("--engine", choices=ENGINES, help="virtual rig engine (default rig.engine)")
        p.add_argument("--yes", action="store_true", help="do not wait for Enter")
        common.add_progress_arg(p, "live readout")
        if name == "calibrate":
            p.add_argument("--counts-per-turn", type=float, metavar="N",
                           help="the pot's ADC counts per turn (default: the rig's current scale)")
            p.add_argument("--level-deg", type=float, default=90.0, metavar="DEG",
                           help="the second known angle, from upright (default +90: horizontal)")
            p.add_argument("--dry-run", action="store_true", help="measure and check, store nothing")
            p.add_argument("--clear", action="store_true",
                           help="erase the stored calibration (the build's defaults apply again)")
        common.add_params_args(p)
        p.set_defaults(func=run_calibrate if name == "calibrate" else run_check)


def _open(args: argparse.Namespace):
    from pipeline.stages.rig_port import open_rig

    params = common.compose(args).params
    port = str(args.port or params.rig.port)
    return params, port, open_rig(port, params, speed=args.speed, seed=args.seed,
                                  engine=args.engine)


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def run_calibrate(args: argparse.Namespace) -> int:
    calibrate_rig(args)
    return 0


def calibrate_rig(args: argparse.Namespace):
    """``rwp rig calibrate``'s work; the handshake once the calibration is stored (None with
    ``--clear`` or ``--dry-run``), which holds the stored values."""
    from pipeline.rig import calibrate as C
    from pipeline.rig import protocol as P
    from pipeline.rig.link import RigLink
    from pipeline.rig.readout import Readout, live_wait

    _params, port, rig = _open(args)
    with rig as (ser, _source, _server):
        link = RigLink(ser)
        hello = link.handshake()
        _say(f"{hello.rig_id} firmware {hello.firmware}: {hello.rad_per_count:.6g} rad/count, upright "
             f"{hello.upright_counts:g} ({P.CAL_SOURCES.get(hello.cal_source, hello.cal_source)})")
        if args.clear:
            hello = C.clear(link)
            print(f"calibration erased: {hello.rad_per_count:.6g} rad/count, upright {hello.upright_counts:g} "
                  f"({P.CAL_SOURCES.get(hello.cal_source)})")
            return None
        virtual = hello.is_virtual
        interactive = not virtual and not args.yes and sys.stdin.isatty()
        readout = Readout(enabled=not args.no_progress)

        def prompt(message: str) -> None:
            _say(message)
            live_wait(link, hello, readout, "enter", until_enter=True)

        cal = C.calibrate(link, hello, counts_per_turn=args.counts_per_turn, level_deg=args.level_deg,
                          virtual=virtual, prompt=prompt if interactive else None, say=_say, readout=readout)
        for line in cal.lines():
            print(line)
        if args.dry_run:
            print("dry run: nothing stored")
            return None
        hello = C.store(link, cal)
        print(f"stored in {hello.rig_id}'s EEPROM: {hello.rad_per_count:.6g} rad/count, upright "
              f"{hello.upright_counts:.3f} counts; every capture from now on reads it from the handshake")
    return hello


def run_check(args: argparse.Namespace) -> int:
    from pipeline.rig.check import run_check as check
    from pipeline.rig.link import RigLink
    from pipeline.rig.readout import Readout

    params, port, rig = _open(args)
    noise = params.sensor.noise_counts
    with rig as (ser, _source, _server):
        link = RigLink(ser)
        from pipeline.rig.check import probe

        fw, protocol, payload = probe(link)
        virtual = payload[4:8] == b"VRIG"
        if not virtual and not args.yes and sys.stdin.isatty():
            _say("Unclamp the rod and let it hang free, wheels clear. Press Enter to start (Ctrl-C cancels)")
            sys.stdin.readline()
        items = check(link, noise_counts=noise, virtual=virtual, say=print,
                      readout=Readout(enabled=not args.no_progress))
    failed = [i for i in items if not i.ok]
    print(f"{len(items) - len(failed)} of {len(items)} passed" + (f"; FAILED: {', '.join(i.name for i in failed)}"
                                                                   if failed else ""))
    if failed:
        return 1
    return 0
