$schema: "https://json-schema.org/draft/2020-12/schema"
description: cmoffset config.yaml (config/README.md). Every key is documented in config.yaml.
type: object
additionalProperties: false
required: [satellites, start, end, source, results, data_root, trims_files, af_to_srf, filters, estimate]
properties:
  satellites:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, enum: [C, D]}
  start: {type: [string, object], description: "UTC date YYYY-MM-DD"}
  end: {type: [string, object], description: "UTC date YYYY-MM-DD"}
  source: {type: string, enum: [isdc, podaac, local, synthetic]}
  local_root: {type: string}
  soe: {type: string, description: "TN-01_SOE.txt: URL, path, or auto (the source's own copy)"}
  sce: {default: auto, type: string, description: "TN-01a_SCE.txt (the CoM calibration campaigns and trims): URL, path, or auto (the source's own copy)"}
  jpl_file:
    default: auto
    type: [string, "null"]
    description: "CSV of JPL's CoM values (satellite, date (validity start, UTC), x_um, y_um, z_um, frame SRF, optional sigma_*_um); auto = the simulated mission's table with source synthetic, none otherwise; null = none"
  trims_files:
    description: "CoM trim table (paper Table 2 format) per satellite; every satellite of `satellites` needs one (replaces trims_file)"
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      C: {type: string}
      D: {type: string}
  results: {type: string}
  data_root: {type: string}
  max_events: {type: integer, minimum: 0}
  figure_event: {type: string, pattern: "^[CD]_\\d{4}-\\d{2}-\\d{2}(_\\d+)?$"}
  fetch:
    type: object
    additionalProperties: false
    properties:
      isdc_url: {default: "https://isdc-data.gfz.de/grace-fo", type: string, pattern: "^https?://"}
      podaac_short_names:
        default: {L1A: GRACEFO_L1A_ASCII_GRAV_JPL_RL04, L1B: GRACEFO_L1B_ASCII_GRAV_JPL_RL04}
        type: object
      retries: {default: 5, type: integer, minimum: 1}
      backoff_s: {default: 2.0, type: number, minimum: 0}
      timeout_s: {default: 60.0, type: number, exclusiveMinimum: 0}
      workers: {default: 4, type: integer, minimum: 1}
      verify_cached: {default: false, type: boolean}
      progress: {default: true, type: boolean}
      soe_isdc_relpath: {default: "DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt", type: string}
      soe_podaac_url:
        default: "https://archive.podaac.earthdata.nasa.gov/podaac-ops-cumulus-docs/gracefo/open/docs/TN-01_SOE.txt"
        type: string
        pattern: "^https?://"
      sce_isdc_relpath: {default: "DOCUMENTS/TECHNICAL_NOTES/TN-01a_SCE.txt", type: string}
      sce_podaac_url:
        default: "https://archive.podaac.earthdata.nasa.gov/podaac-ops-cumulus-docs/gracefo/open/docs/TN-01a_SCE.txt"
        type: string
        pattern: "^https?://"
  af_to_srf:
    type: object
    additionalProperties: false
    required: [x, y, z]
    properties:
      x: {type: string, pattern: "^[+-]?[XYZxyz]$"}
      y: {type: string, pattern: "^[+-]?[XYZxyz]$"}
      z: {type: string, pattern: "^[+-]?[XYZxyz]$"}
  events:
    type: object
    additionalProperties: false
    properties:
      merge_gap_h: {type: number, exclusiveMinimum: 0}
      pad_s: {type: number, minimum: 0}
      jpl_max_age_d: {type: number, exclusiveMinimum: 0, description: "max delay (days) of a JPL value's validity start after the event's stop to pair it"}
      include_tests: {default: true, type: boolean, description: "also process the SCE's 'CoM calibration test' campaigns (flagged test in events.csv)"}
      trims_from: {default: mtea, type: string, enum: [mtea, sce, trims_files], description: "where the trims come from: the SOE MTEA moves (mm, times the MTE ratio the log's stated trims give; a trim only the SCE states is kept), the SCE's stated microns (an MTEA move it does not state is kept), or the trims_files tables; every source is checked against the others where both reach"}
      match_tolerance_s: {default: 300.0, type: number, exclusiveMinimum: 0, description: "a window and an SCE manoeuvre (minute resolution, UTC) or a MAG1B torquer burst agree when their starts differ by less than this"}
  windows:
    type: object
    additionalProperties: false
    properties:
      period_s: {default: 12.0, type: number, exclusiveMinimum: 0}
      duration_s: {default: 180.0, type: number, exclusiveMinimum: 0}
      min_duration_s: {default: 60.0, type: number, exclusiveMinimum: 0}
      min_snr: {default: 8.0, type: number, exclusiveMinimum: 0}
      use_mag1b: {default: "auto", enum: [auto, true, false]}
      search_records: {default: true, type: boolean, description: "search the ACC first where the SCE log's manoeuvre times and the MAG1B torquer bursts say a sub-manoeuvre is, at the known-epoch threshold (cmoffset.estimator.known_epochs); the blind scan stays"}
      known_epoch_false_alarm: {default: 0.001, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "false-alarm probability of one search at a known epoch: the threshold is the chi-square(6) quantile of the lock-in statistic over the known span (4.74 sigma for 1e-3 at one trial)"}
  filters:
    type: object
    additionalProperties: false
    required: [cascade]
    properties:
      bridge_max_s: {default: 1.0, type: number, minimum: 0}
      pulse_k_mad: {default: 8.0, type: number, exclusiveMinimum: 0}
      pulse_median_s: {default: 2.1, type: number, exclusiveMinimum: 0}
      pulse_margin_s: {default: 0.5, type: number, minimum: 0}
      pulse_edge_span_s: {default: [1.0, 3.0], type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
      pulse_trend_degree: {default: 5, type: integer, minimum: 0, maximum: 12}
      pulse_max_per_window: {default: 5, type: integer, minimum: -1, description: "default 5; -1 = no limit"}
      thruster_match_s: {default: 1.0, type: number, minimum: 0, description: "default 1 (s)"}
      detrend: {default: "linear", type: string, enum: [linear, constant, none]}
      zero_phase: {default: true, type: boolean}
      cascade:
        default: [{"btype": "highpass", "order": 3, "cutoff_hz": 0.03}, {"btype": "highpass", "order": 5, "cutoff_hz": 0.04}, {"btype": "lowpass", "order": 4, "cutoff_hz": 0.166}]
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [btype, order, cutoff_hz]
          properties:
            btype: {type: string, enum: [highpass, lowpass, bandpass, bandstop]}
            order: {type: integer, minimum: 1, maximum: 12}
            cutoff_hz:
              oneOf:
                - {type: number, exclusiveMinimum: 0, exclusiveMaximum: 5}
                - {type: array, items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 5}, minItems: 2, maxItems: 2}
  estimate:
    type: object
    additionalProperties: false
    properties:
      hac_lag_s: {default: 60.0, type: number, minimum: 0}
      hac_taper: {default: "parzen", type: string, enum: [none, bartlett, parzen]}
      pulse_action: {default: "bridge", type: string, enum: [bridge, drop, none]}
      min_window_fraction: {default: 0.5, type: number, minimum: 0, maximum: 1}
      min_rel_eig: {default: 1.0e-06, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      max_sigma_um: {default: 100.0, type: number, exclusiveMinimum: 0}
      step_action: {default: "regress", type: string, enum: [regress, drop, none]}
      step_window_s: {default: 60.0, type: number, exclusiveMinimum: 0}
      step_k_sigma: {default: 8.0, type: number, exclusiveMinimum: 0}
      step_max_bias_sigma: {default: 0.1, type: number, exclusiveMinimum: 0}
      step_shape_terms: {default: 3, type: integer, minimum: 1, maximum: 5}
      residual_test: {default: "influence", type: string, enum: [influence, drop, report], description: "default influence"}
      residual_p_value: {default: 0.001, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      min_rel_info: {default: 0.001, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      orbital_rate_srf_y_rad_s: {default: 0.0, type: number}
      psd_nperseg: {default: 2048, type: integer, minimum: 64}
      crb_min_gain: {default: 0.1, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      scale_factor_sigma: {default: 0.006, type: number, minimum: 0, maximum: 0.1}
      weights_af:
        default: [0.01, 1.0, 1.0]
        type: array
        minItems: 3
        maxItems: 3
        items: {type: number, exclusiveMinimum: 0}
      sigma: {default: "hac", type: string, enum: [hac, paper]}
      robust: {default: false, type: boolean}
      huber_k: {default: 1.345, type: number, exclusiveMinimum: 0}
      guard_s: {default: 120.0, type: number, minimum: 0}
      min_windows: {default: 1, type: integer, minimum: 1}
  sca1b:
    type: object
    additionalProperties: false
    properties:
      enabled: {default: true, type: boolean}
      max_lag_s: {default: 5.0, type: number, exclusiveMinimum: 0}
      method: {default: "parametric", type: string, enum: [parametric, differenced]}
      poly_degree: {default: 3, type: integer, minimum: 0, maximum: 6}
      min_correlation: {default: 0.9, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
  paper:
    type: object
    additionalProperties: false
    properties:
      rms_acc_sca1b_um: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      rms_acc_jpl_um: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      jpl_before: {default: "2021-10-01", type: [string, object], description: "default 2021-10-01: acc-jpl RMS over the events before this UTC date (paper section 3)"}
  simulation:
    type: object
    additionalProperties: false
    properties:
      seed: {default: 0, type: integer}
      n_events: {default: 25, type: integer, minimum: 1, maximum: 25}
      acc_degraded_noise_scale: {default: 10.0, type: number, minimum: 1, description: "default 10: ACC noise multiplier of GRACE-FO D from launch + 30 d (paper 1.1); 1 = not modelled"}
      pad_s: {default: 3600.0, type: number, minimum: 0}
      workers: {default: 2, type: integer, minimum: 1}
      noise_scale: {default: 1.0, type: number, minimum: 0}
      jpl_noise_um: {default: 3.0, type: number, minimum: 0}
      d0_um: {default: [97.0, -99.0, 45.0], type: array, items: {type: number}, minItems: 3, maxItems: 3}
      drift_um_per_yr: {default: [8.0, -2.0, 9.0], type: array, items: {type: number}, minItems: 3, maxItems: 3}
      mag1b: {default: true, type: boolean}
      sca_noise_urad: {default: null, type: array, items: {type: number, minimum: 0}, minItems: 3, maxItems: 3}
      sca_white_urad: {default: null, type: array, items: {type: number, minimum: 0}, minItems: 3, maxItems: 3}
      sca_mode: {default: "fused", type: string, enum: [fused, star_camera], description: "default fused"}
      span_h:
        default: null
        description: "default null (compact plan); config/simulation_harsh.yaml: [8, 12]"
        oneOf:
          - {type: "null"}
          - {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2, maxItems: 2}
      mtq_rise_s: {default: 0.0, type: number, minimum: 0, maximum: 1.5, description: "default 0 (s)"}
      mtq_tau_s: {default: 0.0, type: number, minimum: 0, maximum: 0.6, description: "default 0 (s); config/simulation_harsh.yaml: 0.15"}
      eclipse_near_window: {default: false, type: boolean, description: "default false"}
      eclipse_near_window_s: {default: 300.0, type: number, minimum: 0, description: "default 300 (s)"}
      srp_m_s2: {default: 1.5e-08, type: number, minimum: 0, description: "default 1.5e-8"}
      lin_scale_sigma: {default: 0.006, type: number, minimum: 0, description: "default 0.006"}
      lin_scale:
        default: null
        description: "default null (drawn)"
        oneOf:
          - {type: "null"}
          - {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      ang_scale_sigma: {default: 0.006, type: number, minimum: 0, description: "default 0.006"}
      ang_scale:
        default: null
        description: "default null (drawn)"
        oneOf:
          - {type: "null"}
          - {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      ang_misalign_mrad: {default: [0.0, 0.0, 0.0], type: array, items: {type: number}, minItems: 3, maxItems: 3, description: "default [0, 0, 0]"}
      coupling_m_s2_per_Am2:
        default: null
        description: "default null (none); 3x3, SRF"
        oneOf:
          - {type: "null"}
          - type: array
            minItems: 3
            maxItems: 3
            items: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
  mission:
    type: object
    additionalProperties: false
    properties:
      calibrate: {default: true, type: boolean}
      min_sca_snr: {default: 10.0, type: number, minimum: 0}
      ang_scale_prior_sigma: {default: 0.05, type: number, exclusiveMinimum: 0}
      ang_misalign_prior_rad: {default: 0.005, type: number, exclusiveMinimum: 0}
      determined_variance_ratio: {default: 0.25, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      k_prior:
        default: scale_budget
        type: string
        enum: [scale_budget, weak]
        description: "the K acc_cal uses. scale_budget: the measured K weighed against the ACC scale budget estimate.scale_factor_sigma by information (the budget as the prior of each angular scale, in place of ang_scale_prior_sigma), an axis kept as measured where the data reject the budget at budget_false_alarm; weak: the measured K (data and the weak prior ang_scale_prior_sigma alone)"
      budget_false_alarm: {default: 0.01, type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "per angular axis: the probability that an axis within the scale budget is taken as outside it (its measured K kept)"}
      coupling: {default: true, type: boolean, description: "the torquer-locked coupling estimated jointly where filtered.nc holds the filtered dipole"}
      coupling_prior_sigma: {default: 1.0e-12, type: number, exclusiveMinimum: 0, description: "m/s^2 per A m^2"}
      drift: {default: "random_walk", type: string, enum: [random_walk, integrated_random_walk]}
      process_noise_um2_per_day:
        default: null
        description: "null: estimated from the events"
        oneOf:
          - {type: "null"}
          - {type: number, minimum: 0}
      trim_sigma_um: {default: 100.0, type: number, exclusiveMinimum: 0}
      timeseries_method: {default: "acc_cal", type: string, enum: [acc_cal, acc]}
