"""Calibration accuracy: `rwp rig calibrate` on a virtual rig whose pot sits 7.3 counts off the build's default.

Run: ``python benchmarks/bench_calibrate.py [--engines python,firmware] [--seeds 1,2,3]``
(prints JSON). Each run starts with the rod swung down from horizontal, so Coulomb friction
leaves it resting off true hanging; the calibration must still find upright within a quarter
count (the target). ``firmware`` needs ``make -C firmware sim``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.model.params import params_from_dict  # noqa: E402
from pipeline.rig import calibrate as C  # noqa: E402
from pipeline.rig import protocol as P  # noqa: E402
from pipeline.stages.rig_port import open_rig  # noqa: E402
from pipeline.rig.link import RigLink  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OFFSET = 7.3
TARGET = 0.25   # counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engines", default="python,firmware")
    ap.add_argument("--seeds", default="1,2,3")
    args = ap.parse_args(argv)
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    truth = data["sensor"]["upright_counts"] + OFFSET
    data["virtual_rig"]["truth"]["sensor"]["upright_counts"] = truth
    runs = []
    for engine in args.engines.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            with open_rig("sim", params_from_dict(data), speed=0, seed=seed, engine=engine) as (ser, _src, _srv):
                link = RigLink(ser)
                hello = link.handshake()
                link.command(P.SIM_OPERATOR, P.pack_sim_operator(90.0, 0.0, 0))
                link.command(P.SIM_FREE, bytes((0,)))            # swung down: friction holds it off
                cal = C.calibrate(link, hello, virtual=True, say=lambda m: None)
            runs.append({"engine": engine, "seed": seed, "upright_counts": round(cal.upright_counts, 4),
                         "error_counts": round(cal.upright_counts - truth, 4),
                         "rest_minus_centre_counts": round(cal.rest.counts - cal.hanging.counts, 3)
                         if cal.rest else None,
                         "level_residual_counts": round(cal.level_residual_counts, 3)})
    worst = max(abs(r["error_counts"]) for r in runs)
    print(json.dumps({"offset_counts": OFFSET, "truth_upright_counts": truth, "runs": runs,
                      "worst_error_counts": worst, "target_counts": TARGET, "met": worst < TARGET}, indent=1))
    return 0 if worst < TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
