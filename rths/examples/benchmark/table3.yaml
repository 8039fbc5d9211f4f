# yaml-language-server: $schema=../schema.json
# Table 3 of the RTHS benchmark paper (Silva et al. 2020, "Benchmark control problem for real-time
# hybrid simulation", MSSP 135): the benchmark's sample controller (phase lead on the desired
# displacement, PI on the lead output minus the measured displacement, Tustin at 4096 Hz, the A/D
# and D/A converters around it) on building cases 1-4, El Centro x 0.4, the nominal trial, under
# the published protocol: the numerical substructure from the trial's specimen, the measured force
# one sample late, the record as shipped (no zeros appended), both sensors' noise from one
# sequence, and the benchmark's criteria (profile silva2020: J1 over lags 0..49 samples, standard
# deviation ratios, J4/J5 on the measured displacement against the reference's floor 1).
#   rths run example:benchmark/table3
# 4 runs; the table has the column benchmark_case and J1-J9 in the benchmark's numbering.
study: table3
description: RTHS benchmark Table 3 - the sample controller, building cases 1-4, El Centro x 0.4, nominal trial
sample_rate_hz: 4096
substeps: 2
plant: {model: silva2020}        # its nominal values; the force capacity of 8900 N checked (plant.capacity)
seed: 2020
sensors:
  # LVDT and load-cell noise (streams: shared, the published protocol's: one sequence for both)
  - {type: band_limited_noise, displacement_power: 6.25e-14, force_power: 1.16e-3}
  # the A/D of the desired displacement and the D/A of the command; the sample controller converts
  # its lead output and its tracking error itself, and the measured displacement enters it unconverted
  - {type: converter, saturation: 3.8, quantum: 3.814697265625e-06, desired: true, measured: false, command: true}
vrths:
  structure: {benchmark_case: 1}
  partition: silva2020
  protocol: published
  integrator: zoh
  records:
    el_centro: {builtin: el_centro}
  scaling: {factor: [0.4]}
indicators:
  profile: silva2020
  max_lag_ms: 11.962890625       # the benchmark's lags 0..49 samples at 4096 Hz
sweep:
  vrths.structure.benchmark_case: [1, 2, 3, 4]
controllers:
  lead_pi: {}                    # G_T = (50.8316 s + 8570.40) / (s + 8570.40), Kp = 2, Ki = 95 1/s
