"""The run's verdict on the terminal (cmoffset.steps.verdict, the Snakefile's onsuccess/onerror):
events found in the log, with data, solved, failed with the first reason of each, the missing
days, where the report is; a run that solved no event ends with a non-zero status saying why."""

import json
import shutil

import pandas as pd

from workflow_util import snakemake


def verdict_lines(text):
    return [line for line in text.splitlines() if line.startswith("cmoffset:")]


def test_a_run_without_data_for_the_logs_events_fails_with_the_verdict(real_dir, tmp_path):
    """`source: local` over a mirror that holds the real SOE and SCE but no Level-1 archive."""
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    shutil.copy(real_dir / "TN-01_SOE.txt", mirror / "TN-01_SOE.txt")
    shutil.copy(real_dir / "TN-01a_SCE_2018-05_2019-06.txt", mirror / "TN-01a_SCE.txt")
    work = tmp_path / "work"
    work.mkdir()
    proc = snakemake(work, configfiles=(), config=("source=local", f"local_root={mirror}", "max_events=2"),
                     check=False)
    assert proc.returncode == 1, proc.stderr[-3000:]
    lines = verdict_lines(proc.stderr)
    res = work / "results"
    ids = list(pd.read_csv(res / "events" / "index.csv")["event_id"])
    assert len(ids) == 2
    days = sorted({d for e in ids for d in json.loads((res / "events" / e / "inputs.json").read_text())["missing_days"]})
    assert days and all(e[2:12] in days for e in ids)
    assert lines[0] == ("cmoffset: 2 CoM calibration events in the log (2018-05-22 .. 2023-10-31): "
                        "0 with data, 0 solved, 2 failed")
    for e in ids:
        mine = json.loads((res / "events" / e / "inputs.json").read_text())["missing_days"]
        assert f"cmoffset:   failed {e}: no_data (missing days: {', '.join(mine)})" in lines
    assert f"cmoffset: missing days ({len(days)}): {', '.join(days)}" in lines
    assert f"cmoffset: report: {(res / 'report.html').resolve()}" in lines
    assert (res / "report.html").is_file()
    assert lines[-1] == (f"cmoffset: NO EVENT SOLVED: none of the 2 events has its data ({len(days)} days "
                         f"missing at the source (local {mirror})); exit status 1")
    # the verdict is in Snakemake's log too, and is the run's last word on the terminal
    assert any(line.startswith("cmoffset: Snakemake's log: ") for line in lines)
    assert proc.stderr.rstrip().splitlines()[-1] == lines[-1]


def test_a_run_that_solved_its_events_says_so(smoke_run):
    """The smoke run's verdict, as its Snakemake log holds it: 1 of 1 solved, exit status 0."""
    logs = sorted((smoke_run / ".snakemake" / "log").glob("*.snakemake.log"))
    text = "\n".join(p.read_text() for p in logs)
    lines = verdict_lines(text)
    assert ("cmoffset: 1 CoM calibration event in the log (2018-05-22 .. 2023-10-31): 1 with data, 1 solved, "
            "0 failed") in lines
    assert f"cmoffset: report: {(smoke_run / 'results' / 'report.html').resolve()}" in lines
    assert not any("NO EVENT SOLVED" in line or "failed C_" in line for line in lines)
