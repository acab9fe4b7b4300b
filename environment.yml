# Conda alternative to the pinned pip environment (the tested path is `make`, with .venv); the
# same versions as requirements.txt and requirements-dev.txt (tests/package/test_ecosystem.py fails on
# any drift). The rules' own environment for `--sdm conda` is workflow/envs/cmoffset.yaml.
#   conda env create -f environment.yml && conda activate cmoffset && pip install --no-deps -e .
name: cmoffset
channels: [conda-forge, bioconda]
dependencies:
  - python=3.11
  - numpy==2.4.6
  - scipy==1.17.1
  - xarray==2026.9.0
  - pandas==3.1.1
  - pyarrow==26.0.1
  - matplotlib==3.11.2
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
  - snakemake==9.27.1
  - pytest==9.2.0
  - pytest-xdist==3.8.0
  - execnet==2.1.2
  - ruff==0.14.0
  - numpydoc==1.11.0
  - setuptools==84.2.1
  - pip
  - pip:
      - ppigrf==2.1.0
      - snakemake-executor-plugin-slurm==2.8.0
      - earthaccess  # optional: source=podaac (not pinned: not in requirements.txt)
