# Paper values (docs/model.md section 1, 3, 4), the keys firmware_header.py reads.
# Used to generate the committed firmware/rwp/generated_params.h when the
# project's params.yaml is not available; the project's params.yaml wins.
plant: {m1: 0.21, r1: 0.11, m2: 0.13, r2: 0.10, mp: 0.16, l: 0.5, g: 9.81}
friction: {Cv: 0.0031, Cc: 0.011}
motor: {Ra: 1.06, Kt: 0.0063, Kv: 0.0063, v_max: 12.0}
control: {rate_hz: 500}
sensor: {adc_bits: 10, pot_turns: 3}
