"""Daily archives: names, packing, extraction, reading members, corrupt archives."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest
import xarray as xr

from cmoffset import io
from cmoffset.simulate import level1
from cmoffset.errors import Level1FormatError, MissingDataError


def small_acc(n=30):
    rng = np.random.default_rng(5)
    t = np.round((581536800.0934 + 0.1 * np.arange(n)) * 1e6) / 1e6
    return xr.Dataset({"lin_acc": (("time", "axis"), rng.normal(size=(n, 3)) * 1e-7),
                       "ang_acc": (("time", "axis"), rng.normal(size=(n, 3)) * 1e-6)},
                      coords={"time": t, "axis": ["x", "y", "z"]})


def test_names():
    assert io.product_filename("ACC1A", dt.date(2018, 6, 6), "C") == "ACC1A_2018-06-06_C_04.txt"
    assert io.product_filename("SCA1B", "2018-06-06", "D") == "SCA1B_2018-06-06_D_04.txt"
    assert io.archive_relpath("1A", dt.date(2018, 6, 6)) == (
        "Level-1A/JPL/INSTRUMENT/RL04/2018/gracefo_1A_2018-06-06_RL04.ascii.noLRI.tgz")
    assert io.archive_relpath("1B", "2021-01-31") == (
        "Level-1B/JPL/INSTRUMENT/RL04/2021/gracefo_1B_2021-01-31_RL04.ascii.noLRI.tgz")
    with pytest.raises(ValueError):
        io.archive_relpath("2", "2021-01-31")


@pytest.fixture
def archive(tmp_path):
    ds = small_acc()
    name = io.product_filename("ACC1A", "2018-06-06", "C")
    member = tmp_path / "src" / name
    level1.write_acc1a(member, ds)
    tgz = tmp_path / io.archive_relpath("1A", "2018-06-06")
    level1.write_daily_archive(tgz, [member])
    return tgz, name, member, ds


def test_archive_round_trip(archive, tmp_path):
    tgz, name, member, ds = archive
    assert not list(tgz.parent.glob("*.part"))  # written atomically, nothing left over
    r = io.read_acc1a(f"{tgz}::{name}")
    np.testing.assert_array_equal(r["time"].values, io.read_acc1a(member)["time"].values)
    np.testing.assert_array_equal(r["lin_acc"].values, io.read_acc1a(member)["lin_acc"].values)
    assert r.attrs["source"] == f"{tgz}::{name}"
    w = io.read_acc1a(f"{tgz}::{name}", start=ds.time.values[3], stop=ds.time.values[7])
    np.testing.assert_array_equal(w["time"].values, ds.time.values[3:8])
    out = io.extract_members(tgz, [name], tmp_path / "out")
    assert out[name].read_bytes() == member.read_bytes()
    assert not list((tmp_path / "out").glob("*.part"))


def test_missing_member(archive, tmp_path):
    tgz, *_ = archive
    with pytest.raises(MissingDataError, match="SCA1B_2018-06-06_C_04.txt") as e:
        io.extract_members(tgz, ["SCA1B_2018-06-06_C_04.txt"], tmp_path / "out")
    assert str(tgz) in str(e.value)
    with pytest.raises(MissingDataError, match="no member"):
        io.read_sca1b(f"{tgz}::SCA1B_2018-06-06_C_04.txt")
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def test_corrupt_archive(archive, tmp_path):
    tgz, name, *_ = archive
    bad = tmp_path / "bad.tgz"
    bad.write_bytes(tgz.read_bytes()[: len(tgz.read_bytes()) // 2])   # truncated download
    with pytest.raises(Level1FormatError, match="corrupt") as e:
        io.extract_members(bad, [name], tmp_path / "out2")
    assert "bad.tgz" in str(e.value)
    junk = tmp_path / "junk.tgz"
    junk.write_bytes(b"<html>not an archive</html>")
    with pytest.raises(Level1FormatError, match="junk.tgz.*corrupt"):
        io.read_acc1a(f"{junk}::{name}")
