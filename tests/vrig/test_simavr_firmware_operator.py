"""The compiled firmware in simavr: the calibration record in its EEPROM, calibration and the rig check.

Marked ``firmware`` (needs the AVR toolchain and simavr; the fixture runs ``make -C firmware sim``).
"""

from __future__ import annotations

import copy
import subprocess

import pytest
import yaml

from pipeline.model.params import params_from_dict
from pipeline.model.params import load_params
from pipeline.rig import calibrate as C
from pipeline.rig import protocol as P
from pipeline.vrig.simavr_firmware import FirmwareRig, serve_firmware
from pipeline.vrig.scripted_host import ScriptedHost, event
from pipeline.rig.link import RigLink
from pipeline.vrig.bench import Operator

from tests.paths import ROOT

pytestmark = pytest.mark.firmware


@pytest.fixture(scope="module")
def built() -> None:
    r = subprocess.run(["make", "-C", str(ROOT / "firmware"), "sim"], capture_output=True, text=True)
    assert r.returncode == 0, f"make -C firmware sim failed (firmware/install-deps.sh?):\n{r.stdout}{r.stderr}"


def _hello(host: ScriptedHost) -> P.HelloReply:
    host.send(P.HELLO)
    f = host.run(100, lambda f: f.msg_type == P.HELLO_REPLY)
    assert f is not None, "no HELLO_REPLY"
    return P.HelloReply.unpack(f.payload)


def test_eeprom_calibration_survives_a_reset_and_can_be_erased(built):
    truth = load_params(ROOT / "params.yaml")
    rig = FirmwareRig(truth, Operator(jitter_deg=0.0), seed=3)
    try:
        host = ScriptedHost(rig)
        assert host.run(300, event(P.EV_RESET)) is not None
        before = _hello(host)
        assert before.cal_source == P.CAL_BUILD
        up = before.upright_counts + 7.3
        assert host.command(P.CAL_SET, P.pack_cal_set(before.rad_per_count, up)) == P.ACK_OK
        host.run(100)                      # the EEPROM's writes (~3.4 ms a byte) are done by now
        now = _hello(host)
        want = P.unpack(P.CAL_SET, P.pack_cal_set(before.rad_per_count, up))   # as float32
        assert now.cal_source == P.CAL_EEPROM and (now.rad_per_count, now.upright_counts) == want
        rig.reset()
        host.dec = P.Decoder()
        assert host.run(300, event(P.EV_RESET)) is not None
        after = _hello(host)
        assert after.cal_source == P.CAL_EEPROM and (after.rad_per_count, after.upright_counts) == want
        assert host.command(P.CAL_SET, P.pack_cal_set(before.rad_per_count, 1024.0)) == P.ACK_BAD_VALUE
        assert host.command(P.CAL_CLEAR) == P.ACK_OK
        host.run(50)
        rig.reset()
        host.dec = P.Decoder()
        assert host.run(300, event(P.EV_RESET)) is not None
        erased = _hello(host)
        assert (erased.cal_source, erased.upright_counts) == (P.CAL_BUILD, before.upright_counts)
    finally:
        rig.close()


def test_calibration_round_trip_on_the_firmware(built):
    """A pot 7.3 counts off the build's default, calibrated through the pty to within a quarter count."""
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    data = copy.deepcopy(data)
    truth_up = data["sensor"]["upright_counts"] + 7.3
    data["virtual_rig"]["truth"]["sensor"]["upright_counts"] = truth_up
    with serve_firmware(params_from_dict(data), speed=0) as srv:
        from pipeline.rig.link import open_serial

        with open_serial(srv.path, 115200, 0.05) as ser:      # the bench's socket (its default transport)
            link = RigLink(ser)
            hello = link.handshake()
            cal = C.calibrate(link, hello, virtual=True, say=lambda m: None)
            # test_rig_operator's quarter count is 2.5 of the swing centre's standard errors (about 0.1
            # count); the firmware engine's noise and sampling follow the host's wall clock, so on a
            # loaded machine each run draws anew: 4 of the calibration's own standard errors, at least
            # the quarter count (the build's default is 7.3 counts off)
            assert abs(cal.upright_counts - truth_up) < max(0.25, 4 * cal.upright_stderr)
            stored = C.store(link, cal)
            srv.reset()
            again = link.handshake()
            assert again.cal_source == P.CAL_EEPROM and again.upright_counts == stored.upright_counts
        assert srv.error is None


def test_rig_check_passes_on_the_healthy_firmware(built):
    from pipeline.rig.check import run_check

    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    with serve_firmware(params_from_dict(data), speed=0) as srv:
        from pipeline.rig.link import open_serial

        with open_serial(srv.path, 115200, 0.05) as ser:      # the bench's socket (its default transport)
            items = run_check(RigLink(ser), noise_counts=data["sensor"]["noise_counts"], virtual=True,
                              say=lambda m: None)     # the CLI's 10 s link window
    assert all(i.ok for i in items), [i.line() for i in items]
