# The demo's mission (fused star-camera + IMU SCA1B, compact events) with angular scale factors of
# 3 % on every axis (+3 / -3 / +3 %, AF x / y / z) and a ~1 mrad misalignment: beyond the
# estimator's scale-factor budget (estimate.scale_factor_sigma, 0.6 %), with an SCA1B that measures
# the pitch and roll scales (unlike config/simulation_angular_scale.yaml, whose star-camera SCA1B
# leaves pitch and yaw at the prior): the case where the mission calibration acc_cal must save the
# solution (issue 28). The linear scale factors are zero, so that the angular ones are the only
# instrument error under test (neither acc nor acc_cal can see a linear one; the budget covers it).
# Overlay on config.yaml:
#   .venv/bin/snakemake --profile workflow/profiles/default \
#       --configfile config.yaml config/simulation_angular_scale_fused.yaml --config source=synthetic
simulation:
  lin_scale: [0.0, 0.0, 0.0]     # no linear scale-factor error (the one ACC and SCA1B data cannot see)
  ang_scale: [0.03, -0.03, 0.03] # angular scale-factor errors of 3 % (AF x = pitch, y = yaw, z = roll)
  ang_misalign_mrad: [0.5, -0.7, 0.4]  # ~1 mrad misalignment of the angular axes (rotation vector, AF)
