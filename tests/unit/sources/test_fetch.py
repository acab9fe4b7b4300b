"""cmoffset.sources: sources, cache, downloads, extraction — offline, on 127.0.0.1 only."""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import socket
import sys

import pytest
import requests
from mirror_server import MirrorServer, archive_relpath, build_mirror, free_port, member_name, member_text

from cmoffset import sources
from cmoffset.sources import extract
from cmoffset.errors import ConfigError, FetchError, MissingDataError, OfflineError
from cmoffset.timeutil import utc_to_gps

D1, D2, D3 = dt.date(2018, 6, 5), dt.date(2018, 6, 6), dt.date(2018, 6, 7)
RETRIES = 3


def rel(level, day):
    return archive_relpath(level, day)


@pytest.fixture
def mirror(tmp_path):
    root = tmp_path / "www"
    build_mirror(root, [D1, D2, D3])
    with MirrorServer(root) as srv:
        yield srv


def net_cfg(tmp_path, base_url, **fetch_kw):
    f = {"isdc_url": base_url, "retries": RETRIES, "backoff_s": 0.001, "timeout_s": 2.0,
         "workers": 2, "progress": False}
    f.update(fetch_kw)
    return {"source": "isdc", "data_root": str(tmp_path / "data"), "soe": "auto",
            "events": {"pad_s": 0.0}, "fetch": f}


def parts_in(path):
    return sorted(p.name for p in path.rglob("*.part")) if path.exists() else []


# ---- paths --------------------------------------------------------------------------------


def test_url_and_cache_path_follow_the_isdc_tree(tmp_path):
    cfg = {"data_root": str(tmp_path), "fetch": {"isdc_url": "https://isdc-data.gfz.de/grace-fo/"}}
    assert sources.url_for(cfg, "1B", D2) == (
        "https://isdc-data.gfz.de/grace-fo/Level-1B/JPL/INSTRUMENT/RL04/2018/"
        "gracefo_1B_2018-06-06_RL04.ascii.noLRI.tgz")
    # the cache is keyed by the source and its URL: raw/<source>-<12 hex of sha256(url)>/<tree>
    tag = "isdc-" + hashlib.sha256(b"https://isdc-data.gfz.de/grace-fo").hexdigest()[:12]
    assert sources.source_identity(cfg)["tag"] == tag
    assert sources.cache_path_for(cfg, "1A", "2018-06-06") == (
        tmp_path / "raw" / tag / "Level-1A/JPL/INSTRUMENT/RL04/2018/gracefo_1A_2018-06-06_RL04.ascii.noLRI.tgz")
    assert sources.member_names("1B", D2, "D") == (["SCA1B_2018-06-06_D_04.txt"], [
        f"{p}_2018-06-06_D_04.txt" for p in ("MAG1B", "CLK1B", "TIM1B", "THR1B")])
    with pytest.raises(ConfigError, match="source"):
        sources.source_of({"source": "ftp"})


# ---- downloads over HTTP ------------------------------------------------------------------


def test_event_inputs_are_downloaded_cached_and_extracted(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url)
    out = sources.extract_event_inputs(cfg, "C", [D1, D2])
    assert out["missing_days"] == []
    base = tmp_path / "data" / "level1" / sources.source_identity(cfg)["tag"] / "C"
    assert base == sources.level1_dir(cfg, "C")
    assert out["ACC1A"] == [base / "2018-06-05" / member_name("ACC1A", D1, "C"),
                            base / "2018-06-06" / member_name("ACC1A", D2, "C")]
    assert [p.name for p in out["SCA1B"]] == [member_name("SCA1B", d, "C") for d in (D1, D2)]
    assert [p.name for p in out["MAG1B"]] == [member_name("MAG1B", d, "C") for d in (D1, D2)]
    assert out["ACC1A"][1].read_bytes() == member_text("ACC1A", D2, "C")
    # only the needed members: satellite D's files stay in the archive
    assert sorted(p.name for p in (base / "2018-06-06").iterdir() if not p.name.endswith(".id.json")) == sorted(
        member_name(p, D2, "C") for p in ("ACC1A", "SCA1B", "MAG1B"))
    # each extracted member has its recorded identity beside it, and it holds
    for p in out["ACC1A"] + out["SCA1B"]:
        ident = sources.recorded_identity(p)
        assert ident["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest() and ident["size"] == p.stat().st_size
    for level in ("1A", "1B"):
        for day in (D1, D2):
            assert sources.cache_path_for(cfg, level, day).is_file()
            assert mirror.count(rel(level, day)) == 1
    assert mirror.total() == 4
    assert parts_in(tmp_path / "data") == []


def test_cached_archives_and_extracted_files_cost_zero_requests(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url)
    sources.extract_event_inputs(cfg, "C", [D1, D2])
    n = mirror.total()
    assert n == 4
    again = sources.extract_event_inputs(cfg, "C", [D1, D2])            # extracted files exist
    other = sources.extract_event_inputs(cfg, "D", [D1, D2])            # archives are cached
    assert mirror.total() == n
    assert again["missing_days"] == other["missing_days"] == []
    assert [p.name for p in other["ACC1A"]] == [member_name("ACC1A", d, "D") for d in (D1, D2)]


def test_404_day_is_reported_missing_and_the_others_go_on(tmp_path, mirror):
    mirror.set_fault(rel("1A", D2), "404")
    cfg = net_cfg(tmp_path, mirror.base_url)
    out = sources.extract_event_inputs(cfg, "C", [D1, D2, D3])
    assert out["missing_days"] == [D2]
    assert [p.parent.name for p in out["ACC1A"]] == ["2018-06-05", "2018-06-07"]
    assert [p.parent.name for p in out["SCA1B"]] == ["2018-06-05", "2018-06-06", "2018-06-07"]
    assert mirror.count(rel("1A", D2)) == 1          # a 404 is final, not retried
    assert not sources.cache_path_for(cfg, "1A", D2).exists()
    assert parts_in(tmp_path / "data") == []


@pytest.mark.parametrize("n_fail", [1, 2])
def test_500_then_ok_is_retried_into_the_cache(tmp_path, mirror, n_fail):
    r = rel("1A", D1)
    mirror.set_fault(r, "500", times=n_fail)
    cfg = net_cfg(tmp_path, mirror.base_url)
    path = sources.ensure_archive(cfg, "1A", D1)
    assert path == sources.cache_path_for(cfg, "1A", D1)
    assert sources.verify_archive(path) == [member_name("ACC1A", D1, s) for s in ("C", "D")]
    assert mirror.count(r) == n_fail + 1


def test_500_every_time_gives_up_with_a_fetch_error(tmp_path, mirror):
    r = rel("1B", D1)
    mirror.set_fault(r, "500")
    cfg = net_cfg(tmp_path, mirror.base_url)
    with pytest.raises(FetchError, match="HTTP 500") as info:
        sources.ensure_archive(cfg, "1B", D1)
    assert not isinstance(info.value, OfflineError)
    assert sources.url_for(cfg, "1B", D1) in str(info.value)
    assert mirror.count(r) == RETRIES


@pytest.mark.parametrize("kind", ["truncate", "corrupt"])
def test_bad_transfer_once_is_retried(tmp_path, mirror, kind):
    r = rel("1A", D3)
    mirror.set_fault(r, kind, times=1)
    cfg = net_cfg(tmp_path, mirror.base_url)
    path = sources.ensure_archive(cfg, "1A", D3)
    assert path.read_bytes() == (tmp_path / "www" / r).read_bytes()
    assert mirror.count(r) == 2


@pytest.mark.parametrize("kind", ["truncate", "corrupt"])
def test_bad_transfer_always_leaves_nothing_in_the_cache(tmp_path, mirror, kind):
    r = rel("1A", D3)
    mirror.set_fault(r, kind)
    cfg = net_cfg(tmp_path, mirror.base_url)
    with pytest.raises(FetchError) as info:
        sources.extract_event_inputs(cfg, "C", [D3])
    assert not isinstance(info.value, (OfflineError, MissingDataError))
    msg = str(info.value)
    assert sources.url_for(cfg, "1A", D3) in msg
    size = (tmp_path / "www" / r).stat().st_size
    if kind == "truncate":   # the server announces the full length and sends half
        assert f"truncated transfer: {size // 2} of {size} bytes" in msg
    else:
        assert "corrupt content" in msg and "Not a gzipped file" in msg
    assert mirror.count(r) == RETRIES
    cache_dir = sources.cache_path_for(cfg, "1A", D3).parent
    assert not sources.cache_path_for(cfg, "1A", D3).exists()
    assert parts_in(tmp_path / "data") == []
    assert list(cache_dir.iterdir()) == []


def test_slow_answer_times_out_and_is_retried(tmp_path, mirror):
    r = rel("1B", D2)
    mirror.set_fault(r, "slow", times=1, delay_s=1.5)
    cfg = net_cfg(tmp_path, mirror.base_url, timeout_s=0.3)
    assert sources.ensure_archive(cfg, "1B", D2).is_file()
    assert mirror.count(r) == 2


def test_always_slow_is_a_fetch_error_not_offline(tmp_path, mirror):
    r = rel("1B", D2)
    mirror.set_fault(r, "slow", delay_s=1.5)
    cfg = net_cfg(tmp_path, mirror.base_url, timeout_s=0.2, retries=2)
    with pytest.raises(FetchError, match="no answer within 0.2 s") as info:
        sources.ensure_archive(cfg, "1B", D2)
    assert not isinstance(info.value, OfflineError)
    assert parts_in(tmp_path / "data") == []


def test_parallel_downloads_are_bounded_by_workers(tmp_path):
    days = [D1 + dt.timedelta(days=i) for i in range(4)]
    root = tmp_path / "www"
    build_mirror(root, days)
    with MirrorServer(root) as srv:
        for day in days:
            for level in ("1A", "1B"):
                srv.set_fault(rel(level, day), "slow", delay_s=0.15)
        cfg = net_cfg(tmp_path, srv.base_url, workers=2)
        out = sources.extract_event_inputs(cfg, "C", days)
        assert srv.total() == 8
        assert srv.max_in_flight == 2
    assert out["missing_days"] == []
    assert [p.parent.name for p in out["ACC1A"]] == [d.isoformat() for d in days]


def test_unreachable_host_is_one_clear_offline_error(tmp_path, capsys):
    port = free_port()
    cfg = net_cfg(tmp_path, f"http://127.0.0.1:{port}/grace-fo")
    with pytest.raises(OfflineError) as info:
        sources.extract_event_inputs(cfg, "C", [D1, D2, D3])
    msg = str(info.value)
    assert f"127.0.0.1:{port}" in msg and "/grace-fo/Level-1" in msg
    assert "make demo" in msg and "source: local" in msg
    assert parts_in(tmp_path / "data") == []
    # the command line (cmoffset.steps.cli fetch-event) prints one line, no traceback
    t0 = utc_to_gps("2018-06-05T10:00:00")
    code = cli_fetch_event(tmp_path, cfg, t0, t0 + 3600, tmp_path / "x.json")
    err = capsys.readouterr().err
    assert code == 1
    assert "make demo" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.json").exists()


def test_dns_failure_is_an_offline_error_naming_the_host(tmp_path, monkeypatch):
    def no_dns(*a, **k):
        raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")
    monkeypatch.setattr(socket, "getaddrinfo", no_dns)   # nothing leaves the machine
    cfg = net_cfg(tmp_path, "https://isdc-data.gfz.de/grace-fo")
    with pytest.raises(OfflineError, match="cannot reach isdc-data.gfz.de") as info:
        sources.ensure_archive(cfg, "1A", D1)
    assert "Name or service not known" in str(info.value) and "make demo" in str(info.value)


def test_bad_url_is_a_config_error(tmp_path):
    cfg = net_cfg(tmp_path, "htp:/nowhere")
    with pytest.raises(ConfigError, match="not a usable URL"):
        sources.ensure_archive(cfg, "1A", D1)
    assert parts_in(tmp_path / "data") == []


def test_corrupt_cached_archive_is_fetched_again_at_extraction(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url)
    dest = sources.cache_path_for(cfg, "1A", D1)
    dest.parent.mkdir(parents=True)
    dest.write_bytes(b"\x1f\x8b garbage")        # a gzip magic, then nothing that decodes
    out = sources.extract_event_inputs(cfg, "C", [D1])
    assert out["missing_days"] == []
    assert out["ACC1A"][0].read_bytes() == member_text("ACC1A", D1, "C")
    assert mirror.count(rel("1A", D1)) == 1


def test_a_write_failure_while_extracting_keeps_the_cached_archive(tmp_path, mirror, monkeypatch):
    import errno

    cfg = net_cfg(tmp_path, mirror.base_url)
    sources.extract_event_inputs(cfg, "C", [D1])             # the archive is now in the cache
    archive = sources.cache_path_for(cfg, "1A", D1)
    cached = archive.read_bytes()
    for f in sources.level1_dir(cfg, "C").rglob("*"):
        if f.is_file():
            f.unlink()                                     # the extracts are gone: extract again

    def disk_full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(extract, "_write_atomic_from", disk_full)   # where the extraction looks it up
    with pytest.raises(FetchError, match="No space left on device") as info:
        sources.extract_event_inputs(cfg, "C", [D1])
    assert not isinstance(info.value, sources.CorruptFileError)
    # the good download was not blamed: still cached, byte for byte, and not fetched again
    assert archive.read_bytes() == cached and mirror.count(rel("1A", D1)) == 1


def test_podaac_without_earthaccess_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "earthaccess", None)  # import earthaccess -> ImportError
    cfg = net_cfg(tmp_path, "http://127.0.0.1:9/grace-fo")
    cfg["source"] = "podaac"
    with pytest.raises(FetchError, match=r"pip install earthaccess.*\.\[podaac\]"):
        sources.extract_event_inputs(cfg, "C", [D1])


# ---- verification -------------------------------------------------------------------------


def test_verify_archive_catches_a_flipped_byte_via_the_gzip_crc(tmp_path):
    root = tmp_path / "m"
    path = build_mirror(root, [D1])[("1A", D1)]
    data = bytearray(path.read_bytes())
    assert sources.verify_archive(path) == [member_name("ACC1A", D1, "C"), member_name("ACC1A", D1, "D")]
    data[-5] ^= 0xFF                       # inside the CRC-32/ISIZE trailer: only the CRC catches it
    path.write_bytes(bytes(data))
    with pytest.raises(sources.CorruptFileError, match=str(path)):
        sources.verify_archive(path)
    path.write_bytes(b"not gzip at all")
    with pytest.raises(sources.CorruptFileError, match="not a readable .tgz"):
        sources.verify_archive(path)


def test_verify_cached_replaces_a_corrupt_cached_archive(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url, verify_cached=True)
    dest = sources.cache_path_for(cfg, "1A", D1)
    dest.parent.mkdir(parents=True)
    dest.write_bytes(b"garbage")
    sources.ensure_archive(cfg, "1A", D1)
    assert dest.read_bytes() == (tmp_path / "www" / rel("1A", D1)).read_bytes()
    assert mirror.count(rel("1A", D1)) == 1


# ---- local and synthetic trees, no HTTP -----------------------------------------------------


@pytest.fixture
def no_http(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("HTTP used by a tree source")
    monkeypatch.setattr(requests.Session, "request", refuse)


def test_local_source_reads_archives_in_place(tmp_path, no_http):
    mirror_root = tmp_path / "mirror"
    build_mirror(mirror_root, [D1, D2], skip={("1B", D2): ("SCA1B",)}, with_mag=False)
    cfg = {"source": "local", "local_root": str(mirror_root), "data_root": str(tmp_path / "data"),
           "soe": "auto", "fetch": {"progress": False}}
    assert sources.ensure_archive(cfg, "1A", D1) == mirror_root / rel("1A", D1)
    out, missing = sources.extract_event_inputs_detailed(cfg, "D", [D1, D2, D3])
    assert out["missing_days"] == [D2, D3]          # D2: SCA1B member absent, D3: no archives
    assert [p.parent.name for p in out["ACC1A"]] == ["2018-06-05", "2018-06-06"]
    assert [p.parent.name for p in out["SCA1B"]] == ["2018-06-05"]
    assert out["MAG1B"] == [] and missing["MAG1B"] == [D1, D2, D3]   # optional: not a missing day
    assert missing["ACC1A"] == [D3] and missing["SCA1B"] == [D2, D3]
    assert not (tmp_path / "data" / "raw").exists()  # nothing copied
    assert sources.fetch_soe(cfg) == mirror_root / "TN-01_SOE.txt"


def test_synthetic_source_is_the_local_path_under_data_root(tmp_path, no_http):
    syn = tmp_path / "data" / "synthetic"
    build_mirror(syn, [D2])
    cfg = {"source": "synthetic", "data_root": str(tmp_path / "data"), "soe": "auto",
           "events": {"pad_s": 1800.0}, "fetch": {"progress": False}}
    t0 = utc_to_gps("2018-06-06T00:10:00")
    assert cli_fetch_event(tmp_path, cfg, t0, t0 + 7200, tmp_path / "ev.json") == 0
    doc = json.loads((tmp_path / "ev.json").read_text())
    assert doc["days"] == ["2018-06-05", "2018-06-06"]   # 30 min of padding reach the day before
    # a day only the padding reaches is a margin: missing, reported, and the event goes on
    assert doc["missing_pad_days"] == ["2018-06-05"] and doc["missing_days"] == [] and doc["status"] == "ok"
    assert doc["files"]["ACC1A"] == [str((sources.level1_dir(cfg, "C") / "2018-06-06/ACC1A_2018-06-06_C_04.txt")
                                         .resolve())]
    assert sources.level1_dir(cfg, "C").parent.name.startswith("synthetic-")
    # a day the event's own span touches is not: no data. An event searched over its day
    # (times_from: day, 00:00 .. 24:00 UTC) does not touch the next day
    day0 = utc_to_gps("2018-06-06T00:00:00")
    assert cli_fetch_event(tmp_path, cfg, day0 - 3600.0, day0 + 3600.0, tmp_path / "ev2.json") == 0
    doc2 = json.loads((tmp_path / "ev2.json").read_text())
    assert doc2["missing_days"] == ["2018-06-05"] and doc2["status"] == "no_data"
    assert cli_fetch_event(tmp_path, cfg, day0, day0 + 86400.0, tmp_path / "ev3.json") == 0
    doc3 = json.loads((tmp_path / "ev3.json").read_text())
    assert doc3["status"] == "ok" and doc3["missing_pad_days"] == ["2018-06-05", "2018-06-07"]
    assert sources.fetch_soe(cfg) == syn / "TN-01_SOE.txt"
    (syn / "TN-01_SOE.txt").unlink()
    with pytest.raises(MissingDataError, match="make demo"):
        sources.fetch_soe(cfg)


def cli_fetch_event(tmp_path, cfg, start_gps, stop_gps, out, satellite="C") -> int:
    """``python -m cmoffset.steps.cli fetch-event`` (the one command line) on a one-event index."""
    from cmoffset.steps import cli

    index = tmp_path / "index.csv"
    index.write_text("event_id,satellite,start_gps,stop_gps,brackets\n"
                     f"{satellite}_ev,{satellite},{start_gps},{stop_gps},\"[[{start_gps}, {stop_gps}]]\"\n")
    return cli.main(["fetch-event", "--index", str(index), "--event", f"{satellite}_ev", "--out", str(out),
                     "--config-json", json.dumps(cfg)])


def test_cli_event_writes_the_json(tmp_path, no_http):
    mirror_root = tmp_path / "mirror"
    build_mirror(mirror_root, [D1])
    cfg = {"source": "local", "local_root": str(mirror_root), "data_root": str(tmp_path / "data"),
           "events": {"pad_s": 0.0}, "fetch": {"progress": False}}
    t0 = utc_to_gps("2018-06-05T03:00:00")
    out = tmp_path / "res" / "inputs.json"
    assert cli_fetch_event(tmp_path, cfg, t0, t0 + 600, out) == 0
    doc = json.loads(out.read_text())
    assert doc["source"]["source"] == "local" and doc["days"] == ["2018-06-05"] and doc["status"] == "ok"
    assert [p.split("/")[-1] for p in doc["files"]["SCA1B"]] == ["SCA1B_2018-06-05_C_04.txt"]
    assert [i["sha256"] for i in doc["identities"]["ACC1A"]] == [
        hashlib.sha256(open(p, "rb").read()).hexdigest() for p in doc["files"]["ACC1A"]]


# ---- the SOE file -------------------------------------------------------------------------


def test_soe_auto_from_isdc_is_cached(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url)
    path = sources.fetch_soe(cfg)
    assert path == sources.soe_cache_path(cfg, mirror.base_url + "/DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt")
    assert path.read_text() == (tmp_path / "www/TN-01_SOE.txt").read_text()
    assert sources.fetch_soe(cfg) == path
    assert mirror.count("DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt") == 1
    sources.fetch_soe(cfg, refresh=True)
    assert mirror.count("DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt") == 2


def test_soe_podaac_falls_back_on_isdc(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url, soe_podaac_url=mirror.base_url + "/podaac/TN-01_SOE.txt")
    cfg["source"] = "podaac"
    path = sources.fetch_soe(cfg)
    assert path == sources.soe_cache_path(cfg, mirror.base_url + "/DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt")
    assert mirror.count("podaac/TN-01_SOE.txt") == 1


def test_soe_as_url_or_path(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url)
    cfg["soe"] = mirror.base_url + "/TN-01_SOE.txt"
    assert sources.fetch_soe(cfg).read_text() == (tmp_path / "www/TN-01_SOE.txt").read_text()
    mirror.set_fault("DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt", "corrupt")   # an HTML page
    cfg["soe"] = "auto"
    with pytest.raises(FetchError, match="corrupt"):
        sources.fetch_soe(cfg)
    cfg["soe"] = str(tmp_path / "www/TN-01_SOE.txt")
    assert sources.fetch_soe(cfg) == tmp_path / "www/TN-01_SOE.txt"
    cfg["soe"] = str(tmp_path / "nope.txt")
    with pytest.raises(ConfigError, match="nope.txt"):
        sources.fetch_soe(cfg)


def test_sce_is_fetched_beside_the_soe(tmp_path, mirror):
    """TN-01a_SCE.txt: the ISDC documents directory (auto), PO.DAAC's docs copy first for podaac, a
    URL, a path; cached; an HTML error page refused; the local tree's own copy."""
    cfg = net_cfg(tmp_path, mirror.base_url)
    path = sources.fetch_sce(cfg)
    assert path == sources.soe_cache_path(cfg, mirror.base_url + "/DOCUMENTS/TECHNICAL_NOTES/TN-01a_SCE.txt")
    assert path.name == "TN-01a_SCE.txt" and path.read_text() == (tmp_path / "www/TN-01a_SCE.txt").read_text()
    assert sources.fetch_sce(cfg) == path and mirror.count("DOCUMENTS/TECHNICAL_NOTES/TN-01a_SCE.txt") == 1
    pod = net_cfg(tmp_path / "p", mirror.base_url, sce_podaac_url=mirror.base_url + "/podaac/TN-01a_SCE.txt")
    pod["source"] = "podaac"
    assert sources.document_urls(pod, "sce") == [mirror.base_url + "/podaac/TN-01a_SCE.txt",
                                               mirror.base_url + "/DOCUMENTS/TECHNICAL_NOTES/TN-01a_SCE.txt"]
    assert sources.fetch_sce(pod).read_text() == path.read_text()      # the podaac copy 404s: ISDC's
    assert mirror.count("podaac/TN-01a_SCE.txt") == 1
    cfg["sce"] = mirror.base_url + "/TN-01a_SCE.txt"
    assert sources.fetch_sce(cfg).read_text() == path.read_text()
    mirror.set_fault("TN-01a_SCE.txt", "corrupt")
    with pytest.raises(FetchError, match="corrupt"):
        sources.fetch_sce(cfg, refresh=True)
    cfg["sce"] = str(tmp_path / "www/TN-01a_SCE.txt")
    assert sources.fetch_sce(cfg) == tmp_path / "www/TN-01a_SCE.txt"
    cfg["sce"] = str(tmp_path / "nope.txt")
    with pytest.raises(ConfigError, match="sce: .*nope.txt"):
        sources.fetch_sce(cfg)
    local = {"source": "local", "local_root": str(tmp_path / "www"), "data_root": str(tmp_path / "d"),
             "sce": "auto", "fetch": {"progress": False}}
    assert sources.fetch_sce(local) == tmp_path / "www" / "TN-01a_SCE.txt"
    with pytest.raises(ValueError, match="document 'vcm'"):
        sources.fetch_document(local, "vcm")


# ---- caches keyed by source, identities checked before use (provenance) ----------------------


def _flip_one_byte(path, offset=10):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x01
    path.write_bytes(bytes(data))


def local_cfg(tmp_path, root):
    return {"source": "local", "local_root": str(root), "data_root": str(tmp_path / "data"),
            "soe": "auto", "events": {"pad_s": 0.0}, "fetch": {"progress": False}}


def test_corrupted_extracted_member_is_extracted_again(tmp_path, no_http):
    build_mirror(tmp_path / "mirror", [D2])
    cfg = local_cfg(tmp_path, tmp_path / "mirror")
    acc = sources.extract_event_inputs(cfg, "C", [D2])["ACC1A"][0]
    good = acc.read_bytes()
    _flip_one_byte(acc)                       # one byte changed, size unchanged
    assert sources.check_identity(acc) is None
    again = sources.extract_event_inputs(cfg, "C", [D2])["ACC1A"][0]
    assert again == acc and acc.read_bytes() == good
    assert sources.check_identity(acc)["sha256"] == hashlib.sha256(good).hexdigest()


def test_corrupted_cached_archive_is_downloaded_again(tmp_path, mirror):
    cfg = net_cfg(tmp_path, mirror.base_url)
    sources.extract_event_inputs(cfg, "C", [D2])
    archive = sources.cache_path_for(cfg, "1A", D2)
    good = archive.read_bytes()
    assert mirror.count(rel("1A", D2)) == 1
    _flip_one_byte(archive, offset=len(good) // 2)
    assert sources.ensure_archive(cfg, "1A", D2) == archive     # recorded sha256 fails: fetched again
    assert mirror.count(rel("1A", D2)) == 2 and archive.read_bytes() == good
    assert sources.ensure_archive(cfg, "1A", D2) == archive     # and now it is used as it is
    assert mirror.count(rel("1A", D2)) == 2


def test_two_mirrors_never_share_extracted_files(tmp_path, no_http):
    """The same day from two local mirrors (different bytes): each run reads its own mirror's."""
    build_mirror(tmp_path / "a", [D2])
    build_mirror(tmp_path / "b", [D2])
    arch_b = tmp_path / "b" / rel("1A", D2)
    from mirror_server import write_tgz
    write_tgz(arch_b, {member_name("ACC1A", D2, "C"): b"other mirror\n" * 7,
                       member_name("ACC1A", D2, "D"): b"other mirror\n"})
    cfg_a, cfg_b = local_cfg(tmp_path, tmp_path / "a"), local_cfg(tmp_path, tmp_path / "b")
    assert sources.source_identity(cfg_a)["tag"] != sources.source_identity(cfg_b)["tag"]
    acc_a = sources.extract_event_inputs(cfg_a, "C", [D2])["ACC1A"][0]
    acc_b = sources.extract_event_inputs(cfg_b, "C", [D2])["ACC1A"][0]
    assert acc_a != acc_b
    assert acc_a.read_bytes() == member_text("ACC1A", D2, "C") and acc_b.read_bytes() == b"other mirror\n" * 7


def test_regenerated_tree_invalidates_its_extracts(tmp_path, no_http):
    """A tree rewritten in place (a new simulated mission, an edited mirror) is extracted anew."""
    root = tmp_path / "mirror"
    build_mirror(root, [D2])
    cfg = local_cfg(tmp_path, root)
    acc = sources.extract_event_inputs(cfg, "C", [D2])["ACC1A"][0]
    from mirror_server import write_tgz
    write_tgz(root / rel("1A", D2), {member_name("ACC1A", D2, "C"): b"regenerated\n"})
    assert sources.extract_event_inputs(cfg, "C", [D2])["ACC1A"][0].read_bytes() == b"regenerated\n"
    assert acc.read_bytes() == b"regenerated\n"


def test_refused_connection_is_not_retried(tmp_path):
    """Offline fails fast: nothing listens on the port, so one attempt, no backoff sleeps."""
    import time

    port = free_port()
    cfg = net_cfg(tmp_path, f"http://127.0.0.1:{port}/grace-fo", retries=5, backoff_s=2.0)
    t0 = time.perf_counter()
    with pytest.raises(OfflineError, match="not retried") as info:
        sources.ensure_archive(cfg, "1A", D1)
    # with retries the backoff alone would be 2 + 4 + 8 + 16 = 30 s; one attempt needs none
    assert time.perf_counter() - t0 < 2.0
    assert "refused" in str(info.value).lower() and "make demo" in str(info.value)


def test_offline_message_reaches_the_terminal_not_only_the_log(tmp_path, capsys):
    """The rule's command: the log file gets the details, the terminal one line naming the host."""
    from cmoffset.steps import cli
    from cmoffset.steps import provenance as prov

    port = free_port()
    index = tmp_path / "index.csv"
    t0 = utc_to_gps("2018-06-06T03:00:00")
    index.write_text("event_id,satellite,start,stop,start_gps,stop_gps,n_brackets,brackets\n"
                     f"C_2018-06-06,C,x,y,{t0},{t0 + 3600},1,\"[[{t0}, {t0 + 3600}]]\"\n")
    cfg = net_cfg(tmp_path, f"http://127.0.0.1:{port}/grace-fo", retries=5, backoff_s=2.0)
    log = tmp_path / "fetch.log"
    code = cli.main(["fetch-event", "--config-json", prov.canonical_json(prov.step_config(cfg, "fetch_event")),
                     "--ops-json", prov.canonical_json(prov.operational_config(cfg, "fetch_event")),
                     "--log", str(log), "--index", str(index), "--event", "C_2018-06-06",
                     "--out", str(tmp_path / "inputs.json")])
    err = capsys.readouterr().err
    assert code == 1
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and f"127.0.0.1:{port}" in lines[0] and "make demo" in lines[0]
    assert "OfflineError" in log.read_text()
    assert not (tmp_path / "inputs.json").exists()
