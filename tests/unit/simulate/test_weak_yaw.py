"""A yaw the log names and MAG1B shows but the ACC barely does (EventSpec.weak_yaw_dipole_scale), on the simulator.

A full yaw of the simulated event has a blind-scan SNR of several hundred (its ``score``); commanded
at a fraction f of the dipole its response, and so its SNR, is f times that. f = 0.005 puts it at
about half the blind scan's threshold ``windows.min_snr``: the blind scan misses it (it would need
noise of about half the threshold, several σ, steady over the window), while the one trial at its
log time gains √(L / 2T) = 2.7 in SNR and is well above its own threshold (module docstring of
cmoffset.estimator.known_epochs). MAG1B holds every window's burst, the weak one at f of the current.
"""

import numpy as np
import pandas as pd
import pytest
import yaml

from cmoffset.estimator.crosscheck import windows_missing
from cmoffset.estimator.windows import detect_windows, mag1b_bursts
from cmoffset.simulate import simulate_event
from cmoffset.simulate.mission import _mag1b_dataset
from cmoffset.timeutil import gps_to_utc, utc_to_gps
from testpaths import REPO_ROOT

CFG = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
F_WEAK = 0.005


def _logged(t_gps):
    """The SCE's start: the UTC minute."""
    return utc_to_gps(gps_to_utc(t_gps).replace(second=0, microsecond=0))


@pytest.fixture(scope="module")
def weak_event():
    spec = {"start_gps": 581_500_000.0 + 86400 * 40, "pad_s": 300.0, "keep_signals": True,
            "weak_yaw_dipole_scale": F_WEAK}
    acc, _, truth = simulate_event(spec, np.random.default_rng(1))
    mag = _mag1b_dataset(truth, np.random.default_rng(0))
    truth.pop("signals")
    return acc, mag, truth


@pytest.mark.integration      # a whole simulated event (about 10 s)
def test_a_weak_yaw_is_found_at_its_log_time_and_missing_without_it(weak_event):
    acc, mag, truth = weak_event
    tw = sorted(truth["windows"], key=lambda w: w["start"])
    weak = [w for w in tw if w.get("dipole_scale") == F_WEAK]
    full = [w for w in tw if w["kind"] == "yaw" and w not in weak]
    assert len(weak) == 1 and weak[0]["dipole_Am2"] == pytest.approx(27.5 * F_WEAK) and len(full) == 1
    br = pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}])
    period, min_snr = float(CFG["windows"]["period_s"]), float(CFG["windows"]["min_snr"])

    # MAG1B has a burst for every window, the weak one too, timed to a 2 Hz sample
    bursts = mag1b_bursts(mag, br.to_numpy(), period, float(CFG["windows"]["duration_s"]), min_snr,
                          float(CFG["windows"]["min_duration_s"]))
    assert len(bursts) == len(tw)
    assert np.max(np.abs(np.array([b[0] for b in bursts]) - [w["start"] for w in tw])) <= 0.5

    # the log names all seven, at the minute: the weak yaw is found there, by the log
    mans = [{"kind": w["kind"], "start_gps": _logged(w["start"]), "line": i} for i, w in enumerate(tw)]
    w = detect_windows(acc, br, CFG, manoeuvres=mans)
    assert len(w) == len(tw)
    k = int(np.argmin(np.abs(w["start"].to_numpy(float) - weak[0]["start"])))
    found, yaw_full = w.iloc[k], w.iloc[int(np.argmin(np.abs(w["start"].to_numpy(float) - full[0]["start"])))]
    assert (found["kind"], found["found_by"]) == ("yaw", "sce")
    # its edges: a half-cycle's SNR here is about 2, so a whole half period off is possible at either end
    assert abs(found["start"] - weak[0]["start"]) <= period / 2 + 0.1
    # the premise: the ACC barely shows it, f times a full yaw's SNR (± 3 for the noise of a unit-σ SNR)
    assert found["score"] < min_snr
    assert found["score"] == pytest.approx(F_WEAK * yaw_full["score"], abs=3.0)
    assert all(m["cause"] is None for m in w.attrs["manoeuvres"])

    # the log without its time ("??:??") and no MAG1B: the blind scan misses it, and it is named as missing
    mans[tw.index(weak[0])]["start_gps"] = None
    w = detect_windows(acc, br, CFG, manoeuvres=mans)
    assert len(w) == len(tw) - 1 and np.min(np.abs(w["start"].to_numpy(float) - weak[0]["start"])) > 30.0
    solution = {"windows_used": [{"start": s} for s in w["start"]], "windows_dropped": []}
    missing = windows_missing(w.attrs["manoeuvres"], solution)
    assert [(m["kind"], m["source"], m["cause"], m["time_gps"]) for m in missing] == [
        ("yaw", "sce", "not found in the ACC", None)]

    # MAG1B instead of the log: its burst times the weak yaw, found again and nothing missing
    w = detect_windows(acc, br, CFG, mag_ds=mag)
    assert len(w) == len(tw) and windows_missing(w.attrs["manoeuvres"],
                                                 {"windows_used": [{"start": s} for s in w["start"]]}) == []

    # the log's "??:??" entry and MAG1B together: the one burst between its timed neighbours is its
    # burst, so the log line is accounted for (found), not listed as missing
    w = detect_windows(acc, br, CFG, mag_ds=mag, manoeuvres=mans)
    assert len(w) == len(tw)
    weak_line = mans[tw.index(weak[0])]["line"]
    rec = [m for m in w.attrs["manoeuvres"] if m.get("sce_line") == weak_line]
    assert len(rec) == 1 and rec[0]["source"] == "mag1b" and rec[0]["cause"] is None
    assert windows_missing(w.attrs["manoeuvres"], {"windows_used": [{"start": s} for s in w["start"]]}) == []


def test_the_weak_yaw_option_is_checked():
    with pytest.raises(ValueError, match="weak_yaw_dipole_scale"):
        simulate_event({"start_gps": 581_500_000.0, "weak_yaw_dipole_scale": 0.0}, np.random.default_rng(0))
