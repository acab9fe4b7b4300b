# The environment every rule runs in with `snakemake --sdm conda` (conda or mamba on the nodes).
# Same versions as requirements.txt (tests/package/test_ecosystem.py fails on any drift); the package
# itself is not installed here: the rules run it from this checkout's src/ (PYTHONPATH, set in
# workflow/rules/common.smk), so a code edit needs no new environment. Snakemake and its SLURM
# executor plugin drive the workflow and are not needed inside a job's environment: they stay
# in the submitting environment (requirements.txt or environment.yml).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - numpy==2.4.6
  - scipy==1.17.1
  - xarray==2026.9.0
  - pandas==3.1.1
  - pyarrow==26.0.1
  - matplotlib-base==3.11.2   # matplotlib without a GUI toolkit (the rules draw with Agg)
  - h5netcdf==1.8.2
  - h5py==3.16.0
  - pyyaml==6.0.3
  - requests==2.34.2
  - tqdm==4.70.1
  - jsonschema==4.26.0
  - papermill==2.7.0
  - nbformat==5.11.1
  - nbconvert==7.17.2
  - ipykernel==7.4.0
  - jupyter==1.1.1
  - jupytext==1.19.6
  - pip
  - pip:
      - ppigrf==2.1.0
