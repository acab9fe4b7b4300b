"""Throughput of the ACC1A writer and reader on a simulated full day (864,000 rows, 10 Hz).

Prints: writer rows/s; read_acc1a MB/s and pandas.read_csv(engine="pyarrow") MB/s on the
same file, their ratio (target >= 1.0); the speed-up of a 1-hour windowed read over the
full read (target >= 10). Each timing is the best of several runs (the machine is shared).

    .venv/bin/python benchmarks/bench_io.py [--rows 864000] [--repeat 3]
"""

from __future__ import annotations

import argparse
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
    t0 = 581515200.0 + 0.0934  # 2018-06-06 00:00 (GPS) + receiver offset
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=864_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    ds = simulated_day(args.rows)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ACC1A_2018-06-06_C_04.txt"
        t_write = best(lambda: level1.write_acc1a(path, ds), args.repeat)
        size_mb = os.path.getsize(path) / 1e6
        with open(path) as f:
            skip = next(i for i, line in enumerate(f, 1) if line.strip() == io.END_OF_HEADER)

        def ours():
            return io.read_acc1a(path)

        def theirs():
            return pd.read_csv(path, engine="pyarrow", sep=" ", skiprows=skip, header=None)

        ours()
        theirs()  # warm the page cache for both
        t_ours, t_pd = [], []
        for _ in range(args.repeat):  # interleaved, so load changes hit both alike
            t_ours.append(best(ours, 1))
            t_pd.append(best(theirs, 1))
        t_ours, t_pd = min(t_ours), min(t_pd)
        t_mid = float(ds.time.values[args.rows // 2])
        t_win = best(lambda: io.read_acc1a(path, start=t_mid, stop=t_mid + 3600.0),
                     max(5, args.repeat))
        n_win = io.read_acc1a(path, start=t_mid, stop=t_mid + 3600.0).sizes["time"]
    print(f"file: {args.rows} rows, {size_mb:.1f} MB")
    print(f"write_acc1a:            {args.rows / t_write:12,.0f} rows/s  ({t_write:.2f} s)")
    print(f"read_acc1a:             {size_mb / t_ours:12.1f} MB/s    ({t_ours:.3f} s)")
    print(f"pandas.read_csv(pyarrow): {size_mb / t_pd:10.1f} MB/s    ({t_pd:.3f} s)")
    print(f"ratio read_acc1a/pandas: {t_pd / t_ours:11.2f}   (target >= 1.0)")
    print(f"1-hour window ({n_win} rows): {t_win * 1e3:.1f} ms, speed-up over full read "
          f"{t_ours / t_win:.1f}x (target >= 10)")


if __name__ == "__main__":
    main()
