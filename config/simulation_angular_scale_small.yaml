# The harsh mission (config/simulation_harsh.yaml) with angular scale factors of 0.3 % sd (the
# config's seed draws -0.08 / -0.19 / +0.37 %): a few 0.1 %, within the estimator's scale-factor
# budget (estimate.scale_factor_sigma, 0.6 %) and measured by the star-camera-only SCA1B to about
# the same: the case where the mission calibration must do no harm (acc_cal against acc; issue 28).
# Overlay on config.yaml:
#   .venv/bin/snakemake --profile workflow/profiles/default \
#       --configfile config.yaml config/simulation_angular_scale_small.yaml --config source=synthetic
simulation:
  span_h: [8.0, 12.0]            # events as long as in paper Table 1
  mtq_tau_s: 0.15                # inductive torquers: the coil current follows each switch first-order, time constant 0.15 s
  eclipse_near_window: true      # windows placed next to shadow entries/exits where the orbit allows
  eclipse_near_window_s: 180.0   # ... inside or within 3 min of a window
  srp_m_s2: 3.0e-8               # a few 1e-8 m/s^2 SRP change across each ~10-20 s penumbra
  sca_mode: star_camera          # SCA1B from the star cameras alone (no gyro fusion)
  sca_white_urad: [12.0, 12.0, 35.0]   # white star-camera noise per SRF axis at 1 Hz
  lin_scale_sigma: 0.006         # per-mission ACC scale-factor errors: 0.6 % linear
  ang_scale_sigma: 0.003         # ... and 0.3 % angular: within estimate.scale_factor_sigma
  ang_misalign_mrad: [0.5, -0.7, 0.4]  # ~1 mrad misalignment of the angular axes (rotation vector, AF)
