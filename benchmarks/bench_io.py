"""Throughput of the ACC1A reader on a simulated full day (864,000 rows, 10 Hz) in the flight layout.

The flight layout is that of the real files (``738849600  7739  R  C  00000000   0000...111111
-1.06e-05 ...``: runs of 2-3 blanks after the lead columns), written by the simulator's
writer. Prints, in one run:

* read_acc1a on the day against ``pandas.read_csv(sep=r"\\s+", header=None, engine="c")`` on the
  same file, and their ratio (target >= 1.5);
* a 1-hour windowed read (start/stop) against the full day (target >= 10);
* the same two for the old single-blank layout;
* the writer's rows/s.

Each timing is the best of several runs, interleaved (the machine is shared).

    .venv/bin/python benchmarks/bench_io.py [--rows 864000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import logging
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from cmoffset import io
from cmoffset.simulate import level1


def simulated_day(n, seed=0):
    rng = np.random.default_rng(seed)
    t0 = 738849600.0077389   # 2023-06-01 00:00 in receiver time, as the real file starts
    t = np.round((t0 + 0.1 * np.arange(n)) * 1e6) / 1e6
    lin = 1e-7 * rng.normal(size=(n, 3)) + np.array([2e-7, -1.3e-7, 3.4e-8])
    ang = 2e-7 * rng.normal(size=(n, 3))
    return xr.Dataset({"lin_acc": (("time", "axis"), lin), "ang_acc": (("time", "axis"), ang)},
                      coords={"time": t, "axis": io.AXES})


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def measure(path, ds, rows, repeat):
    with open(path) as f:
        skip = next(i for i, line in enumerate(f, 1) if line.strip() == io.END_OF_HEADER)

    def ours():
        return io.read_acc1a(path)

    def theirs():
        return pd.read_csv(path, sep=r"\s+", header=None, engine="c", skiprows=skip)

    ours()
    theirs()  # warm the page cache for both
    t_ours, t_pd = [], []
    for _ in range(repeat):  # interleaved, so load changes hit both alike
        t_ours.append(best(ours, 1))
        t_pd.append(best(theirs, 1))
    t_ours, t_pd = min(t_ours), min(t_pd)
    t_mid = float(ds.time.values[rows // 2])
    t_win = best(lambda: io.read_acc1a(path, start=t_mid, stop=t_mid + 3600.0), max(5, repeat))
    n_win = io.read_acc1a(path, start=t_mid, stop=t_mid + 3600.0).sizes["time"]
    return t_ours, t_pd, t_win, n_win


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=864_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    logging.getLogger("cmoffset.io").setLevel(logging.ERROR)   # the receiver-time warning per read
    ds = simulated_day(args.rows)
    with tempfile.TemporaryDirectory() as tmp:
        for layout in ("flight", "single"):
            path = Path(tmp) / f"ACC1A_2023-06-01_C_04.{layout}.txt"
            t_write = best(lambda: level1.write_acc1a(path, ds, layout=layout), 1)
            size_mb = os.path.getsize(path) / 1e6
            t_ours, t_pd, t_win, n_win = measure(path, ds, args.rows, args.repeat)
            print(f"[{layout} layout] file: {args.rows} rows, {size_mb:.1f} MB; write_acc1a "
                  f"{args.rows / t_write:,.0f} rows/s")
            print(f"  read_acc1a:                       {t_ours:7.3f} s  ({size_mb / t_ours:6.1f} MB/s)")
            print(f"  pandas.read_csv(sep=\\s+, c):      {t_pd:7.3f} s  ({size_mb / t_pd:6.1f} MB/s)")
            print(f"  ratio pandas / read_acc1a:        {t_pd / t_ours:7.2f}   (target >= 1.5)")
            print(f"  1-hour window ({n_win} rows):      {t_win * 1e3:7.1f} ms, speed-up over the day "
                  f"{t_ours / t_win:.1f}x (target >= 10)")
            path.unlink()


if __name__ == "__main__":
    main()
