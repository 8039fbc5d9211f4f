# yaml-language-server: $schema=../schema.json
# The RTHS benchmark of Silva et al. (2020), run by rths under its published protocol: its transfer
# system (plant model silva2020: servo-valve, actuator with control-structure interaction, force
# saturation at 8900 N, specimen; a run whose actuator force reaches 8900 N ends with the status
# force_capacity, as the benchmark's evaluation refuses it), the partition of building cases 1-4 at
# DOF 1 (numerical substructure M - M_E, C - C_E, K - K_E of each trial's drawn specimen, driven by
# the ground and by the force measured one loop sample earlier; reference: the whole structure),
# the three records times 0.4 as shipped (no zeros appended), LVDT and load-cell noise (one
# sequence for both, as the shipped model seeds them), the A/D and D/A converters, and the
# benchmark's Monte Carlo: the nominal trial and 20 seeded draws of b1, b2, a3 and k_e (c_e follows
# k_e). Every controller: the benchmark's sample controller (lead_pi), the seed paper's methods from
# an identification of the nominal plant, and the ATS compensator (Chae et al. 2013) as its paper
# describes it and as OpenFresco implements it, with the set-up script's defaults.
# Both criteria profiles: the benchmark's (silva2020: its evaluation script's J1-J9) and the seed
# paper's (seed).
#   rths run example:benchmark/silva2020 --jobs 2
#   rths run example:benchmark/silva2020 --study benchmark --only benchmark.controllers=lead_pi,ats
# 9 controllers x 4 cases x 3 records x 21 trials = 2268 simulations, each evaluated in both
# profiles: 4536 rows. `vrths.protocol: rths` gives rths's earlier choices (README, "The RTHS benchmark").
description: RTHS benchmark (Silva et al. 2020), every controller, building cases 1-4, 21 trials
defaults:
  sample_rate_hz: 4096
  substeps: 2
  plant: {model: silva2020}

studies:
  # the nominal transfer system, identified as example:benchmark/identification does
  - study: benchmark_identification
    kind: identify
    identification:
      signal: {type: chirp, f0_hz: 0.1, f1_hz: 20.0, amplitude_m: 0.005, duration_s: 60}
      input: held
      orders: [1, 2, 3, 4]
      delay_test: {frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 30}
      error_model: {nominal_order: 3, q: 4, P0: 1.0, R: 1e-4}
      kfadc: {q: 4, spacing: 4}

  - study: benchmark
    seed: 2020
    sensors:
      - {type: band_limited_noise, displacement_power: 6.25e-14, force_power: 1.16e-3}   # LVDT, load cell
      - {type: converter, saturation: 3.8, quantum: 3.814697265625e-06}                  # A/D, D/A: 1/2^18
    vrths:
      structure: {benchmark_case: 1}
      partition: silva2020
      integrator: zoh
      records:
        el_centro: {builtin: el_centro}
        kobe: {builtin: kobe}
        morgan_hill: {builtin: morgan_hill}
      scaling: {factor: [0.4]}
      protocol: published   # the NS from each trial's specimen, the force one sample late, no padding, shared noise
    sweep:
      vrths.structure.benchmark_case: [1, 2, 3, 4]
      zip:   # each profile with its J1 search: the benchmark's lags 0..49 samples (11.96 ms), the seed paper's +/-50 ms
        indicators.profile: [silva2020, seed]
        indicators.max_lag_ms: [11.962890625, 50]
    perturb:
      samples: 20
      include_nominal: true
      params:
        plant.silva2020.b1: {dist: normal, mean: 425, std: 3.3}
        plant.silva2020.b2: {dist: normal, mean: 9.9976e4, std: 3.3e3}
        plant.silva2020.a3: {dist: normal, mean: 3.3, std: 1.3}
        plant.silva2020.k_e: {dist: normal, mean: 1.19e6, std: 5.0e4}
    controllers: &controllers
      none: {}
      lead_pi: {}   # the benchmark's sample controller: phase lead (50.8316 s + 8570.4) / (s + 8570.4), PI Kp 2, Ki 95 1/s
      im:        # inverse of the identified G0 of order 3 (fit 99.5 %); spacing 4 ticks = 1/1024 s
        nominal: {from: "study:benchmark_identification", order: 3}
        spacing: 4
      pe:
        order: 3
        delay_ms: {from: "study:benchmark_identification"}
      kf_adc:
        q: 4
        spacing: 4
        theta0: {from: "study:benchmark_identification"}
      aem_ac:
        nominal: {from: "study:benchmark_identification", order: 3}
        spacing: 4
      proposed:
        nominal: {from: "study:benchmark_identification", order: 3}
        spacing: 4
        kp: 2.0
        ki: 1.0
      ats: {}    # ATS_setup.m: window 1 s, SN 16 at 1024 Hz (64 here), a0 1, a1 0.020 s, 20 Hz 6th-order filter
      ats_openfresco: {type: ats, implementation: openfresco}   # the same settings, OpenFresco's algorithm
