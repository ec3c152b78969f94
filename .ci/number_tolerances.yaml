# How far a recomputed number may lie from the committed one (.ci/compare_numbers.py).
#
# A number passes when |new - old| <= abs + rel * |old| for the first rule whose `match` (a
# shell-style pattern over FILE:path, lists as [i]) fits it, or when the two differ by one unit
# of the last digit the project writes of it (pipeline/precision.py: 8 significant digits; standard
# errors and a fit's other statistics 4; log-likelihoods 2 decimals; a value beside its standard
# error to that error's last digit). A number one side lacks fails.
#
# Why 1e-6: everything below is recomputed from the same seeded inputs. On another CPU, BLAS or
# numba build the arithmetic differs in the 13th to 16th digit, and the closed loops are stable,
# so those differences stay there (an ADC code or a rest decision flips only if a sample lands
# within 1e-13 of its threshold: about 1e-10 per run). 1e-6 is ten million times that and a
# hundred times below what the report's tables print (4 significant digits). abs 1e-12 is zero
# for a quantity that is zero but for rounding (a conserved momentum's drift, 1e-16).
files:
  - reports/metrics.json
  - reports/headline.json
  - reports/tables/*.csv
  - data/processed/friction.json
  - data/processed/motor.json
  - data/processed/estimator.json
  - data/processed/estimator_gains.json
  - data/processed/estimate_eval.json
  - data/processed/tune/*.yaml
  - data/processed/trial/*.json
  - data/processed/sim_as_trial/*/*.json
  - data/processed/lqr/*.json
  - data/processed/lqr/sim_as_trial/*.json
  - data/processed/model/*.json

rules:
  # wall-clock and CPU time of a search, and the report's column of them: not results
  - match: "data/processed/tune/*.yaml:search.seconds"
    skip: true
  - match: "data/processed/tune/*.yaml:search.cpu_s.*"
    skip: true
  - match: "reports/tables/tuned_roa.csv:*search time*"
    skip: true
  # the tuned gains and estimator: `rwp tune` states them seed-independent within 5 % and lists
  # under `equally_good` the range of each whose cost lies within the cost's Monte Carlo standard
  # error of the best; a value inside the committed range, or within 5 %, is the same answer
  - match: "data/processed/tune/*.yaml:values.*"
    rel: 0.05
    equally_good: true
  - match: "data/processed/tune/*.yaml:overrides.*"
    rel: 0.05
    equally_good: true
  # the cost on the validation draws: `rwp tune` states it within 1 %
  - match: "data/processed/tune/*.yaml:cost.tuned.cost"
    rel: 0.01
  # every other number: no uncertainty beyond the arithmetic's
  - match: "*"
    rel: 1.0e-6
    abs: 1.0e-12
