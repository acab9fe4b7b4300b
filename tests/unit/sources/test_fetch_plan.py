"""cmoffset.sources.plan: what a run would fetch, without fetching (a mirror on 127.0.0.1)."""

from __future__ import annotations

import datetime as dt

import pytest
from mirror_server import MirrorServer, archive_relpath, build_mirror, free_port

from cmoffset import sources
from cmoffset.sources import plan as splan

DAY = dt.date(2018, 6, 4)


def net_cfg(tmp_path, base_url):
    return {"source": "isdc", "data_root": str(tmp_path / "data"), "soe": "auto", "events": {"pad_s": 0.0},
            "fetch": {"isdc_url": base_url, "retries": 2, "backoff_s": 0.01, "timeout_s": 2.0, "workers": 2,
                      "progress": False}}


def test_the_estimate_is_what_the_real_archives_members_give(real_dir):
    """num_records (the full day's, in each member's real header) x bytes per row x the rows' gzip
    ratio: the constants of the plan, to their three printed digits."""
    for level in ("1A", "1B"):
        est = splan.archive_size_estimate(real_dir / f"gracefo_{level}_2023-06-01_RL04.ascii.noLRI.tgz")
        assert est["n_members"] > 25
        assert est["gzip_bytes"] == pytest.approx(splan.ARCHIVE_BYTES_ESTIMATE[level], rel=0.005), level
        # the real ACC1A day alone is about 180 MB of text (README of ../shared/real)
        assert est["text_bytes"] > (1.5e9 if level == "1A" else 0.6e9)


def test_states_and_sizes_from_the_listing_with_nothing_downloaded(tmp_path):
    root = tmp_path / "www"
    other = dt.date(2018, 6, 5)
    archives = build_mirror(root, [DAY, other])
    with MirrorServer(root) as srv:
        cfg = net_cfg(tmp_path, srv.base_url)
        sources.ensure_archive(cfg, "1B", DAY)                       # one archive in the cache
        sources.extract_event_inputs(cfg, "C", [other])              # one day extracted
        gets = srv.total()
        rows = splan.archive_states(cfg, "C", [DAY, other, dt.date(2018, 6, 9)])
        state = {(r["day"], r["level"]): r for r in rows}
        assert state[("2018-06-04", "1B")]["state"] == "cached"
        assert state[("2018-06-04", "1B")]["bytes"] == archives[("1B", DAY)].stat().st_size
        assert state[("2018-06-05", "1A")]["state"] == "extracted"
        # the mirror's 1B archives lack the optional CLK1B, TIM1B, THR1B: the run opens the cached
        # archive again for them (sources.extract_event_inputs), so it is "cached", not "extracted"
        assert state[("2018-06-05", "1B")]["state"] == "cached"
        assert state[("2018-06-04", "1A")]["state"] == "to fetch"
        note = splan.sizes_to_fetch(cfg, rows)
        assert note == ""                                            # every size from the source
        a = state[("2018-06-04", "1A")]
        assert (a["bytes"], a["size_from"]) == (archives[("1A", DAY)].stat().st_size, "listing")
        assert state[("2018-06-09", "1A")]["state"] == "not at the source"
        assert state[("2018-06-09", "1A")]["size_from"] == "HTTP 404"
        # sizes asked by HEAD, nothing downloaded
        assert srv.total() == gets and srv.heads[archive_relpath("1A", DAY)] == 1
    assert not sources.cache_path_for(cfg, "1A", DAY).exists()


def test_an_unreachable_source_gives_estimates_labelled_as_such(tmp_path):
    cfg = net_cfg(tmp_path, f"http://127.0.0.1:{free_port()}/grace-fo")
    rows = splan.archive_states(cfg, "C", [DAY, dt.date(2018, 6, 5)])
    note = splan.sizes_to_fetch(cfg, rows)
    assert "did not answer" in note and "Connection refused" in note and "4 archives" in note
    assert {r["size_from"] for r in rows} == {"estimate"}
    assert [r["bytes"] for r in rows] == [int(splan.ARCHIVE_BYTES_ESTIMATE[lv]) for lv in ("1A", "1B")] * 2


def test_a_tree_has_its_archives_or_misses_them(tmp_path):
    root = tmp_path / "mirror"
    archives = build_mirror(root, [DAY])
    cfg = {"source": "local", "local_root": str(root), "data_root": str(tmp_path / "data")}
    rows = splan.archive_states(cfg, "C", [DAY, dt.date(2018, 6, 5)])
    assert [(r["day"], r["level"], r["state"]) for r in rows] == [
        ("2018-06-04", "1A", "in the tree"), ("2018-06-04", "1B", "in the tree"),
        ("2018-06-05", "1A", "missing from the tree"), ("2018-06-05", "1B", "missing from the tree")]
    assert rows[0]["bytes"] == archives[("1A", DAY)].stat().st_size
    assert splan.sizes_to_fetch(cfg, rows) == ""


def test_human_bytes():
    assert [splan.human_bytes(n) for n in (0, 999, 1500, 4.29e8, 1.23e10)] == [
        "0 B", "999 B", "1.5 kB", "429.0 MB", "12.3 GB"]
