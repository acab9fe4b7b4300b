"""The per-event notebooks (01_filter, 02_spectra, 03_estimate) run by hand.

"Run all" from notebooks/ after a workflow run, with the notebooks' own defaults: they read the
run's results, write only under notebooks/scratch/, and leave results/ and data/ untouched
(bytes and mtimes). Their outputs are CF-decodable netCDF, 03_estimate solves from filtered.nc
without opening ACC1A, and what they compute by hand is what the workflow computed (the same
inputs and code: the same numbers, exactly).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from workflow_util import REPO, snapshot

EVENT = "C_2018-06-06"          # the event the notebooks' defaults name (the demo's first)
NOTEBOOKS = ("01_filter", "02_spectra", "03_estimate")


def run_notebook(nb_dir: Path, name: str, out: Path, **parameters):
    import papermill

    return papermill.execute_notebook(str(nb_dir / f"{name}.ipynb"), str(out), parameters=parameters,
                                      cwd=str(nb_dir), kernel_name="python3", progress_bar=False)


@pytest.fixture(scope="module")
def by_hand(smoke_run, tmp_path_factory):
    """A checkout beside the smoke run's results/ and data/ (symlinks: a write through them would
    land in the run's files), the notebooks run there one after the other with their defaults."""
    res = smoke_run / "results"
    if not (res / "events" / EVENT).is_dir():
        pytest.skip(f"the smoke run has no event {EVENT} (the notebooks' default)")
    home = tmp_path_factory.mktemp("checkout")
    (home / "results").symlink_to(res)
    (home / "data").symlink_to(smoke_run / "data")
    shutil.copy(REPO / "config.yaml", home / "config.yaml")
    nb_dir = home / "notebooks"
    nb_dir.mkdir()
    for name in NOTEBOOKS:
        shutil.copy(REPO / "notebooks" / f"{name}.ipynb", nb_dir)
    before = snapshot(res, smoke_run / "data")
    executed = {name: run_notebook(nb_dir, name, home / f"executed_{name}.ipynb") for name in NOTEBOOKS}
    after = snapshot(res, smoke_run / "data")
    return {"home": home, "nb_dir": nb_dir, "scratch": nb_dir / "scratch" / EVENT, "res": res,
            "executed": executed, "before": before, "after": after}


def stream_text(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "stream")


def test_run_by_hand_writes_only_to_scratch(by_hand):
    assert by_hand["after"] == by_hand["before"]            # results/ and data/: same bytes, same mtimes
    s = by_hand["scratch"]
    for name in ("filtered.nc", "spectra.nc", "estimate.json"):
        assert (s / name).stat().st_size > 0, name
    for fig in ("fig2", "fig3", "fig4", "fig5"):
        for ext in ("png", "pdf"):
            assert (s / "figures" / f"{fig}.{ext}").stat().st_size > 1000, f"{fig}.{ext}"
    assert sorted(p.name for p in by_hand["nb_dir"].iterdir()) == sorted(
        ["scratch"] + [f"{n}.ipynb" for n in NOTEBOOKS])


def test_by_hand_is_what_the_workflow_computed(by_hand):
    """01 takes the pulses from the event's THR1B (the simulated archives hold it, as the flight ones
    do) with the ACC detector agreeing; 01 prepares the same filtered.nc as the workflow; 03 (reading
    the workflow's filtered.nc and spectra.nc) gives the same solution."""
    text = stream_text(by_hand["executed"]["01_filter"])
    assert "pulses from thr1b:" in text
    assert "detector flags without one: 0; activations the detector missed: 0" in text
    mine = xr.load_dataset(by_hand["scratch"] / "filtered.nc")
    wf = xr.load_dataset(by_hand["res"] / "events" / EVENT / "filtered.nc")
    assert mine.attrs["pulse_source"] == wf.attrs["pulse_source"] == "thr1b"
    xr.testing.assert_identical(mine.drop_attrs(), wf.drop_attrs())
    est = json.loads((by_hand["scratch"] / "estimate.json").read_text())
    ref = json.loads((by_hand["res"] / "events" / EVENT / "estimate.json").read_text())
    assert est["status"] == ref["status"] == "ok"
    for m in ("acc", "sca1b"):
        assert est[m]["d_srf_um"] == ref[m]["d_srf_um"] and est[m]["sigma_srf_um"] == ref[m]["sigma_srf_um"]


@pytest.mark.parametrize("name", ["filtered.nc", "spectra.nc"])
def test_netcdf_outputs_follow_cf(by_hand, name):
    """Conventions, units and long_name on every variable and coordinate; time (GPS seconds past
    J2000, units "s": GPS is not a CF calendar time) decodes to the very values written."""
    import h5py

    path = by_hand["scratch"] / name
    ds = xr.open_dataset(path)                              # CF decoding on
    assert ds.attrs["Conventions"].startswith("CF-") and ds.attrs["status"] == "ok"
    for k, v in ds.variables.items():
        assert v.attrs.get("long_name"), k
        if v.dtype.kind in "fi":
            assert v.attrs.get("units"), k
    if "time" in ds.coords:
        assert ds["time"].dtype == np.float64 and "GPS" in ds["time"].attrs["comment"]
        with h5py.File(path, "r") as h5:
            raw = h5["time"][...]
        np.testing.assert_array_equal(ds["time"].values, raw)      # bit for bit
        wf = xr.open_dataset(by_hand["res"] / "events" / EVENT / name)
        np.testing.assert_array_equal(ds["time"].values, wf["time"].values)


def test_estimate_does_not_open_acc1a(by_hand, tmp_path):
    """03_estimate with the ACC1A files of inputs.json pointing nowhere: reading them would fail
    (missing file), yet the solution is the workflow's."""
    ev = by_hand["res"] / "events" / EVENT
    inputs = json.loads((ev / "inputs.json").read_text())
    inputs["files"]["ACC1A"] = [str(tmp_path / "absent" / Path(p).name) for p in inputs["files"]["ACC1A"]]
    (tmp_path / "inputs.json").write_text(json.dumps(inputs))
    out = tmp_path / "estimate.json"
    run_notebook(by_hand["nb_dir"], "03_estimate", tmp_path / "executed.ipynb", inputs_json=str(tmp_path / "inputs.json"),
                 estimate_json=str(out), figures_dir=str(tmp_path / "figures"))
    est, ref = json.loads(out.read_text()), json.loads((ev / "estimate.json").read_text())
    assert est["status"] == "ok" and est["acc"]["d_srf_um"] == ref["acc"]["d_srf_um"]
    assert not (tmp_path / "absent").exists()
