"""``rwp model``: what the report quotes from the model itself.

    rwp model evidence --out-dir data/processed/report_inputs/model

writes ``evidence.json`` (the errata evidence, the virtual rig's truth as the fits
see it, the parameter values the report quotes, and where they came from) and
``momentum.csv`` (the open-loop momentum runs of the errata figure), as one set.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.stages import common
from pipeline.errors import UserError
from pipeline.atomic_files import output_set, sha256, write_csv, write_json

ACTIONS = ("evidence",)


def warm() -> None:
    """Import what ``rwp model evidence`` imports on its way: ``rwp batch`` calls this once before it
    forks a child per command, so that each does not."""
    from pipeline.model import evidence  # noqa: F401


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("model", help="the model's own evidence for the report (errata, truth, quoted values)",
                       description="rwp model evidence --out-dir DIR: the errata evidence, the virtual rig's "
                                   "truth and the parameter values the report quotes.",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("action", choices=ACTIONS)
    p.add_argument("--out-dir", type=Path, metavar="DIR", help="where to write evidence.json and momentum.csv")
    common.add_params_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import pandas as pd

    from pipeline.model.evidence import momentum_series, report_evidence
    from pipeline.model.params import params_from_dict

    if args.out_dir is None:
        raise UserError("rwp model evidence: --out-dir DIR is required")
    raw = common.load_raw(args)
    params = params_from_dict(raw)
    result = report_evidence(params, raw)
    path = Path(args.params)
    result["source"] = {"params_file": str(path), "params_sha256": sha256(path) if path.exists() else None,
                        "overrides": list(args.sets), "override_files": [str(p) for p in args.overrides_files]}
    with output_set(args.out_dir, last="evidence.json") as tmp:
        write_csv(tmp / "momentum.csv", pd.DataFrame(momentum_series(params)), float_format="%.17g")
        write_json(tmp / "evidence.json", result, exact=True)   # the parameters' own values
    print(args.out_dir / "evidence.json")
    return 0
