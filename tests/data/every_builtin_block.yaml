# Every built-in block in a few ticks each: tests/test_engine.py runs it as plain Python and
# compiled, and the tables and histories must be the same bit for bit.
defaults:
  sample_rate_hz: 1024
  substeps: 2
  save_histories: true
  controllers:
    none: {}
    im: {nominal: {paper_table4: 2}}
    aem_ac: {q: 4, R: 1e-4}
    proposed: {kp: 2.0, ki: 1.0}
    pe: {order: 3, delay_ms: 12.0}
    kf_adc: {q: 4, theta0: [2.0, -1.5, 0.8, -0.3]}
    ats: {}
    lead_pi: {}
studies:
  - study: prescribed
    plant: {sensor_noise: {displacement_rms_m: 1.0e-6, force_rms_n: 5.0}}
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.25}
      chirp: {type: chirp, f0_hz: 0.1, f1_hz: 10.0, amplitude_m: 0.005, duration_s: 0.25}
    sweep:
      plant.model: [servo_hydraulic, ideal]
  - study: benchmark_plant
    sample_rate_hz: 4096
    plant: {model: silva2020}
    sensors:
      - {type: band_limited_noise, displacement_power: 6.25e-14, force_power: 1.16e-3}
      - {type: converter, saturation: 3.8, quantum: 3.814697265625e-06}
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.1}
  - study: vrths_cdm
    vrths:
      structure: {preset: paper_3story}
      integrator: cdm
      records:
        synthetic: {type: synthetic, seed: 1, duration_s: 0.25}
      scaling: {pga_g: [0.4]}
  - study: vrths_zoh
    controllers:
      proposed: {kp: 2.0, ki: 1.0}
      kf_adc: {q: 4, theta0: [2.0, -1.5, 0.8, -0.3]}
    vrths:
      structure: {preset: paper_3story}
      integrator: zoh
      records:
        synthetic: {type: synthetic, seed: 2, duration_s: 0.25}
      scaling: {pga_g: [0.6]}
