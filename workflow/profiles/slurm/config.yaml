# SLURM clusters (snakemake-executor-plugin-slurm 2.8, snakemake 9). Nothing to edit here for a
# typical cluster; partition and account come from the environment, as sbatch itself reads them:
#
#   export SBATCH_PARTITION=<partition>   # unset: the cluster's default partition (sinfo's '*')
#   export SBATCH_ACCOUNT=<account>       # unset: no -A (clusters without accounting/accounts)
#   .venv/bin/snakemake --profile workflow/profiles/slurm --config source=synthetic
#
# Do not pass --default-resources on the command line: it replaces the whole default-resources
# block below (memory and time limits included). To change one rule, use
# --set-resources RULE:mem_mb=... (it adds to set-resources) or edit this file.
# After a crash: snakemake --unlock with the same arguments, then the same command again
# (rerun-incomplete redoes the jobs that were cut short).
executor: slurm
jobs: 50
keep-going: true
rerun-incomplete: true
# Outputs written on a compute node may show up late on the submit host's shared filesystem.
latency-wait: 60

# Job status from squeue, which needs no accounting database (sacct, the plugin's choice whenever
# the binary exists, fails with "Slurm accounting storage is disabled" and the run waits forever).
# squeue sees a job for MinJobAge after it ends (default 300 s); the plugin polls at most every
# 180 s, and switches to sacct itself if MinJobAge is below 3 x the initial wait.
slurm-status-command: squeue
# First status check 5 s after submission (the plugin's default, 40 s, is longer than most of
# this workflow's jobs); later checks back off by 10 s each up to 180 s while nothing finishes.
slurm-init-seconds-before-status-checks: 5

# Per-event steps run as one SLURM job per event (one scheduling round instead of four):
# windows -> 01_filter -> 02_spectra -> 03_estimate of one event are one connected component,
# and group-components 1 makes each component its own job. The group asks for the largest
# mem_mb and the sum of the runtimes of its rules. Downloads (fetch_*) are localrules and run on
# the submitting host (compute nodes are often offline).
groups:
  windows: event
  nb_filter: event
  nb_spectra: event
  nb_estimate: event
group-components:
  event: 1

# Resources, sized from the benchmark files (results/benchmarks/**.tsv) of a local run of the
# 25-event simulated mission on the 2-core development machine (both cores busy):
#   rule              wall max (s)   max_rss max (MB)   -> mem_mb  runtime (min)
#   simulate_mission          53          1024 (1120*)     1700        15
#   windows                    4.8         307              500         5
#   nb_filter                 13.2         526              800         5
#   nb_spectra                14.8         508              800         5
#   nb_estimate               20.1         592              900         5
#   aggregate (25 events)      -            -              2000        20
#   (* the peak reported in issue 12 on another run; the larger of the two is used)
# mem_mb = 1.5 x the largest peak RSS, rounded up to 100 MB: SLURM kills a job at its limit on
# clusters that enforce memory, and a real event (up to 12 h, possibly across two UTC days)
# can be longer than the simulated ones. runtime = at least 5 min and at least 10 x the slowest
# run: a job also pays the interpreter and Snakemake start-up on the node, and a cold shared
# filesystem can be an order of magnitude slower than a local disk; too long a limit only
# delays backfill. cpus_per_task follows each rule's threads (only simulate_mission uses 2).
default-resources:
  # Evaluated by Snakemake as Python expressions: '' means "not given" to the plugin.
  slurm_partition: "__import__('os').environ.get('SBATCH_PARTITION', '')"
  slurm_account: "__import__('os').environ.get('SBATCH_ACCOUNT', '')"
  runtime: 10
  mem_mb: 1000
  cpus_per_task: 1
set-resources:
  simulate_mission:
    cpus_per_task: 2
    mem_mb: 1700
    runtime: 15
  windows:
    mem_mb: 500
    runtime: 5
  nb_filter:
    mem_mb: 800
    runtime: 5
  nb_spectra:
    mem_mb: 800
    runtime: 5
  nb_estimate:
    mem_mb: 900
    runtime: 5
  aggregate:
    mem_mb: 2000
    runtime: 20
resources:
  - downloads=8
