# The demo's simulated mission with SCA1B from the star cameras alone: the
# configuration of the SCA1B target (RMS vs truth <= 10 um per axis). Overlay on config.yaml:
#   .venv/bin/snakemake --profile workflow/profiles/default \
#       --configfile config.yaml config/simulation_star_camera.yaml --config source=synthetic
simulation:
  sca_mode: star_camera                # no gyro fusion: the star cameras' white error at every period
  sca_white_urad: [12.0, 12.0, 35.0]   # per SRF axis at 1 Hz (flight star cameras: 10-35 urad)
