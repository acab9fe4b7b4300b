# The demo's mission (fused star-camera + IMU SCA1B, compact events) with angular scale factors of
# 0.3 % on every axis (+0.3 / -0.3 / +0.3 %, AF x / y / z) and a ~1 mrad misalignment: within the
# estimator's scale-factor budget (estimate.scale_factor_sigma, 0.6 %), and the pitch scale measured by
# the SCA1B to about the budget: the case where the mission calibration must do no harm (acc_cal
# against acc; issue 28). The same mission as config/simulation_angular_scale_fused.yaml but for the
# size of the angular scales; no linear scale factors, so that the angular ones are the only
# instrument error under test. Overlay on config.yaml:
#   .venv/bin/snakemake --profile workflow/profiles/default \
#       --configfile config.yaml config/simulation_angular_scale_small.yaml --config source=synthetic
simulation:
  lin_scale: [0.0, 0.0, 0.0]        # no linear scale-factor error (the one ACC and SCA1B data cannot see)
  ang_scale: [0.003, -0.003, 0.003] # angular scale-factor errors of 0.3 % (AF x = pitch, y = yaw, z = roll)
  ang_misalign_mrad: [0.5, -0.7, 0.4]  # ~1 mrad misalignment of the angular axes (rotation vector, AF)
