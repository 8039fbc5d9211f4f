# yaml-language-server: $schema=schema.json
# Regression baseline: a fast subset of the main paths (tracking of a sine and a chirp through
# every controller type, a sweep axis, and a short virtual RTHS), a few seconds on 2 cores.
#   rths run example:baseline --out /tmp/bl -q
#   rths check /tmp/bl --baseline example:baseline                          # CI: exit 0 when nothing moved
#   rths check /tmp/bl --baseline rths/data/baselines/baseline --update     # in a clone, after an intended change only
# rths/data/baselines/baseline/<study>/ (package data: example:baseline) holds the stored indicators.parquet,
# summary.parquet and runs/*.json.
description: regression baseline for `rths check` (--baseline example:baseline)
defaults:
  sample_rate_hz: 1024
  substeps: 2

studies:
  # prescribed displacements: a 2 Hz sine and a 0.5-8 Hz chirp, 5 mm, 5 s (0.5 s ramps), six controllers
  - study: baseline
    signals:
      sine_2hz: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 5.0, ramp_s: 0.5}
      chirp: {type: chirp, f0_hz: 0.5, f1_hz: 8.0, amplitude_m: 0.005, duration_s: 5.0, ramp_s: 0.5}
    controllers:
      none: {}
      im: {nominal: {paper_table4: 2}}
      aem_ac: {q: 4, R: 1e-4}
      proposed: {kp: 2.0, ki: 1.0}
      pe: {order: 3, delay_ms: 21.5}
      kf_adc: {q: 4, theta0: [297.1, -740.2, 612.9, -168.8]}
    sweep:                 # one sweep axis, so that the axis columns are part of the check
      controllers.aem_ac.spacing: [1, 5]

  # virtual RTHS of the paper's 3-story frame on a 5 s synthetic record, IM and proposed
  - study: baseline_vrths
    vrths:
      structure: {preset: paper_3story}
      records:
        syn: {type: synthetic, seed: 1, duration_s: 5.0}
      scaling: {pga_g: [0.4]}
    controllers:
      im: {nominal: {paper_table4: 2}}
      proposed: {kp: 2.0, ki: 1.0}
