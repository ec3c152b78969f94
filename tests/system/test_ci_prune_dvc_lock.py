"""dvc.lock's stale entries (.ci/prune_dvc_lock.py): the stages dvc.yaml no longer has are dropped,
the live ones kept as DVC wrote them."""

from __future__ import annotations

import importlib.util

from tests.paths import ROOT

_spec = importlib.util.spec_from_file_location("prune_dvc_lock", ROOT / ".ci" / "prune_dvc_lock.py")
prune_dvc_lock = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(prune_dvc_lock)

LIVE = """\
  capture:
    cmd: rwp batch "capture drop --out data/raw/pipeline/drop.csv" "capture step --out data/raw/pipeline/step.csv"
    deps:
    - path: pipeline/cli.py
      hash: md5
      md5: 0123456789abcdef0123456789abcdef
      size: 4096
    params:
      params.yaml:
        rig.seed: 3
    outs:
    - path: data/raw/pipeline/drop.csv
      hash: md5
      md5: fedcba9876543210fedcba9876543210
      size: 123456
"""
STALE = """\
  capture_drop:
    cmd: rwp capture drop --out data/raw/pipeline/drop.csv
    deps:
    - path: pipeline/cli.py
      hash: md5
      md5: 0123456789abcdef0123456789abcdef
      size: 4096
"""
MATRIX = """\
  tune@pd-paper:
    cmd: rwp tune --controller pd --mode paper
    outs:
    - path: data/processed/tune/pd_paper.yaml
      hash: md5
      md5: 00112233445566778899aabbccddeeff
      size: 2048
"""


def test_a_stale_entry_goes_and_the_live_ones_stay_byte_for_byte():
    head = "schema: '2.0'\nstages:\n"
    text, stale = prune_dvc_lock.prune(head + STALE + LIVE + MATRIX, {"capture", "tune@pd-paper", "report"})
    assert stale == ["capture_drop"]
    assert text == head + LIVE + MATRIX


def test_a_lock_of_live_stages_only_is_left_alone():
    text = "schema: '2.0'\nstages:\n" + LIVE + MATRIX
    assert prune_dvc_lock.prune(text, {"capture", "tune@pd-paper"}) == (text, [])
