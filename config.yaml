# cmoffset configuration: every tunable of the workflow. Keys at the top level can be
# overridden on the command line: snakemake --config source=synthetic results=results/demo
# Validated at start against the package's schema, src/cmoffset/data/config.schema.yaml
# (every key explained in config/README.md).

# ---- what to process -------------------------------------------------------------
satellites: [C]                 # GRACE-FO C (and/or D)
start: 2018-05-22               # events (SCE campaigns) that start in [start, end] (UTC dates)
end: 2023-10-31
source: isdc                    # isdc | podaac | local | synthetic
local_root: data/mirror         # source=local: a copy of the archive tree (docs/formats.md)
soe: auto                       # TN-01_SOE.txt: URL or path; auto = the source's own copy (MTEA trim moves; no CMCAL in GRACE-FO's)
sce: auto                       # TN-01a_SCE.txt: URL or path; auto = the source's own copy. The CoM calibration campaigns
                                #   and the CoM change of each trim are written only here (operators' free text)
jpl_file: auto                  # CSV of JPL's CoM values (satellite, date, x_um, y_um, z_um, frame[, sigma_*_um]), see README;
                                #   auto = the simulated mission's table with source synthetic, none otherwise (the archive has none)
trims_files:                    # CoM trims per satellite (date, axis, amount_um, frame SRF); C: paper Table 2 (a cross-check of the SCE)
  C: config/trims_gracefo_c.csv
  D: config/trims_gracefo_d.csv #   (the paper lists none for D: an empty table)
results: results                # every output goes under here (docs/outputs.md)
data_root: data                 # raw cache (data/raw), synthetic mission (data/synthetic)
max_events: 0                   # 0 = all; N = only the first N events (smoke tests)
figure_event: C_2018-06-06      # whose sub-manoeuvres Fig. 2-5 show (the paper's: 2018-06-06); else the first event

# ---- data sources ------------------------------------------------------------------
fetch:
  isdc_url: https://isdc-data.gfz.de/grace-fo
  podaac_short_names:
    L1A: GRACEFO_L1A_ASCII_GRAV_JPL_RL04
    L1B: GRACEFO_L1B_ASCII_GRAV_JPL_RL04
  retries: 5                    # attempts per file on 5xx / timeouts / truncated transfers
  backoff_s: 2.0                # exponential backoff base
  timeout_s: 60
  workers: 4                    # bounded parallel downloads
  verify_cached: false          # true = re-check gzip CRC / tar of cached archives before use
  progress: true                # tqdm progress bars (bytes per download, files per batch)
  # soe: auto -> <isdc_url>/<soe_isdc_relpath> (isdc); PO.DAAC docs copy, then ISDC (podaac)
  soe_isdc_relpath: DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt
  soe_podaac_url: https://archive.podaac.earthdata.nasa.gov/podaac-ops-cumulus-docs/gracefo/open/docs/TN-01_SOE.txt
  sce_isdc_relpath: DOCUMENTS/TECHNICAL_NOTES/TN-01a_SCE.txt   # the SCE, beside the SOE
  sce_podaac_url: https://archive.podaac.earthdata.nasa.gov/podaac-ops-cumulus-docs/gracefo/open/docs/TN-01a_SCE.txt

# ---- frames and signs (docs/frames.md) ---------------------------------------------
# AF axis -> SRF axis it is parallel to (GRACE convention X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF)
af_to_srf: {x: "+Y", y: "+Z", z: "+X"}

# ---- events and sub-manoeuvres ----------------------------------------------------------
events:
  merge_gap_h: 24               # SCE campaigns of one satellite closer than this form one event
  pad_s: 1800                   # data read beyond each campaign (filter transients, noise PSD)
  jpl_max_age_d: 7.0            # a jpl_file value is the event's only if its validity starts within this after the event (no trim between)
  include_tests: true           # also the SCE's "CoM calibration test" campaigns (2018-06-04: one roll, pitch, yaw), flagged in events.csv
  trims_from: mtea              # mtea (the SOE's MTEA moves, mm x the MTE ratio of the log's stated trims) | sce (the log's "change in CoM of ... microns") | trims_files; a trim only one document states is kept; all checked where both reach
  match_tolerance_s: 300.0      # a window agrees with an SCE manoeuvre time (UTC minutes) / a MAG1B burst within this
windows:
  period_s: 12.0                # MTQ square-wave period (paper Table 1)
  duration_s: 180.0             # one sub-manoeuvre (paper Table 1)
  min_duration_s: 60.0          # shortest sub-manoeuvre detected (5 periods; shorter and longer than duration_s are found)
  min_snr: 8.0                  # detection threshold on the 83 mHz envelope
  use_mag1b: auto               # MAG1B is read when present (never required): its torquer bursts are searched first, their
                                # half-cycles from the currents, their phase from the ACC square wave (within 0.1 s on the demo)
  search_records: true          # search the ACC first where the SCE log and the MAG1B bursts say a manoeuvre is (one trial each)
  known_epoch_false_alarm: 1.0e-3   # false-alarm probability of one such search: threshold 4.74 sigma (chi-square, 6 dof)

# ---- filtering (paper section 2.1) ------------------------------------------------------
filters:
  detrend: linear               # linear | constant | none, applied before filtering
  zero_phase: true              # sosfiltfilt (true) or causal sosfilt on both sides (false)
  cascade:
    - {btype: highpass, order: 3, cutoff_hz: 0.030}
    - {btype: highpass, order: 5, cutoff_hz: 0.040}
    - {btype: lowpass,  order: 4, cutoff_hz: 0.166}
  bridge_max_s: 1.0             # gaps up to this are bridged by interpolation (samples masked)
  pulse_k_mad: 8.0              # thruster pulse: |remainder - median of its neighbours| > k robust sigma (false alarms erfc(k/sqrt 2) per sample)
  pulse_median_s: 2.1           # running-median length (a pulse must be shorter than half of it)
  pulse_margin_s: 0.5           # samples masked/bridged on each side of a pulse
  pulse_edge_span_s: [1.0, 3.0] # inside a window: s before/after each MTQ edge whose shape is learned from the window's edges
  pulse_trend_degree: 5         # inside a window: polynomial degree of the slow trend and of the square wave's amplitude
  pulse_max_per_window: 5       # more flagged stretches than this in one window = a misfit of the square-wave model, not
                                #   thrusters (~1 per 15 min): the window's flags are withdrawn and reported, not bridged (-1 = no limit)
  thruster_match_s: 1.0         # with THR1B: a detector flag and an activation match within this (s) in the cross-check

# ---- estimation (paper section 3.1) ----------------------------------------------------
estimate:
  weights_af: [0.01, 1.0, 1.0]  # P = diag(1/100, 1, 1) in AF, eq. 8
  sigma: hac                    # hac (residual-correlation aware, reported) | paper (eq. 9-10)
  robust: false                 # Huber re-weighting
  huber_k: 1.345
  guard_s: 120.0                # stretch around a window whose filtered samples feed it
  min_windows: 1
  hac_lag_s: 60.0               # residual autocovariance lags used by the hac sigma
  hac_taper: parzen             # none | bartlett | parzen lag window of the hac sum
  pulse_action: bridge          # bridge (interpolate before filtering) | drop (the window) | none
  min_window_fraction: 0.5      # drop a window with fewer usable samples than this
  min_rel_eig: 1.0e-6           # identifiability without a noise PSD: eigenvalue of AtPA / largest below this = undetermined
  max_sigma_um: 100.0           # identifiability: a direction whose sigma from the Fisher information exceeds this (the a priori
                                # CoM knowledge, trims keep it within ~100 um), or whose information is mostly ACC angular noise, is undetermined
  min_rel_info: 1.0e-3          # a window "constrains" an SRF component above this relative information
  orbital_rate_srf_y_rad_s: 0.0 # add the orbital rate about SRF Y to omega (paper: ignored, 0)
  psd_nperseg: 2048             # Welch segment of the noise PSD outside the windows (CRB)
  crb_min_gain: 0.1             # CRB band: where the cascade's (zero-phase) gain >= this. Below 0.1 lie the skirts and the square
                                # wave's 3rd harmonic (250 mHz, gain 0.04), whose Whittle information a 180 s window's leakage of the
                                # in-band noise (~-33 dB) makes unreachable: the bound is the same for any value in 0.1-0.5
  scale_factor_sigma: 0.006     # 1-sigma relative ACC scale-factor error (lin and ang axes), systematic budget
  step_action: regress          # steps of the linear accelerations (eclipse transitions): regress (nuisance) | drop (the window) | none
  step_window_s: 60.0           # step search: level + slope + step fitted over +- this, below the manoeuvre band
  step_k_sigma: 8.0             # a step is a peak of the combined step statistic above this many robust sigma
  step_max_bias_sigma: 0.1      # act on a step whose bias on d, if ignored, exceeds this fraction of the CRB sigma
  step_shape_terms: 3           # nuisance columns per step and axis: the fitted profile and its first time derivatives
  residual_test: influence      # a window whose residuals are inconsistent with the noise outside the windows: influence (dropped only
                                #   when leaving it out moves d beyond that change's noise; else kept at full weight, its misfit in the HAC
                                #   sigma) | drop (on the chi2 test alone: drops the strongest windows first under scale-factor misfits) | report
  residual_p_value: 1.0e-3      # ... at this p-value per event (divided among the windows and axes)
sca1b:
  enabled: true                 # the attitude-based solution (paper section 2.2, eq. 6)
  max_lag_s: 5.0                # search range of the SCA1B-ACC time alignment (a lag at its limit = convention_mismatch)
  method: parametric            # parametric (square-wave attitude model fitted to SCA1B, EIV-corrected) | differenced (eq. 6 rates)
  poly_degree: 3                # parametric: polynomial for the slow attitude motion within a window
  min_correlation: 0.9          # in-band ACC/SCA1B angular correlation below this (on axes whose SNR can reach it) = convention_mismatch

# ---- comparison with the paper -----------------------------------------------------------
paper:
  rms_acc_sca1b_um: [9.6, 9.3, 7.9]
  rms_acc_jpl_um: [7.4, 3.8, 4.7]
  jpl_before: 2021-10-01        # the paper compares with JPL before this date only

# ---- the simulated mission (source: synthetic) ----------------------------------------
simulation:
  seed: 20240205
  n_events: 25                  # first N of the 25-event calendar (2018-06-06 .. 2023-10), per satellite
                                # the mission holds every satellite of `satellites`: D calibrates 1-2 days after C
  acc_degraded_noise_scale: 10.0  # GRACE-FO D: ACC noise x this from launch + 30 d (paper 1.1: degraded a month
                                #   after launch; the paper gives no level, 10 is illustrative); 1 = not modelled
  pad_s: 3600                   # simulated (and written) data on each side of a calibration span
  workers: 2                    # processes simulating events in parallel
  noise_scale: 1.0              # multiplies every instrument noise (0 = noise-free instruments)
  jpl_noise_um: 3.0             # per-axis scatter of the SOE VCM ("JPL") values about the truth
  d0_um: [97.0, -99.0, 45.0]    # true CoM offset (SRF) at the first event, before the 2018 trims
  drift_um_per_yr: [8.0, -2.0, 9.0]   # slow CoM drift (SRF) between trims
  mag1b: true                   # also write MAG1B (magnetometer, torquer currents)
  sca_noise_urad: [20.0, 20.0, 100.0]  # SCA1B star-camera error about SRF X, Y, Z (rms), long periods (< 5 mHz)
  sca_white_urad: [1.0, 1.0, 3.0]      # SCA1B white error in the manoeuvre band, rms per 1 Hz sample (fused: gyro level; star_camera: the cameras' 10-35)
  sca_mode: fused               # fused (star cameras + IMU, as SCA1B RL04) | star_camera (white sca_white_urad only, no gyro)
  # what real data hold; config/simulation_harsh.yaml sets the hard cases
  span_h: null                  # [lo, hi]: first-to-last sub-manoeuvre span drawn in [lo, hi] h, as in paper Table 1 (~8-12 h; the harsh overlay
                                #   sets [8, 12]); null = the 7 windows in the first suitable slots (2.3-3.7 h), which keeps make demo within its
                                #   time budget (8-12 h events cost ~1.7x the CPU per event)
  mtq_rise_s: 0.0               # torquer dipole rise time at each square-wave edge (linear ramp, s; 0 = ideal step)
  mtq_tau_s: 0.0                # or: time constant of an inductive torquer (first-order coil current, s; 0 = none; not with mtq_rise_s)
  eclipse_near_window: false    # true: the plan prefers window times with a shadow entry/exit inside or near them
  eclipse_near_window_s: 300.0  # ... within this many seconds of the window edges
  srp_m_s2: 1.5e-8              # solar-radiation-pressure acceleration in sunlight (changes by this across a shadow transition)
  lin_scale_sigma: 0.006        # sd of the ACC linear scale-factor errors, drawn once per mission and AF axis
  lin_scale: null               # or explicit [x, y, z] (fraction, measured = (1 + s) true)
  ang_scale_sigma: 0.006        # sd of the ACC angular scale-factor errors, drawn once per mission and AF axis
  ang_scale: null               # or explicit [x, y, z]
  ang_misalign_mrad: [0.0, 0.0, 0.0]   # rotation vector (AF, mrad) applied to the true w' before the angular channels
  coupling_m_s2_per_Am2: null   # 3x3 (SRF): torquer-locked signal a += C m(t) in the linear channels; null = none

# ---- the whole mission: angular calibration (acc_cal) and the CoM time series ----
mission:
  calibrate: true               # calibrate the ACC angular channels against SCA1B over all events (method acc_cal)
  min_sca_snr: 10.0             # a window enters K only where its SCA1B square-wave amplitude has |y|/sigma >= this
  ang_scale_prior_sigma: 0.05   # prior sd of each angular scale (diagonal of K, about 1)
  ang_misalign_prior_rad: 0.005 # prior sd of each off-diagonal entry of K (misalignment, rad)
  determined_variance_ratio: 0.25   # an entry of K counts as determined where its variance < this x the prior's
  k_prior: scale_budget         # acc_cal's K: the measured K weighed against the ACC scale budget (estimate.scale_factor_sigma)
                                #   by information | weak: the measured K alone
  budget_false_alarm: 0.01      # an angular axis whose measured scale rejects the budget at this rate keeps its measured K
  coupling: true                # estimate the torquer-locked coupling C m(t) into the linear channels jointly with the
                                #   offsets (acc_cal includes it) where filtered.nc holds the filtered dipole (mtq_dipole_filtered)
  coupling_prior_sigma: 1.0e-12 # prior sd of each entry of C (m/s^2 per A m^2; 2.75e-11 m/s^2 at 27.5 A m^2, ~2.5 um of d on a roll)
  drift: random_walk            # d(t) between events: random_walk | integrated_random_walk
  process_noise_um2_per_day: null   # null = estimated from the events (maximum likelihood); or a number (um^2/day; /day^3 for IRW)
  trim_sigma_um: 100.0          # sd of a realised trim about its commanded amount (diffuse: the events on both sides decide)
  timeseries_method: acc_cal    # the cm_offsets.csv method the time series is built from (acc_cal | acc)
