# SLURM clusters (snakemake-executor-plugin-slurm 2.8, snakemake 9). Nothing to edit here for a
# typical cluster; partition and account come from the environment, as sbatch itself reads them:
#
#   export SBATCH_PARTITION=<partition>   # unset: the cluster's default partition (sinfo's '*')
#   export SBATCH_ACCOUNT=<account>       # unset: no -A (clusters without accounting/accounts)
#   .venv/bin/snakemake --profile workflow/profiles/slurm --config source=synthetic
#
# Pass neither --default-resources nor --set-resources on the command line: each replaces the
# whole block of that name below (a dry run with --set-resources event:mem_mb=2000 shows
# every other rule back at the 1000 MB / 10 min defaults). To change a rule's request, edit
# set-resources here, or in a copy of this directory used with --profile <copy>.
# After a crash: scancel the dead run's jobs (squeue --me), snakemake --unlock with the same
# arguments, then the same command again (rerun-incomplete redoes the jobs cut short).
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

# An event's steps (windows -> 01_filter -> 02_spectra -> 03_estimate) are one rule, `event`,
# run in one Jupyter kernel (cmoffset.steps.chain): one SLURM job per event. Downloads
# (fetch_*) are localrules of the workflow and run on the submitting host (compute nodes are
# often offline).

# Resources, sized from measurements: the benchmark files (results/benchmarks/**.tsv) of local
# runs of the simulated mission on the 2-core development machine (one event on an idle
# machine; all 25 events while other work kept the load average at 7-12), and the memory of
# each job as SLURM counts it in make slurm-test (RSS summed over the job's processes, sampled
# every 0.5 s; a job holds the batch step's Snakemake, 219-226 MB, and the job step's Snakemake
# with the rule's processes):
#   rule              wall max (s)     rule RSS (MB),      SLURM job   -> mem_mb  runtime (min)
#                     idle / loaded    max of 25 events    total (MB)
#   simulate_mission    12 / 216        1022 (1120*)         1550**      2400        15
#   windows              3 / 36          312                  731        1100         5
#   nb_filter           13 / 75          526                  962        1500         5
#   nb_spectra          11 / 67          508                  910        1400         5
#   nb_estimate         12 / 82          592                 1016        1600         6
#   aggregate            8 / 28          355 (1 event)        877        1400        20
#   other (events)      <1               -                    539        1000        10
#   (* the larger of the two measured peaks, is used; ** the 1-event job,
#   1062 MB, plus the 25-event rule's extra RSS over the 1-event one, 1120 - 637 MB)
# mem_mb = 1.5 x the SLURM job total, rounded up to 100 MB: SLURM kills a job at its limit on
# clusters that enforce memory, and a real event (up to 12 h, possibly across two UTC days)
# can be longer than the simulated ones. Summed RSS counts shared pages once per process, so
# it is at least what a memory cgroup charges. runtime = at least 5 min and at least 4 x the
# slowest run seen (on the loaded machine): a job also pays the interpreter and Snakemake
# start-up on the node, and a cold shared filesystem is slower than a local disk; too long a
# limit only delays backfill. The aggregate's time grows with the number of events: 20 min.
# The event rule runs the four per-event steps in one kernel, one after the other: it asks for
# the largest of their mem_mb (1600 MB: the steps' data are freed between them, the imports
# stay) and the sum of their runtimes (21 min), what the group job of the four steps asked for
# when they were four rules. cpus_per_task follows each rule's threads (simulate_mission: 2).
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
    mem_mb: 2400
    runtime: 15
  event:
    mem_mb: 1600
    runtime: 21
  aggregate:
    mem_mb: 1400
    runtime: 20
resources:
  - downloads=8
