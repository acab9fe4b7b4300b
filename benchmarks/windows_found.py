"""Windows found against the windows simulated: overlaps, kinds, what is missing and why, MAG1B timing.

For a simulated mission (the demo's or an overlay of `robustness.CONFIGS`) this simulates N events in
memory with the project's simulator and finds their windows as the workflow's 01_filter does
(:func:`cmoffset.estimator.windows.detect_windows`) with the records a run may have: none (the blind
ACC scan alone), the log's manoeuvre times (as the SCE writes them: the minute, UTC, on the GPS
scale) and the MAG1B torquer currents (2 Hz, optionally in the flight layout: each torquer's A
branch the positive currents, its B branch the negative ones). It prints per event and in all:

* simulated sub-manoeuvres, those with a window starting within 30 s, the windows, overlapping
  pairs of windows (none is allowed), the blind scan's detections that overlapped another and
  were made one window, the kinds that are the simulated ones;
* the named manoeuvres without a window, with their cause ("not found in the ACC", "data gap")
  and the one-trial SNR against its threshold, and the simulated ones neither in a window nor named
  as missing ("unaccounted": none is allowed where the log or MAG1B name every manoeuvre);
* window start - MAG1B burst start, window start - true start, and the blind ACC scan's start -
  the burst's for the windows a burst placed;
* the cross-check's problems and its notes where the physics explains a difference (a yaw whose
  response is roll: ``--yaw-roll-led`` simulates such yaws, EventSpec.yaw_roll_led).

    .venv/bin/python benchmarks/windows_found.py --config demo --n-events 12 --records log mag1b

Everything here is measured, nothing is asserted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from robustness import event_records, mission_config
from cmoffset.estimator.crosscheck import window_crosscheck
from cmoffset.estimator.windows import detect_windows
from cmoffset.simulate.event import simulate_event
from cmoffset.simulate.mission import plan_mission


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="demo")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--n-events", type=int, default=12)
    ap.add_argument("--records", nargs="*", default=[], choices=["log", "mag1b"])
    ap.add_argument("--yaw-roll-led", action="store_true",
                    help="the low-latitude yaws where the roll response leads (EventSpec.yaw_roll_led)")
    a = ap.parse_args(argv)
    cfg = mission_config(a.config, a.seed)
    specs, seeds, _, _ = plan_mission(cfg, a.n_events)
    pad = float(cfg["events"]["pad_s"])
    tot = dict(simulated=0, found=0, windows=0, overlaps=0, kinds_right=0, missing=0, unaccounted=0)
    d_mag, d_true, d_blind = [], [], []
    for spec, seed in list(zip(specs, seeds))[: a.n_events]:
        t0 = time.time()
        acc, _, truth = simulate_event(dict(spec, keep_signals=True, yaw_roll_led=a.yaw_roll_led),
                                       np.random.default_rng(seed))
        t = acc["time"].values
        acc = acc.isel(time=(t >= truth["start"] - pad) & (t <= truth["stop"] + pad))
        mag, mans = event_records(truth, a.records)
        tw = sorted(truth["windows"], key=lambda x: x["start"])
        br = pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}])
        w = detect_windows(acc, br, cfg, mag_ds=mag, manoeuvres=mans)
        st, sp = w["start"].to_numpy(float), w["stop"].to_numpy(float)
        found = [x for x in tw if np.any(np.abs(st - x["start"]) < 30.0)]
        kinds = sum(any(abs(r.start - x["start"]) < 30.0 and r.kind == x["kind"] for r in w.itertuples()) for x in tw)
        miss = [m for m in w.attrs.get("manoeuvres", []) if m.get("cause")]
        unacc = [x for x in tw if x not in found and not any(
            m.get("start_gps") is not None and abs(m["start_gps"] - x["start"]) < 90.0 for m in miss)]
        for k, v in (("simulated", len(tw)), ("found", len(found)), ("windows", len(w)),
                     ("overlaps", int(np.sum(st[1:] < sp[:-1]))), ("kinds_right", kinds), ("missing", len(miss)),
                     ("unaccounted", len(unacc))):
            tot[k] += v
        # detections of the blind scan that shared data with another (made one window)
        tot["blind_overlaps_merged"] = tot.get("blind_overlaps_merged", 0) + sum(
            max(0, sum(m[3] == "acc" for m in g["members"]) - 1) for g in w.attrs.get("merged", []))
        d_mag += [p["d_start_s"] for p in (w.attrs.get("mag1b") or {}).get("matched", [])]
        d_true += [float(st[np.argmin(np.abs(st - x["start"]))] - x["start"]) for x in found]
        for g in w.attrs.get("merged", []):
            burst = [m[0] for m in g["members"] if m[3] == "mag1b"]
            d_blind += [m[0] - burst[0] for m in g["members"] if m[3] == "acc" and burst]
        cc = window_crosscheck(w, mans, w.attrs.get("mag1b"), None, float(cfg["events"]["match_tolerance_s"]),
                               w.attrs.get("merged"))
        tot["crosscheck_problems"] = tot.get("crosscheck_problems", 0) + cc["n_problems"]
        tot["physics_notes"] = tot.get("physics_notes", 0) + sum(
            "expected" in n for r in cc["windows"] for n in r["notes"])
        print(f"{truth['event_id']}: {len(tw)} simulated, {len(found)} found, {len(w)} windows, kinds "
              f"{''.join(k[0] for k in w['kind'])} (response {''.join(k[0] for k in w['response_axis'])}, from "
              f"{','.join(w['kind_from'])}), found by {','.join(w['found_by'])} ({time.time() - t0:.0f} s)", flush=True)
        for m in miss:
            print(f"   missing: {m['source']} {m['kind']} at {m['start_gps']}: {m['cause']}"
                  + (f" (SNR {m['snr']:.1f} < {m['threshold']:.1f})" if m.get("snr") is not None else ""))
    print(f"{a.config}, records {a.records or 'none'}: {tot}")
    for name, d in (("window start - MAG1B burst start", d_mag), ("window start - true start", d_true),
                    ("blind ACC start - MAG1B burst start", d_blind)):
        if d:
            d = np.abs(np.asarray(d))
            print(f"  |{name}|: max {d.max():.3f} s, median {np.median(d):.3f} s, n {d.size}, "
                  f"> 0.32 s: {int(np.sum(d > 0.32))}")


if __name__ == "__main__":
    main()
