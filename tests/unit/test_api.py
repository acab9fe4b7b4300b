"""cmoffset.estimate_event: the one library call, against the workflow's chain and the simulated truth.

One simulated event (cmoffset.simulate, the compact default event: seven sub-manoeuvres) is
written as ACC1A and SCA1B files; the API's result must be the chain the workflow runs
(01_filter: windows and filter -> 02_spectra -> 03_estimate, called here by hand) to the last bit,
and the simulated CoM offset must lie within 3σ of it on every SRF axis (3σ: the two-sided
99.7 % bound of a Gaussian error with the reported σ: residual-correlation-aware noise and the
scale-factor budget, ``sigma_total_srf_um``).
"""

import json
import subprocess
import sys

import numpy as np
import pytest

import cmoffset
from cmoffset.errors import CmoffsetError, ConfigError, EstimationError, Level1FormatError

START_GPS = 581_500_000.0           # 2018-06-05, as the paper's first events


def write_simulated_event(folder, seed=1):
    """A simulated event as ACC1A and SCA1B files (GPS time) in ``folder``: (acc1a, sca1b, truth)."""
    from cmoffset.io import product_filename
    from cmoffset.simulate import simulate_event
    from cmoffset.simulate import level1 as l1
    from cmoffset.timeutil import utc_day

    acc, sca, truth = simulate_event({"start_gps": START_GPS}, np.random.default_rng(seed))
    day = utc_day(float(acc["time"].values[0]))
    acc_path = folder / product_filename("ACC1A", day, "C")
    sca_path = folder / product_filename("SCA1B", day, "C")
    l1.write_acc1a(acc_path, acc, time_ref="G")
    l1.write_sca1b(sca_path, sca)
    return acc_path, sca_path, truth


@pytest.fixture(scope="module")
def event(tmp_path_factory):
    folder = tmp_path_factory.mktemp("api_event")
    acc_path, sca_path, truth = write_simulated_event(folder)
    result = cmoffset.estimate_event([acc_path], [sca_path])
    return acc_path, sca_path, truth, result


def workflow_chain(acc_path, sca_path, cfg):
    """The workflow's steps for one event, by hand: what the API must reproduce."""
    from cmoffset.event import solve_event
    from cmoffset.estimator.prepare import noise_psd_outside_windows, prepare_event
    from cmoffset.estimator.windows import detect_windows
    from cmoffset.io import read_acc1a_files, read_sca1b_files

    acc = read_acc1a_files([acc_path])                           # 01_filter (EventContext.read_acc)
    t = acc["time"].values
    windows = detect_windows(acc, [(t[0], t[-1])], cfg)         # 01_filter (pipeline.event_windows)
    prepared = prepare_event(acc, windows, cfg)                  # 01_filter (no THR1B)
    f_hz, psd, _, _ = noise_psd_outside_windows(prepared, windows, cfg)      # 02_spectra
    sca = read_sca1b_files([sca_path], t[0], t[-1])              # 03_estimate
    return solve_event(prepared, windows, cfg, sca_ds=sca, noise_psd=(f_hz, psd))


@pytest.mark.integration      # the simulated event: the public call end to end
def test_api_is_the_workflow_chain(event):
    acc_path, sca_path, _, result = event
    by_hand = workflow_chain(acc_path, sca_path, cmoffset.library_config())
    for method in ("acc", "sca1b"):
        for key in ("d_srf_um", "sigma_srf_um", "sigma_total_srf_um", "crb_srf_um"):
            np.testing.assert_array_equal(result[method][key], by_hand[method][key], err_msg=f"{method}.{key}")
        assert result[method]["status"] == by_hand[method]["status"]
    assert [w["start"] for w in result["acc"]["windows_used"]] == [w["start"] for w in by_hand["acc"]["windows_used"]]


@pytest.mark.integration      # the simulated event: the public call end to end
def test_api_recovers_the_simulated_offset(event):
    _, _, truth, result = event
    assert result["status"] == "ok" and result["acc"]["status"] == "ok"
    assert result["sca1b"]["status"] == "ok"
    assert len(result["acc"]["windows_used"]) == len(truth["windows"]) == 7
    d_true_um = 1e6 * np.asarray(truth["d_srf_m"])
    for method in ("acc", "sca1b"):
        err = np.asarray(result[method]["d_srf_um"]) - d_true_um
        # the reported σ (as the aggregate takes it): noise and the ACC scale-factor budget, for the
        # simulated accelerometer has scale-factor errors drawn (angular up to 1 %)
        sigma = np.asarray(result[method].get("sigma_total_srf_um") or result[method]["sigma_srf_um"])
        assert np.all(np.abs(err) < 3 * sigma), (method, err, sigma)


@pytest.mark.integration      # the simulated event: the public call end to end
def test_api_result_is_the_estimate_json_mapping(event):
    acc_path, sca_path, _, result = event
    text = json.dumps(result, allow_nan=False)          # JSON as it is: what write_estimate_json writes
    assert json.loads(text)["acc"]["d_srf_um"] == result["acc"]["d_srf_um"]
    assert result["event_id"] == "C_2018-06-05" and result["satellite"] == "C"
    assert result["simulated"] is True                  # the simulator's header mark
    lv1 = result["provenance"]["level1"]
    assert [i["name"] for i in lv1["ACC1A"]] == [acc_path.name] and [i["name"] for i in lv1["SCA1B"]] == [sca_path.name]
    assert len(result["provenance"]["config_digest"]) == 64
    assert result["epoch_iso"].startswith("2018-06-0")


@pytest.mark.integration      # the simulated event: the public call end to end
def test_no_sca1b_no_sca1b_solution_and_iso_span(event):
    acc_path, _, truth, result = event
    from cmoffset.timeutil import gps_to_iso

    # the span around the seven windows, given as ISO strings (GPS scale): the same ACC solution
    t0, t1 = truth["start"] - 1800.0, truth["stop"] + 1800.0
    r = cmoffset.estimate_event(str(acc_path), start=gps_to_iso(t0), stop=gps_to_iso(t1))
    assert r["sca1b"] is None
    assert r["acc"]["status"] == "ok" and len(r["acc"]["windows_used"]) == 7
    # less data outside the windows (the noise estimate) and nearer filter edges: the same d within its σ
    diff = np.asarray(r["acc"]["d_srf_um"]) - np.asarray(result["acc"]["d_srf_um"])
    assert np.all(np.abs(diff) < np.asarray(result["acc"]["sigma_srf_um"])), diff


@pytest.mark.integration      # the simulated event: the public call end to end
def test_errors_name_what_is_wrong(event, tmp_path):
    acc_path, _, truth, _ = event
    with pytest.raises(CmoffsetError, match="no ACC1A file given"):
        cmoffset.estimate_event([])
    bad = tmp_path / "ACC1A_2018-06-05_C_04.txt"
    bad.write_text("not a Level-1 file\n")
    with pytest.raises(Level1FormatError, match="ACC1A_2018-06-05_C_04.txt:1"):
        cmoffset.estimate_event([bad])
    with pytest.raises(FileNotFoundError):
        cmoffset.estimate_event([tmp_path / "missing.txt"])
    with pytest.raises(CmoffsetError, match="not an ISO 8601 time"):
        cmoffset.estimate_event([acc_path], start="yesterday")
    with pytest.raises(CmoffsetError, match="not after start"):
        cmoffset.estimate_event([acc_path], start=START_GPS + 10.0, stop=START_GPS)
    # the first 40 min of the data, before the first sub-manoeuvre: no window
    first = min(w["start"] for w in truth["windows"])
    with pytest.raises(EstimationError, match="no sub-manoeuvre window .* between 2018-06-0"):
        cmoffset.estimate_event([acc_path], start=first - 3000.0, stop=first - 600.0)
    with pytest.raises(CmoffsetError, match="no ACC1A data"):
        cmoffset.estimate_event([acc_path], start=START_GPS - 86400.0, stop=START_GPS - 80000.0)


def test_library_config_defaults_dict_and_file(tmp_path):
    from cmoffset.config import schema_defaults
    from cmoffset.frames import DEFAULT_AF_TO_SRF

    cfg = cmoffset.library_config()
    assert cfg["filters"] == schema_defaults("filters") and cfg["af_to_srf"] == DEFAULT_AF_TO_SRF
    assert "satellites" not in cfg and "trims_files" not in cfg      # the workflow's keys: not invented
    over = cmoffset.library_config({"filters": {"bridge_max_s": 2.0}, "estimate": {"sigma": "paper"}})
    assert over["filters"]["bridge_max_s"] == 2.0 and over["filters"]["cascade"] == cfg["filters"]["cascade"]
    assert over["estimate"]["sigma"] == "paper" and over["estimate"]["guard_s"] == cfg["estimate"]["guard_s"]
    path = tmp_path / "my.yaml"
    path.write_text("windows:\n  min_snr: 6.0\n")
    assert cmoffset.library_config(path)["windows"]["min_snr"] == 6.0
    with pytest.raises(ConfigError, match="filters.bridge_max_s"):
        cmoffset.library_config({"filters": {"bridge_max_s": -1.0}})
    with pytest.raises(ConfigError, match="Additional properties|fliters"):
        cmoffset.library_config({"fliters": {}})
    path.write_text("windows: [1,\n")
    with pytest.raises(ConfigError, match=r"my.yaml:\d+: not valid YAML"):
        cmoffset.library_config(path)
    with pytest.raises(ConfigError, match="expected None, a dict or the path"):
        cmoffset.library_config(3)


def test_import_cmoffset_is_cheap_and_the_export_lazy():
    code = ("import sys, cmoffset; heavy = sorted({'numpy', 'xarray', 'scipy', 'pandas'} & set(sys.modules)); "
            "f = cmoffset.estimate_event; import cmoffset.event.files; "
            "print(heavy, f is cmoffset.event.files.estimate_event, 'estimate_event' in dir(cmoffset))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[] True True"
    with pytest.raises(AttributeError, match="no attribute 'estimate_events'"):
        cmoffset.estimate_events
