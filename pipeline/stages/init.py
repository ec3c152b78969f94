"""``rwp init``: a new rig's ``params.yaml`` (port, pot, masses, lengths), then its check and calibration.

    rwp init                                  # asks for each value; Enter keeps the one shown
    rwp init --port /dev/ttyACM0 --pot-turns 5 --m1 0.25 --m2 0.12 --mp 0.2 \\
             --r1 0.1 --r2 0.09 --l 0.45 --yes           # no questions: options, else the file's values
    rwp init ... --check --calibrate          # then check the rig and calibrate it, without asking

The new file starts from ``--from`` (default: the ``--out`` file when it exists, else the
package's defaults) with only these keys changed, its comments kept; the schema checks
the whole file before it is written, and a file it replaces is kept as ``FILE.bak``.
Then ``rwp rig check`` and ``rwp rig calibrate`` run on the new file's port if asked (or
offered, on a terminal); a rig's calibrated upright code goes into ``sensor.upright_counts``
(the virtual rig of ``--port sim`` is built from that key, so there it stays).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from pipeline.errors import UserError
from pipeline.stages import common


@dataclass(frozen=True)
class Field:
    """One value ``rwp init`` sets: its dotted key, option, question and unit."""

    key: str
    option: str
    question: str
    unit: str
    kind: type = float

    @property
    def dest(self) -> str:
        return self.option.lstrip("-").replace("-", "_")


FIELDS = (
    Field("rig.port", "--port", "serial port of the rig (sim: the virtual rig)", "", str),
    Field("sensor.pot_turns", "--pot-turns", "turns of the potentiometer on the pivot", "turns"),
    Field("plant.m1", "--m1", "wheel 1 mass (the heavier end: upright is wheel 1 up)", "kg"),
    Field("plant.r1", "--r1", "wheel 1 radius", "m"),
    Field("plant.m2", "--m2", "wheel 2 mass", "kg"),
    Field("plant.r2", "--r2", "wheel 2 radius", "m"),
    Field("plant.mp", "--mp", "rod mass", "kg"),
    Field("plant.l", "--l", "rod length, end to end (the pivot at its centre, a wheel at each end)", "m"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("init", help="set up a new rig: write its params.yaml, then check and calibrate it",
                       description="Write params.yaml for a new rig from its port, pot and geometry (asked "
                                   "for, or given as options), checked by the schema; then offer "
                                   "`rwp rig check` and `rwp rig calibrate` on it.",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    for f in FIELDS:
        p.add_argument(f.option, type=_parser_of(f), metavar=f.unit.upper() or "PORT",
                       help=f"{f.question}{f' [{f.unit}]' if f.unit else ''} ({f.key})")
    p.add_argument("--out", type=Path, default=Path("params.yaml"), metavar="FILE",
                   help="the parameters file to write (default ./params.yaml)")
    p.add_argument("--from", dest="base", type=Path, metavar="FILE",
                   help="start from this file (default: --out if it exists, else the package's defaults)")
    p.add_argument("--yes", action="store_true",
                   help="ask nothing: the options, else the starting file's values; check and "
                        "calibrate only with --check / --calibrate")
    p.add_argument("--force", action="store_true", help="replace an existing --out (kept as FILE.bak)")
    p.add_argument("--check", action="store_true", help="run `rwp rig check` on the new file's port")
    p.add_argument("--calibrate", action="store_true",
                   help="run `rwp rig calibrate` (and write its upright code into the file)")
    common.add_progress_arg(p, "live readout (check, calibrate)")
    p.set_defaults(func=run)


def _parser_of(field: Field) -> Callable[[str], Any]:
    if field.kind is str:
        return _port
    return common.positive_float


def _port(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("the port is empty (sim for the virtual rig)")
    return text.strip()


# --------------------------------------------------------------------------- the values

def geometry_problems(values: dict[str, Any]) -> list[str]:
    """Why these values cannot be the model's rig (docs/model.md section 1), each naming its option.

    Upright is wheel 1 up, so wheel 1's end must be the heavier (``G = (m1 - m2) g l / 2 > 0``:
    with ``m1 <= m2`` the rod would balance the other way up, or not swing at all); a wheel at
    the end of the rod reaches ``r`` from its end, so ``r < l/2`` keeps it clear of the pivot;
    the rod's full turn must fit in the pot's travel (at least one turn).
    """
    m1, m2, r1, r2, l = (float(values[k]) for k in ("plant.m1", "plant.m2", "plant.r1", "plant.r2", "plant.l"))
    out = []
    if not m1 > m2:
        out.append(f"--m1 {m1:g} kg must exceed --m2 {m2:g} kg: wheel 1's end is the heavier one "
                   f"(upright is wheel 1 up); name the heavier wheel 1")
    for name, r in (("--r1", r1), ("--r2", r2)):
        if not r < l / 2:
            out.append(f"{name} {r:g} m must be under half the rod (--l {l:g} m): a wheel at the rod's end "
                       f"would reach past the pivot")
    if not float(values["sensor.pot_turns"]) >= 1:
        out.append(f"--pot-turns {values['sensor.pot_turns']:g}: the rod's full turn must fit the pot's "
                   f"travel (at least 1 turn)")
    return out


def describe(params) -> list[str]:
    """What the geometry implies, to check against the rig: inertia, gravity torque, swing period."""
    pl = params.plant
    free = 2 * math.pi * math.sqrt(pl.I_arm / pl.G)     # small swings about hanging, wheels free
    locked = 2 * math.pi * math.sqrt(pl.I_eq / pl.G)    # wheels turning with the rod
    return [f"about the pivot: I_eq {pl.I_eq:.4g} kg m^2 (wheels' spin {pl.J1 + pl.J2:.3g}), gravity torque "
            f"G {pl.G:.4g} N m at horizontal",
            f"a small swing about hanging lasts {free:.2f} s with the wheels free ({locked:.2f} s if they "
            f"turn with the rod): time ten swings to check the masses and lengths",
            f"ADC: {params.sensor.rad_per_count * 180 / math.pi:.3f} deg/count "
            f"({params.sensor.pot_turns:g} turns on {params.sensor.adc_bits} bits)"]


def _ask(field: Field, current: Any, read: Callable[[], str], say: Callable[[str], None]) -> Any:
    """Ask for one value until it parses; Enter keeps ``current``."""
    parse = _parser_of(field)
    unit = f" [{field.unit}]" if field.unit else ""
    while True:
        say(f"{field.question}{unit} ({current}): ")
        answer = read().strip()
        if not answer:
            return current
        try:
            return parse(answer)
        except argparse.ArgumentTypeError as exc:
            say(f"  {exc}\n")


def _port_hint() -> tuple[str | None, list[str]]:
    """The one likely Uno's port, if exactly one, and a line per serial port found."""
    try:
        from serial.tools import list_ports
    except ImportError:
        return None, []
    from pipeline.stages.operator import uno_name

    lines, unos = [], []
    for port in sorted(list_ports.comports(), key=lambda p: p.device):
        uno = uno_name(port.vid, port.pid)
        lines.append(f"  {port.device}  {port.description or ''}" + (f"  <- likely the rig: {uno}" if uno else ""))
        if uno:
            unos.append(port.device)
    return (unos[0] if len(unos) == 1 else None), lines


def _yes_no(question: str, default: bool, read: Callable[[], str], say: Callable[[str], None]) -> bool:
    say(f"{question} [{'Y/n' if default else 'y/N'}] ")
    answer = read().strip().lower()
    return default if not answer else answer in ("y", "yes")


# --------------------------------------------------------------------------- the command

def run(args: argparse.Namespace) -> int:
    from pipeline import yamlio
    from pipeline.atomic_files import check_output, write_text
    from pipeline.model.params import params_from_dict, read_yaml

    say = _say
    interactive = not args.yes and sys.stdin.isatty()
    read = sys.stdin.readline
    base = args.base or (args.out if args.out.exists() else common.PACKAGED_DEFAULTS)
    if not Path(base).is_file():
        raise UserError(f"--from {base}: no such file")
    check_output(args.out, overwrite=True)
    if args.out.exists() and not args.force:
        if not interactive or not _yes_no(f"{args.out} exists: replace it (the old one is kept as "
                                          f"{args.out.name}.bak)?", False, read, say):
            raise UserError(f"{args.out}: exists; --force replaces it (the old one is kept as {args.out.name}.bak)")
    text = Path(base).read_text(encoding="utf-8")
    current = params_from_dict(read_yaml(base), str(base))
    values: dict[str, Any] = {}
    if interactive:
        say(f"A new rig's parameters, starting from {base} (Enter keeps the value shown).\n")
    for f in FIELDS:
        section, key = f.key.split(".")
        value = getattr(getattr(current, section), key)
        given = getattr(args, f.dest)
        if given is not None:
            value = given
        elif interactive:
            if f.key == "rig.port":
                likely, lines = _port_hint()
                if lines:
                    say("serial ports found:\n" + "\n".join(lines) + "\n")
                value = likely or value
            value = _ask(f, value, read, say)
        values[f.key] = int(value) if isinstance(value, float) and value.is_integer() else value
    problems = geometry_problems(values)
    if problems:
        raise UserError("; ".join(problems))
    before = {f.key: getattr(getattr(current, f.key.split(".")[0]), f.key.split(".")[1]) for f in FIELDS}
    try:
        new_text = yamlio.set_values(text, {k: v for k, v in values.items() if v != before[k]})
    except ValueError as exc:
        raise UserError(f"{base}: {exc}; set it by hand") from None
    params = params_from_dict(yamlio.load(new_text), f"{args.out} (from {base})")
    for f in FIELDS:                        # the file reads back as what was asked
        section, key = f.key.split(".")
        if getattr(getattr(params, section), key) != values[f.key]:
            raise UserError(f"{f.key}: {base} holds it in a form rwp init cannot edit; set it by hand")
    if args.out.exists():
        shutil.copy2(args.out, args.out.with_name(args.out.name + ".bak"))
    write_text(args.out, new_text)
    print(f"{args.out}: " + ", ".join(f"{k} {v}" for k, v in values.items()) + f" (from {base})")
    for line in describe(params):
        print(f"  {line}")
    port = str(values["rig.port"])
    if port != "sim":
        print("  the firmware is built from this file: rebuild and flash it (make -C firmware; README, "
              "'A real rig') before checking and calibrating")
    return _check_and_calibrate(args, port, params, interactive, read, say)


def _check_and_calibrate(args: argparse.Namespace, port: str, params, interactive: bool,
                         read: Callable[[], str], say: Callable[[str], None]) -> int:
    """``rwp rig check``, then ``rwp rig calibrate``, on the new file, as asked or offered."""
    from pipeline import yamlio
    from pipeline.atomic_files import write_text
    from pipeline.stages.operator import calibrate_rig, run_check

    common_words = ["--port", port, "--params", str(args.out)] + (["--no-progress"] if args.no_progress else [])
    check = args.check or (interactive and _yes_no(f"Check the rig on {port} now (rwp rig check)?", True, read, say))
    if check:
        code = run_check(_rig_args(["check", *common_words, *(["--yes"] if args.yes else [])]))
        if code != 0:
            print(f"rwp init: the check failed: fix the rig, then `rwp rig check --params {args.out}`; "
                  f"calibrate after it passes", file=sys.stderr)
            return code
    calibrate = args.calibrate or (interactive and _yes_no(f"Calibrate the pot on {port} now (rwp rig "
                                                           f"calibrate)?", True, read, say))
    if not calibrate:
        if not (args.check or args.calibrate):
            print(f"next: rwp rig check --params {args.out}, then rwp rig calibrate --params {args.out}")
        return 0
    counts_per_turn = 2**params.sensor.adc_bits / params.sensor.pot_turns
    hello = calibrate_rig(_rig_args(["calibrate", *common_words, "--counts-per-turn", repr(counts_per_turn),
                                     *(["--yes"] if args.yes else [])]))
    if port == "sim":
        print(f"{args.out}: sensor.upright_counts left as it is (the virtual rig's pot is this file's own)")
    elif hello is not None:
        text = yamlio.set_values(args.out.read_text(encoding="utf-8"),
                                 {"sensor.upright_counts": round(float(hello.upright_counts), 3)})
        write_text(args.out, text)
        print(f"{args.out}: sensor.upright_counts {round(float(hello.upright_counts), 3)} (the calibration "
              f"stored in the rig)")
    return 0


def _rig_args(words: list[str]) -> argparse.Namespace:
    """``rwp rig WORDS`` parsed as the command line would be (every default in place)."""
    from pipeline.stages.operator import register_rig
    from pipeline.stages.rig_command import _speed

    parser = argparse.ArgumentParser(prog="rwp rig")
    register_rig(parser.add_subparsers(dest="rig_command", required=True), _speed)
    return parser.parse_args(words)


def _say(text: str) -> None:
    sys.stderr.write(text)
    sys.stderr.flush()
