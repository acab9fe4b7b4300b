"""Offline: one line on the terminal for the whole run, naming the host, what it could not fetch
and the way out; Snakemake's reports of the failed jobs only in its log (cmoffset.sources.offline,
the Snakefile's onstart/onerror). The host is 127.0.0.1 on a port where nothing listens."""

from mirror_server import free_port
from workflow_util import snakemake

#: what Snakemake writes about a failed job: in its log, never on the terminal when offline
JOB_ERROR_WORDS = ("RuleException", "CalledProcessError", "Error in rule", "Traceback", "WorkflowError")


def _offline_run(tmp_path, *config):
    port = free_port()
    cfg = tmp_path / "offline.yaml"
    cfg.write_text(f"source: isdc\nfetch:\n  isdc_url: http://127.0.0.1:{port}/grace-fo\n  retries: 2\n"
                   "  backoff_s: 0.01\n")
    work = tmp_path / "work"
    work.mkdir()
    proc = snakemake(work, configfiles=(cfg,), config=config, check=False, timeout=600)
    terminal = proc.stdout + proc.stderr
    ours = [line for line in terminal.splitlines() if line.startswith("cmoffset")]
    logs = sorted((work / ".snakemake" / "log").glob("*.snakemake.log"))
    return proc, port, terminal, ours, logs


def test_offline_run_is_one_line_naming_the_host_the_documents_and_the_way_out(tmp_path):
    proc, port, terminal, ours, logs = _offline_run(tmp_path)
    assert proc.returncode != 0
    assert len(ours) == 1, ours
    line = ours[0]
    assert line.startswith(f"cmoffset: offline: cannot reach 127.0.0.1:{port} for ")
    assert "TN-01_SOE.txt" in line and "TN-01a_SCE.txt" in line and "Connection refused" in line
    assert "`make demo`" in line and "`source: local`" in line and str(logs[-1]) in line
    for word in JOB_ERROR_WORDS:
        assert word not in terminal, word
    # ... they are in Snakemake's log, with the one line
    text = logs[-1].read_text()
    assert "Error in rule fetch_s" in text and line in text


def test_offline_with_the_documents_at_hand_names_the_archives(real_dir, tmp_path):
    """The SOE and SCE given as files, the archives behind the unreachable host: the events are
    read, every fetch fails at once (only the first tries the host), one line."""
    proc, port, terminal, ours, logs = _offline_run(
        tmp_path, f"sce={real_dir / 'TN-01a_SCE_2018-05_2019-06.txt'}", f"soe={real_dir / 'TN-01_SOE.txt'}",
        "max_events=2")
    assert proc.returncode != 0
    assert len(ours) == 1, ours
    assert ours[0].startswith(f"cmoffset: offline: cannot reach 127.0.0.1:{port} for ")
    assert ours[0].split(" for ", 1)[1].startswith("the Level-1 archives of 2 events: ")
    for word in JOB_ERROR_WORDS:
        assert word not in terminal, word
