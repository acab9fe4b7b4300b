$schema: "https://json-schema.org/draft/2020-12/schema"
description: cmoffset config.yaml (DESIGN.md section 5). Every key is documented in config.yaml.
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
  soe: {type: string, description: "URL, path, or auto"}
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
      isdc_url: {type: string, pattern: "^https?://"}
      podaac_short_names: {type: object}
      retries: {type: integer, minimum: 1}
      backoff_s: {type: number, minimum: 0}
      timeout_s: {type: number, exclusiveMinimum: 0}
      workers: {type: integer, minimum: 1}
      verify_cached: {type: boolean}
      progress: {type: boolean}
      soe_isdc_relpath: {type: string}
      soe_podaac_url: {type: string, pattern: "^https?://"}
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
      jpl_max_age_d: {type: number, exclusiveMinimum: 0, description: "max delay (days) of a JPL VCM after the bracket to pair it"}
  windows:
    type: object
    additionalProperties: false
    properties:
      period_s: {type: number, exclusiveMinimum: 0}
      duration_s: {type: number, exclusiveMinimum: 0}
      min_duration_s: {type: number, exclusiveMinimum: 0}
      min_snr: {type: number, exclusiveMinimum: 0}
      use_mag1b: {enum: [auto, true, false]}
  filters:
    type: object
    additionalProperties: false
    required: [cascade]
    properties:
      bridge_max_s: {type: number, minimum: 0}
      pulse_k_mad: {type: number, exclusiveMinimum: 0}
      pulse_median_s: {type: number, exclusiveMinimum: 0}
      pulse_margin_s: {type: number, minimum: 0}
      pulse_edge_span_s: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
      pulse_trend_degree: {type: integer, minimum: 0, maximum: 12}
      detrend: {type: string, enum: [linear, constant, none]}
      zero_phase: {type: boolean}
      cascade:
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
      hac_lag_s: {type: number, minimum: 0}
      hac_taper: {type: string, enum: [none, bartlett, parzen]}
      pulse_action: {type: string, enum: [bridge, drop, none]}
      min_window_fraction: {type: number, minimum: 0, maximum: 1}
      min_rel_eig: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      max_sigma_um: {type: number, exclusiveMinimum: 0, description: "default 100"}
      step_action: {type: string, enum: [regress, drop, none], description: "default regress"}
      step_window_s: {type: number, exclusiveMinimum: 0, description: "default 60"}
      step_k_sigma: {type: number, exclusiveMinimum: 0, description: "default 8"}
      step_max_bias_sigma: {type: number, exclusiveMinimum: 0, description: "default 0.1"}
      step_shape_terms: {type: integer, minimum: 1, maximum: 5, description: "default 3"}
      residual_test: {type: string, enum: [drop, report], description: "default drop"}
      residual_p_value: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "default 1e-3"}
      min_rel_info: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      orbital_rate_srf_y_rad_s: {type: number}
      psd_nperseg: {type: integer, minimum: 64}
      crb_min_gain: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      scale_factor_sigma: {type: number, minimum: 0, maximum: 0.1}
      weights_af:
        type: array
        minItems: 3
        maxItems: 3
        items: {type: number, exclusiveMinimum: 0}
      sigma: {type: string, enum: [hac, paper]}
      robust: {type: boolean}
      huber_k: {type: number, exclusiveMinimum: 0}
      guard_s: {type: number, minimum: 0}
      min_windows: {type: integer, minimum: 1}
  sca1b:
    type: object
    additionalProperties: false
    properties:
      enabled: {type: boolean}
      max_lag_s: {type: number, exclusiveMinimum: 0}
      method: {type: string, enum: [parametric, differenced], description: "default parametric"}
      poly_degree: {type: integer, minimum: 0, maximum: 6, description: "default 3"}
      min_correlation: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "default 0.9"}
  paper:
    type: object
    additionalProperties: false
    properties:
      rms_acc_sca1b_um: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      rms_acc_jpl_um: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      jpl_before: {type: [string, object]}
  simulation:
    type: object
    additionalProperties: false
    properties:
      seed: {type: integer}
      n_events: {type: integer, minimum: 1, maximum: 25}
      acc_degraded_noise_scale: {type: number, minimum: 1, description: "default 10: ACC noise multiplier of GRACE-FO D from launch + 30 d (paper 1.1); 1 = not modelled"}
      pad_s: {type: number, minimum: 0}
      workers: {type: integer, minimum: 1}
      noise_scale: {type: number, minimum: 0}
      jpl_noise_um: {type: number, minimum: 0}
      d0_um: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      drift_um_per_yr: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      mag1b: {type: boolean}
      sca_noise_urad: {type: array, items: {type: number, minimum: 0}, minItems: 3, maxItems: 3}
      sca_white_urad: {type: array, items: {type: number, minimum: 0}, minItems: 3, maxItems: 3}
      sca_mode: {type: string, enum: [fused, star_camera], description: "default fused"}
      span_h:
        description: "default null (compact plan); config/simulation_harsh.yaml: [8, 12]"
        oneOf:
          - {type: "null"}
          - {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2, maxItems: 2}
      mtq_rise_s: {type: number, minimum: 0, maximum: 1.5, description: "default 0 (s)"}
      eclipse_near_window: {type: boolean, description: "default false"}
      eclipse_near_window_s: {type: number, minimum: 0, description: "default 300 (s)"}
      srp_m_s2: {type: number, minimum: 0, description: "default 1.5e-8"}
      lin_scale_sigma: {type: number, minimum: 0, description: "default 0.006"}
      lin_scale:
        description: "default null (drawn)"
        oneOf:
          - {type: "null"}
          - {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      ang_scale_sigma: {type: number, minimum: 0, description: "default 0.006"}
      ang_scale:
        description: "default null (drawn)"
        oneOf:
          - {type: "null"}
          - {type: array, items: {type: number}, minItems: 3, maxItems: 3}
      ang_misalign_mrad: {type: array, items: {type: number}, minItems: 3, maxItems: 3, description: "default [0, 0, 0]"}
      coupling_m_s2_per_Am2:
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
      calibrate: {type: boolean, description: "default true"}
      min_sca_snr: {type: number, minimum: 0, description: "default 10"}
      ang_scale_prior_sigma: {type: number, exclusiveMinimum: 0, description: "default 0.05"}
      ang_misalign_prior_rad: {type: number, exclusiveMinimum: 0, description: "default 0.005"}
      determined_variance_ratio: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "default 0.25"}
      coupling: {type: boolean, description: "default true: the torquer-locked coupling estimated jointly where filtered.nc holds the filtered dipole"}
      coupling_prior_sigma: {type: number, exclusiveMinimum: 0, description: "default 1e-12 (m/s^2 per A m^2)"}
      drift: {type: string, enum: [random_walk, integrated_random_walk], description: "default random_walk"}
      process_noise_um2_per_day:
        description: "default null (estimated from the events)"
        oneOf:
          - {type: "null"}
          - {type: number, minimum: 0}
      trim_sigma_um: {type: number, exclusiveMinimum: 0, description: "default 100"}
      timeseries_method: {type: string, enum: [acc_cal, acc], description: "default acc_cal"}
