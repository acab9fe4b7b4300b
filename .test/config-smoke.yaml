# One simulated event end to end (make smoke; tests/workflow/test_smoke.py). Merged over config.yaml.
source: synthetic
max_events: 1
simulation:
  n_events: 1
