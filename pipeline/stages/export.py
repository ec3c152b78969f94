"""``rwp export``: the identified plant for the tools a user already has.

    rwp export --friction data/processed/friction.json --motor data/processed/motor.json \\
        --out-dir data/processed/model

writes, as one set,

- ``rwp_plant.py``: a self-contained module (numpy and python-control) whose ``plant()``
  returns the nonlinear plant as a ``control.nlsys`` and ``linear()`` its linearisation
  as a ``control.ss`` (:mod:`pipeline.model.iosys`, the identified values filled in);
- ``linear.json`` and ``linear.mat`` (``scipy.io.savemat``): ``A``, ``B``, ``C``, ``D`` about
  upright, the states, inputs and outputs with units, the operating point, what the
  linearisation leaves out, and where it came from (fits, model reading, parameters);
- ``lqr.json``: the LQR of ``control.lqr`` on it (:mod:`pipeline.control.lqr`): weights,
  gain ``K``, closed-loop poles.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pipeline.stages import common
from pipeline.errors import UserError
from pipeline.atomic_files import output_set, sha256, sidecar_path, write_json, write_text
from pipeline.precision import rounded

MODULE = "rwp_plant.py"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="the identified plant as a python-control system and its linearisation "
                                      "(JSON, .mat)",
                       description="Write the identified plant as a python-control nonlinear I/O system "
                                   "(a module to import), its linearisation about upright (JSON and .mat) "
                                   "and the LQR designed on it.",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    common.add_identified_args(p)
    p.add_argument("--out-dir", type=Path, metavar="DIR", required=True,
                   help=f"where {MODULE}, linear.json, linear.mat and lqr.json go")
    common.add_params_args(p)
    p.set_defaults(func=run)


def _recording_source(path: str) -> dict[str, Any]:
    """Where a fit's recording came from (virtual rig or hardware), from its sidecar when there is one."""
    meta_path = sidecar_path(path)
    try:
        meta = json.loads(Path(meta_path).read_text())
    except (OSError, ValueError):
        return {"file": path, "kind": "unknown (no readable sidecar)"}
    src = meta.get("source") or {}
    return {"file": path, "kind": src.get("kind", "unknown"), "rig_id": meta.get("rig_id"),
            "firmware": meta.get("firmware")}


def provenance(args: argparse.Namespace, composed: common.Composed) -> dict[str, Any]:
    """What the export was made from: the fits and their recordings, the model reading, the parameters."""
    params = composed.params
    fits: dict[str, Any] = {}
    if composed.identified is not None:
        for key in ("friction", "motor"):
            fit, path = composed.identified[key], composed.identified["files"][key]
            if fit is None:
                continue
            fits[key] = {"file": path, "sha256": sha256(path), "verdict": fit.get("verdict"),
                         "recordings": [_recording_source(str(s.get("file"))) for s in fit.get("sources") or []]}
    kinds = sorted({r["kind"] for f in fits.values() for r in f["recordings"]})
    return {
        "made_by": "rwp export",
        "data_source": ", ".join(kinds) if kinds else "no identification: params file values only",
        "fits": fits,
        "identified_values": (composed.identified or {}).get("values", {}),
        "model": params.sim.model,
        "allocation": params.control.allocation,
        "params_file": str(args.params), "params_sha256": sha256(args.params) if Path(args.params).is_file() else None,
        "parameters": composed.provenance,
        "values": params.to_dict(("plant", "friction", "motor")),
    }


MAT_DESCRIPTION = b"MATLAB 5.0 MAT-file, written by rwp export: the identified plant linearised about upright"


def write_mat(path: Path, variables: dict[str, Any]) -> None:
    """``scipy.io.savemat`` (compressed), its header's creation time replaced by a fixed description.

    The header's first 116 bytes are free text (scipy writes the time there): without it the
    file is the same bytes for the same plant, so a repeated export changes nothing.
    """
    import io

    from scipy.io import savemat

    from pipeline.atomic_files import atomic_path

    buf = io.BytesIO()
    savemat(buf, variables, do_compression=True)
    data = bytearray(buf.getvalue())
    data[:116] = MAT_DESCRIPTION.ljust(116, b" ")
    with atomic_path(path, "wb") as fh:
        fh.write(bytes(data))


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from pipeline.control.controller import rate_limit_message
    from pipeline.control.lqr import design
    from pipeline.model.linear import iosys_params, iosys_source, linearise

    composed = common.compose(args)
    params = composed.params
    if composed.identified is None:
        print("rwp: warning: no --friction/--motor: the export is the params file's nominal plant, "
              "not an identified one", file=sys.stderr)
    prov = provenance(args, composed)
    lin = linearise(params)
    lin_doc = {**lin.to_dict(), "source": prov}
    msg = rate_limit_message(params, "lqr")
    if msg:
        raise UserError(msg)
    lqr = design(params)
    lqr_doc = {**lqr.to_dict(), "source": prov}
    # at the written precision of every number the project writes (the JSON's, the module's), so the
    # three files agree and a CPU's last-bit noise cannot change the .mat's bytes
    matrices = {k: np.asarray(rounded(lin_doc[k]), float) for k in ("A", "B", "C", "D")}
    module = iosys_source(iosys_params(params), {k: lin_doc[k] for k in ("A", "B", "C", "D")},
                          {k: prov[k] for k in ("made_by", "data_source", "model", "params_file", "params_sha256")}
                          | {"fits": {k: {"file": f["file"], "sha256": f["sha256"]} for k, f in prov["fits"].items()}})
    with output_set(args.out_dir, last="lqr.json") as tmp:
        write_text(tmp / MODULE, module)
        write_json(tmp / "linear.json", lin_doc)
        write_mat(tmp / "linear.mat", {
            **matrices, "x0": np.zeros(4), "v0": np.zeros(2),
            "states": np.array([s["name"] for s in lin_doc["states"]], dtype=object),
            "state_units": np.array([s["unit"] for s in lin_doc["states"]], dtype=object),
            "inputs": np.array([s["name"] for s in lin_doc["inputs"]], dtype=object),
            "input_units": np.array([s["unit"] for s in lin_doc["inputs"]], dtype=object),
            "outputs": np.array([s["name"] for s in lin_doc["outputs"]], dtype=object),
            "model": lin.model, "provenance_json": json.dumps(prov, default=str),
            "K_lqr": lqr.K, "Q_lqr": np.diag([lqr.q_theta, lqr.q_theta_dot]), "R_lqr": np.array([[lqr.r]]),
        })
        write_json(tmp / "lqr.json", lqr_doc)
    k1, k2 = lqr.gains
    print(f"{args.out_dir / MODULE}, linear.json, linear.mat, lqr.json: {prov['data_source']}, {lin.model} model; "
          f"LQR k_theta {k1:.4g} N m/rad, k_theta_dot {k2:.4g} N m s/rad, poles "
          + ", ".join(f"{z.real:.3g}{z.imag:+.3g}j" for z in sorted(lqr.poles, key=lambda z: z.imag)))
    return 0
