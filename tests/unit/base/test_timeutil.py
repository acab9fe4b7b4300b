import datetime as dt

from cmoffset.timeutil import days_spanned, gps_to_iso, gps_to_utc, iso_to_gps, utc_day, utc_to_gps


def test_epoch_is_j2000_noon_gps():
    # GPS 0 is 2000-01-01 11:59:47 UTC (GPS - UTC = 13 s then), as the SCA1B header says.
    assert gps_to_utc(0.0) == dt.datetime(2000, 1, 1, 11, 59, 47)
    assert utc_to_gps("2000-01-01T11:59:47") == 0.0


def test_2018_offset_is_18_leap_seconds():
    t = utc_to_gps("2018-06-06T00:00:00")
    # 2018-06-06 00:00 UTC = 00:00:18 GPS; days from J2000 noon: 6730.5
    assert t == (dt.datetime(2018, 6, 6, 0, 0, 18) - dt.datetime(2000, 1, 1, 12)).total_seconds()
    assert gps_to_utc(t) == dt.datetime(2018, 6, 6)
    assert utc_day(t - 1) == dt.date(2018, 6, 5)


def test_iso_round_trip_and_days():
    t = 581521894.3
    assert abs(iso_to_gps(gps_to_iso(t, "milliseconds")) - t) < 1e-6
    days = days_spanned(utc_to_gps("2019-03-01T22:00:00"), utc_to_gps("2019-03-02T03:00:00"))
    assert days == [dt.date(2019, 3, 1), dt.date(2019, 3, 2)]
