"""JPL's CoM values as the user's table (jpl_file): reading, refusing bad rows, pairing with events."""

from __future__ import annotations

import numpy as np
import pytest

from cmoffset.io import jpl
from cmoffset.timeutil import utc_to_gps

DAY = 86400.0


def table(tmp_path, rows, text=None):
    p = tmp_path / "jpl.csv"
    if text is not None:
        p.write_text(text)
        return jpl.read_jpl_table(p)
    return jpl.read_jpl_table(jpl.write_jpl_table(p, rows, comment_lines=["test values"]))


def row(date, x=100.0, sat="C", **kw):
    return {"satellite": sat, "date": date, "x_um": x, "y_um": -20.0, "z_um": 3.0, "frame": "SRF", **kw}


def test_read_round_trip_sorted_with_lines_and_optional_sigma(tmp_path):
    t = table(tmp_path, None, text="# JPL values from the literature\nsatellite,date,x_um,y_um,z_um,frame,sigma_x_um,sigma_y_um,sigma_z_um\n"
                                   "C,2019-02-27,113.0,4.0,32.0,SRF,,,\nGRACE-C,2018-06-08,96.1,-98.7,44.2,SRF,1.5,1.0,2.0\n"
                                   "D,2018-06-08,-60,50,80,srf,,,\n")
    assert list(t["satellite"]) == ["C", "C", "D"] and list(t["date"]) == ["2018-06-08", "2019-02-27", "2018-06-08"]
    assert list(t["line"]) == [4, 3, 5]                 # the file's own lines, comments counted
    assert t["gps"].iloc[0] == utc_to_gps("2018-06-08")
    assert t["sigma_x_um"].iloc[0] == 1.5 and np.isnan(t["sigma_x_um"].iloc[1])


@pytest.mark.parametrize("text, problem", [
    ("satellite,date,x_um,y_um,frame\nC,2018-06-08,1,2,SRF\n", "header lacks ['z_um']"),
    ("satellite,date,x_um,y_um,z_um,frame\nC,2018-06-08,1,2,3,AF\n", ":2: frame 'AF'"),
    ("satellite,date,x_um,y_um,z_um,frame\nE,2018-06-08,1,2,3,SRF\n", ":2: satellite 'E'"),
    ("satellite,date,x_um,y_um,z_um,frame\nC,8 June 2018,1,2,3,SRF\n", ":2: date '8 June 2018'"),
    ("satellite,date,x_um,y_um,z_um,frame\n\nC,2018-06-08,1,two,3,SRF\n", ":3: y_um = 'two'"),
    ("satellite,date,x_um,y_um,z_um,frame\nC,2018-06-08,1,2,SRF\n", ":2: 5 fields"),
    ("# nothing\n", "empty"),
])
def test_bad_tables_name_the_file_and_the_line(tmp_path, text, problem):
    with pytest.raises(jpl.JplTableError) as err:
        table(tmp_path, None, text=text)
    assert str(tmp_path / "jpl.csv") in str(err.value) and problem in str(err.value)


def test_pairing_rules(tmp_path):
    t = table(tmp_path, [row("2020-01-02", 100.0, sigma_x_um=1.0, sigma_y_um=1.0, sigma_z_um=2.0),
                         row("2020-01-20", 200.0), row("2020-01-03", 900.0, sat="D")])
    start = utc_to_gps("2020-01-01T10:00:00")
    stop = start + 8 * 3600.0
    p = jpl.pair_jpl(t, "C", stop, 7.0, event_start_gps=start)
    assert p.paired and p.status == "ok" and p.time == utc_to_gps("2020-01-02")
    assert np.allclose(p.d_srf_m, [100e-6, -20e-6, 3e-6]) and np.allclose(p.sigma_srf_m, [1e-6, 1e-6, 2e-6])
    assert p.age_d == pytest.approx((utc_to_gps("2020-01-02") - stop) / DAY)
    # too old
    p = jpl.pair_jpl(t, "C", stop, 0.2, event_start_gps=start)    # the value starts 0.25 d after the stop
    assert not p.paired and "events.jpl_max_age_d" in p.reason and p.status == "unpaired"
    # a trim whose UTC day overlaps (stop, validity start]: the value describes the trimmed spacecraft
    p = jpl.pair_jpl(t, "C", stop, 7.0, trim_times_gps=[utc_to_gps("2020-01-01")], event_start_gps=start)
    assert not p.paired and p.reason.startswith("a CoM trim (2020-01-01)")
    # trims wholly before the stop's day or after the value do not matter
    p = jpl.pair_jpl(t, "C", stop, 7.0, trim_times_gps=[utc_to_gps("2019-12-31"), utc_to_gps("2020-01-05")],
                     event_start_gps=start)
    assert p.paired
    # the next calibration starts before the value is valid: it is that event's
    p = jpl.pair_jpl(t, "C", stop, 7.0, next_start_gps=stop + 0.25 * DAY, event_start_gps=start)
    assert not p.paired and "next calibration" in p.reason
    # another satellite's values are never taken
    p = jpl.pair_jpl(t, "D", stop, 7.0, event_start_gps=start)
    assert p.paired and p.d_srf_m[0] == pytest.approx(900e-6)
    # after the last value
    assert jpl.pair_jpl(t, "C", utc_to_gps("2020-02-01"), 7.0).reason == "no jpl_file value valid from the event on"
    with pytest.raises(ValueError):
        jpl.pair_jpl(t, "E", stop)


def test_no_table_or_no_value_of_the_satellite_is_unavailable(tmp_path):
    p = jpl.pair_jpl(None, "C", 6e8)
    assert not p.paired and p.status == "unavailable" and p.reason == jpl.NO_TABLE_REASON
    t = table(tmp_path, [row("2020-01-02")])
    p = jpl.pair_jpl(t, "D", 6e8)
    assert p.status == "unavailable" and "no value for GRACE-FO D" in p.reason
