"""dvc.yaml's `params:` of the `retune` stage: everything its search reads from params.yaml,
nothing it sets (so `dvc exp run -S control.smc.eta=8` reruns the paper-mode tune of the SMC, not
its retune).

The retune reads what its partner (the paper-mode tune, `tune`) reads, less what the search sets:
each law's tuned YAML (`overrides`: the tuned gains, the estimator, rest mode) and `estimator.json`
(the noise intensities). A run reads its own law's gains and no other's
(:func:`pipeline.sim.runner.provenance` records those only). The simulations and trials of the
tuned gains share their stages (`sims`, `trials`) with the paper's gains' runs, which read the
whole of `control`: a paper gain reruns them too (dvc.yaml says what that costs).
"""

from __future__ import annotations

import pytest
import yaml

from pipeline.model.params import CONTROLLERS, PAPER_LAWS, Params
from pipeline.sim.runner import provenance
from pipeline.yamlio import load
from tests.paths import ROOT

STAGES = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
PARTNERS = {"retune": "tune"}   # the search beside the paper-mode tune of the same law


def _leaves(obj, prefix=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1]


LEAVES = sorted(_leaves(Params().to_file_dict()))


def _covered(key: str, listed: list[str]) -> bool:
    return any(key == p or key.startswith(p + ".") for p in listed)


def _listed(stage: str, law: str) -> list[str]:
    return [p.replace("${item.law}", law).split()[0] for p in STAGES[stage]["params"]]


def _overrides(law: str) -> set[str]:
    keys = set(load((ROOT / "data/processed/estimator.json").read_text())["overrides"])
    return keys | set(load((ROOT / f"data/processed/tune/{law}_tuned.yaml").read_text())["overrides"])


def _reads(law: str, key: str) -> bool:
    gains = key.split(".")[1] if key.startswith("control.") and key.count(".") >= 2 else None
    return gains not in CONTROLLERS or gains == law


@pytest.mark.parametrize("stage", sorted(PARTNERS))
def test_a_retune_stage_lists_what_its_search_reads_and_not_what_it_sets(stage):
    partner = PARTNERS[stage]
    missing, needless = [], []
    for law in PAPER_LAWS:          # the laws `rwp tune` retunes (the LQR is designed, not tuned)
        reads = {k for k in LEAVES if _covered(k, _listed(partner, law)) and _reads(law, k)} - _overrides(law)
        listed = _listed(stage, law)
        missing += [(law, k) for k in sorted(reads) if not _covered(k, listed)]
        # a gain the law's tuned file sets is the search's answer, never read from params.yaml
        needless += [(law, k) for k in sorted(_overrides(law)) if k.startswith(f"control.{law}.") and _covered(k, listed)]
    assert not missing, f"{stage} reads but does not list: {missing}"
    assert not needless, f"{stage} lists what its tuned files set: {needless}"


def test_a_runs_record_holds_its_own_laws_gains_only():
    control = provenance(Params(), "pd")["params"]["control"]
    assert "pd" in control and not set(CONTROLLERS) - {"pd"} & set(control)
    assert set(provenance(Params(), None)["params"]["control"]).isdisjoint(CONTROLLERS)
