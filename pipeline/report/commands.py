"""``rwp report``: tables and figures from the pipeline's outputs."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from pipeline.report.build import add_arguments, run

    p = sub.add_parser("report", help="regenerate the paper's tables and figures",
                       description="Build reports/ from the pipeline stages' outputs (it reads files only).")
    add_arguments(p)
    p.set_defaults(func=run)
