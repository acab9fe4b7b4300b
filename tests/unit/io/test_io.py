"""Level-1 readers and writers (cmoffset.io): round trips, the samples, malformed input,
windowed reads. Test files are built small in tmp_path."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from cmoffset import io
from cmoffset.simulate import level1
from cmoffset.errors import Level1FormatError
from testpaths import REPO_ROOT

SAMPLES = Path("/work/shared/samples")
if not SAMPLES.exists():  # the samples also live beside the design notes
    SAMPLES = REPO_ROOT.parent / "shared" / "samples"

#: 16 significant digits: half a unit of the 16th digit relative to a leading 1 (5e-16),
#: plus the rounding of the decimal to the nearest double (2**-53).
REL_16_DIGITS = 5e-16 + 2.0 ** -53
T0 = 581536800.0934  # 2018-06-06 06:00 (GPS), a micro-second on the grid


def acc_dataset(n, t0=T0, dt=0.1, seed=0):
    rng = np.random.default_rng(seed)
    # times on the micro-second grid of the file format
    t = np.round((t0 + dt * np.arange(n)) * 1e6) / 1e6
    expo = rng.integers(-12, -4, size=(n, 6))
    v = rng.uniform(-9.99, 9.99, size=(n, 6)) * 10.0 ** expo
    return xr.Dataset({"lin_acc": (("time", "axis"), v[:, :3]),
                       "ang_acc": (("time", "axis"), v[:, 3:])},
                      coords={"time": t, "axis": ["x", "y", "z"]})


def header_lines(path):
    with open(path) as f:
        for i, line in enumerate(f, start=1):
            if line.strip() == io.END_OF_HEADER:
                return i
    raise AssertionError("no header end")


def edit_rows(path, fn):
    """Apply fn(list of data row strings) -> list and write the file back."""
    lines = Path(path).read_text().splitlines(keepends=True)
    nh = header_lines(path)
    rows = fn(lines[nh:])
    Path(path).write_text("".join(lines[:nh] + rows))


def set_num_records(path, n):
    text = Path(path).read_text()
    import re
    Path(path).write_text(re.sub(r"num_records: \d+", f"num_records: {n}", text, count=1))


@pytest.fixture
def acc_file(tmp_path):
    p = tmp_path / "ACC1A_2018-06-06_C_04.txt"
    ds = acc_dataset(200)
    level1.write_acc1a(p, ds)
    return p, ds


# ---------------------------------------------------------------------- round trips

def test_acc1a_round_trip_exact_to_printed_precision(acc_file):
    p, ds = acc_file
    r = io.read_acc1a(p)
    assert r.sizes["time"] == 200
    np.testing.assert_array_equal(r["time"].values, ds["time"].values)
    for v in ("lin_acc", "ang_acc"):
        rel = np.abs(r[v].values - ds[v].values) / np.abs(ds[v].values)
        assert rel.max() <= REL_16_DIGITS
    assert r.attrs["frame"] == "AF" and r.attrs["satellite"] == "C"
    assert r.attrs["time_ref"] == "R" and r.attrs["sampling_hz"] == 10.0
    assert r.attrs["n_flagged_dropped"] == 0 and r.attrs["n_duplicates_dropped"] == 0
    assert r.attrs["gap_starts"].size == 0
    # icu_blk_nr defaults to whole seconds since the first epoch
    assert r["icu_blk_nr"].values[-1] == np.floor(ds.time.values[-1]) - np.floor(ds.time.values[0])


def test_acc1a_header_is_real_like_yaml(acc_file):
    p, _ = acc_file
    text = p.read_text()
    head = text[:text.index(io.END_OF_HEADER)]
    h = yaml.safe_load(head)["header"]
    assert h["dimensions"]["num_records"] == 200
    g = h["global_attributes"]
    for key in ("title", "platform", "processing_level", "product_version",
                "time_coverage_start", "time_coverage_stop"):
        assert key in g
    assert str(g["time_coverage_start"]).startswith("2018-06-06")
    names = [next(iter(v)) for v in h["variables"]]
    # every possible column, as the real header lists them (prod_flag says which are present)
    assert names == io.ACC1A_HEADER_VARIABLES
    assert names[-4:] == ["icu_blk_nr", "Tenhz_count", "Mhz_count", "statusflag"]
    row = text.splitlines()[header_lines(p)]
    # the flight layout: runs of 2, 2, 2, 2, 3, 2 blanks after the lead columns, then single ones
    import re
    assert [len(r) for r in re.findall(" +", row)] == [2, 2, 2, 2, 3, 2] + [1] * 6
    first = row.split()
    assert len(first) == 13 and first[5] == io.DEFAULT_PROD_FLAG and len(first[4]) == 8
    # 16 significant digits, as in the real files
    assert len(first[6].lstrip("-").split("e")[0].replace(".", "")) == 16


def test_writer_matches_printf_formatting():
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(size=2000) * 10.0 ** rng.integers(-60, 60, 2000),
                        [0.0, 1.0, -1.0, 9.999999999999999e-8, 1e-99, 123456789.0]])
    got = level1._assemble([level1._float_e15(x)]).decode().split()
    ref = ["%.15e" % v for v in x]
    from decimal import Decimal

    assert len(got) == len(ref)
    diff = [(g, r, v) for g, r, v in zip(got, ref, x) if g != r]
    # extended precision scaling: only near-ties may differ, by one unit of the 16th digit,
    # i.e. the exact binary value lies within an ulp of the half-way point of the two decimals
    for g, r, v in diff:
        assert abs(Decimal(g) - Decimal(r)) <= Decimal("1e-15") * abs(Decimal(r)) * Decimal("1.0000001")
        mid = (Decimal(g) + Decimal(r)) / 2
        assert abs(Decimal(float(v)) - mid) <= Decimal(np.spacing(abs(float(v))))


def test_acc1a_extra_prod_flag_fields(tmp_path):
    ds = acc_dataset(20)
    ds["bias_vol"] = ("time", np.linspace(1.0, 2.0, 20))
    flag = "00000100000000000000000001111111"  # + bit 6 bias_vol
    p = tmp_path / "a.txt"
    level1.write_acc1a(p, ds, prod_flag=flag)
    r = io.read_acc1a(p)
    rel = np.abs(r["bias_vol"].values - ds["bias_vol"].values) / ds["bias_vol"].values
    assert rel.max() <= REL_16_DIGITS
    assert len(p.read_text().splitlines()[-1].split()) == 14


def test_sca1b_round_trip_and_sign_continuity(tmp_path):
    n = 50
    rng = np.random.default_rng(1)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    q = np.cumsum(q * 0.01, axis=0) + np.array([0.5, 0.5, 0.5, 0.5])
    q /= np.linalg.norm(q, axis=1)[:, None]
    sign = np.where(np.arange(n) % 7 == 3, -1.0, 1.0)  # 7 isolated sign jumps (in, out)
    ds = xr.Dataset({"quat": (("time", "q"), q * sign[:, None]),
                     "qual_rss": ("time", np.full(n, 1.2345e-05)),
                     "sca_id": ("time", np.ones(n, int))},
                    coords={"time": 581536800.0 + np.arange(n), "q": io.QUAT})
    p = tmp_path / "SCA1B_2018-06-06_C_04.txt"
    level1.write_sca1b(p, ds)
    r = io.read_sca1b(p)
    n_neg = int(np.sum(sign < 0))
    assert r.attrs["n_sign_flips"] == 2 * n_neg
    # half a unit of the 16th decimal, plus re-normalisation: a few ulp of 1
    assert np.abs(r["quat"].values - q).max() <= 4 * 2.0 ** -52
    np.testing.assert_allclose(np.linalg.norm(r["quat"].values, axis=1), 1.0, rtol=0,
                               atol=4 * 2.0 ** -52)
    assert np.all(np.sum(r["quat"].values[1:] * r["quat"].values[:-1], axis=1) > 0)
    assert list(r["q"].values) == ["w", "x", "y", "z"]
    np.testing.assert_array_equal(r["time"].values, ds["time"].values)


def test_mag1b_round_trip(tmp_path):
    n = 30
    rng = np.random.default_rng(2)
    ds = xr.Dataset({"mag": (("time", "axis"), rng.normal(size=(n, 3)) * 3e4),
                     "mtq_current": (("time", "torquer"), rng.normal(size=(n, 6)) * 100)},
                    coords={"time": 581536800.0 + np.arange(n), "axis": io.AXES,
                            "torquer": io.TORQUERS})
    p = tmp_path / "MAG1B_2018-06-06_C_04.txt"
    level1.write_mag1b(p, ds)
    r = io.read_mag1b(p)
    for v in ("mag", "mtq_current"):
        rel = np.abs(r[v].values - ds[v].values) / np.abs(ds[v].values)
        assert rel.max() <= REL_16_DIGITS
    assert r["mag"].attrs["units"] == "microTesla"


# ---------------------------------------------------------------------- the samples

def test_sample_acc1a_counts():
    r = io.read_acc1a(SAMPLES / "ACC1A_2018-06-06_C_04.sample.txt")
    assert r.attrs["n_rows_read"] == 31
    # row 8 sets qualflg bit 3, "Not defined" in the real GRACE-FO ACC1A header: kept
    assert r.attrs["n_flagged_dropped"] == 0
    assert r.attrs["n_duplicates_dropped"] == 1    # row 13 repeated
    assert r.sizes["time"] == 30
    assert np.any(np.isclose(r["time"].values, 581536800.793399, rtol=0, atol=1e-7))
    assert np.all(np.diff(r["time"].values) > 0)
    assert r.attrs["gap_starts"].size == 0
    assert r["lin_acc"].values[0, 0] == 2.100683855345064e-07


def test_sample_sca1b():
    r = io.read_sca1b(SAMPLES / "SCA1B_2018-06-06_C_04.sample.txt")
    assert r.sizes["time"] == 3
    q = np.array([0.1680973945105775, -0.8138873848433017, 0.4912923850270478,
                  0.2606959592439473])
    np.testing.assert_allclose(r["quat"].values[0], q / np.linalg.norm(q), rtol=0,
                               atol=2 * 2.0 ** -52)
    assert r["qual_rss"].values[0] == 1.2345e-05 and r["sca_id"].values[0] == 1


# ---------------------------------------------------------------------- malformed input

def test_empty_file(tmp_path):
    p = tmp_path / "ACC1A_empty.txt"
    p.write_bytes(b"")
    with pytest.raises(Level1FormatError, match="ACC1A_empty.txt.*empty file"):
        io.read_acc1a(p)


def test_header_without_end_marker(tmp_path, acc_file):
    p, _ = acc_file
    p.write_text(p.read_text().replace(io.END_OF_HEADER + "\n", ""))
    with pytest.raises(Level1FormatError, match="End of YAML header") as e:
        io.read_acc1a(p)
    assert p.name in str(e.value)


def test_invalid_yaml(tmp_path, acc_file):
    p, _ = acc_file
    lines = p.read_text().splitlines(keepends=True)
    lines[3] = "    : : [unclosed\n"
    p.write_text("".join(lines))
    with pytest.raises(Level1FormatError, match="invalid YAML") as e:
        io.read_acc1a(p)
    assert e.value.line == 4 and p.name in str(e.value)


def test_num_records_mismatch_is_an_error(acc_file):
    p, _ = acc_file
    edit_rows(p, lambda rows: rows[:-5])  # truncated file
    with pytest.raises(Level1FormatError, match="num_records = 200.*195 data rows") as e:
        io.read_acc1a(p)
    assert p.name in str(e.value)
    # a windowed read cannot check the count of the whole file and does not
    r = io.read_acc1a(p, start=T0, stop=T0 + 1.0)
    assert r.sizes["time"] == 11


@pytest.mark.parametrize("row", [0, 57, 199])
def test_wrong_column_count_names_the_line(acc_file, row):
    p, _ = acc_file
    nh = header_lines(p)

    def drop_field(rows):
        f = rows[row].split()
        rows[row] = " ".join(f[:-1]) + "\n"
        return rows
    edit_rows(p, drop_field)
    with pytest.raises(Level1FormatError, match="12 columns") as e:
        io.read_acc1a(p)
    assert e.value.line == nh + row + 1 and f"{p}:{nh + row + 1}" in str(e.value)


def test_non_numeric_value_names_the_line(acc_file):
    p, _ = acc_file
    nh = header_lines(p)

    def spoil(rows):
        f = rows[120].split()
        f[8] = "1.2.3e-08"
        rows[120] = " ".join(f) + "\n"
        return rows
    edit_rows(p, spoil)
    with pytest.raises(Level1FormatError, match="lin_accl_z.*not a number") as e:
        io.read_acc1a(p)
    assert e.value.line == nh + 121


def test_nan_value_is_an_error(acc_file):
    p, _ = acc_file
    nh = header_lines(p)

    def spoil(rows):
        f = rows[10].split()
        f[6] = "nan"
        rows[10] = " ".join(f) + "\n"
        return rows
    edit_rows(p, spoil)
    with pytest.raises(Level1FormatError, match="not finite") as e:
        io.read_acc1a(p)
    assert e.value.line == nh + 11


def test_prod_flag_wrong_length(acc_file):
    p, _ = acc_file
    nh = header_lines(p)

    def spoil(rows):
        rows[30] = rows[30].replace(io.DEFAULT_PROD_FLAG, io.DEFAULT_PROD_FLAG[1:])
        return rows
    edit_rows(p, spoil)
    with pytest.raises(Level1FormatError, match="prod_flag") as e:
        io.read_acc1a(p)
    assert e.value.line == nh + 31


def test_prod_flag_wrong_length_first_row(acc_file):
    p, _ = acc_file
    nh = header_lines(p)
    edit_rows(p, lambda rows: [r.replace(io.DEFAULT_PROD_FLAG, "0" + io.DEFAULT_PROD_FLAG)
                               for r in rows])
    with pytest.raises(Level1FormatError, match="32 characters") as e:
        io.read_acc1a(p)
    assert e.value.line == nh + 1


def test_qualflg_time_bits_drop_epochs_lrm_kept(tmp_path):
    """Bits 0 (SCET), 1 (no pulse sync) and 6 (no OBC-to-receiver mapping) drop the epoch;
    the undefined bits 2, 3 and the LRM bit 4 do not; bit 4 is kept per sample."""
    ds = acc_dataset(60)
    q = np.zeros(60, dtype=int)
    q[[5, 6]] = 0b10      # bit 1: no pulse sync
    q[20] = 0b1           # bit 0: spacecraft elapsed time
    q[40] = 0b1000000     # bit 6: no OBC-to-receiver time mapping
    q[30] = 0b100         # bit 2: not defined, kept
    q[31] = 0b1000        # bit 3: not defined, kept
    q[[33, 34, 35]] = 0b10000   # bit 4: large range mode, kept and flagged
    p = tmp_path / "a.txt"
    level1.write_acc1a(p, ds, qualflg=q)
    r = io.read_acc1a(p)
    dropped = [5, 6, 20, 40]
    assert r.attrs["n_flagged_dropped"] == 4 and r.sizes["time"] == 56
    np.testing.assert_array_equal(r["time"].values, np.delete(ds.time.values, dropped))
    lrm = np.delete(np.isin(np.arange(60), [33, 34, 35]), dropped)
    np.testing.assert_array_equal(r["large_range_mode"].values, lrm)
    assert r.attrs["n_large_range_mode"] == 3
    # dropping 2 consecutive epochs leaves a 0.3 s gap; one dropped epoch a 0.2 s step (no gap)
    np.testing.assert_array_equal(r.attrs["gap_starts"], ds.time.values[[4]])
    np.testing.assert_array_equal(r.attrs["gap_stops"], ds.time.values[[7]])


def test_qualflg_malformed(acc_file):
    p, _ = acc_file
    nh = header_lines(p)

    def spoil(rows):
        f = rows[44].split()
        f[4] = "0000200"
        rows[44] = " ".join(f) + "\n"
        return rows
    edit_rows(p, spoil)
    with pytest.raises(Level1FormatError, match="qualflg") as e:
        io.read_acc1a(p)
    assert e.value.line == nh + 45


def test_frac_overflow_is_normalised(acc_file):
    p, ds = acc_file

    def carry(rows):
        f = rows[15].split()
        f[0], f[1] = str(int(f[0]) - 1), str(int(f[1]) + 1_000_000)
        rows[15] = " ".join(f) + "\n"
        return rows
    edit_rows(p, carry)
    r = io.read_acc1a(p)
    assert r.attrs["n_frac_normalised"] == 1
    np.testing.assert_array_equal(r["time"].values, ds["time"].values)


def test_duplicates_dropped_and_unsorted_sorted(acc_file, caplog):
    p, ds = acc_file

    def shuffle(rows):
        rows = rows[:]
        rows.insert(50, rows[49])               # a duplicate epoch
        rows[100], rows[101] = rows[101], rows[100]   # two rows swapped
        return rows
    edit_rows(p, shuffle)
    set_num_records(p, 201)
    with caplog.at_level(logging.WARNING, logger="cmoffset.io"):
        r = io.read_acc1a(p)
    assert r.attrs["n_duplicates_dropped"] == 1 and r.attrs["n_unsorted_repaired"] == 1
    np.testing.assert_array_equal(r["time"].values, ds["time"].values)
    assert "duplicate" in caplog.text and "out of time order" in caplog.text


def test_gaps_recorded(acc_file):
    p, ds = acc_file
    edit_rows(p, lambda rows: rows[:60] + rows[63:150] + rows[170:])
    set_num_records(p, 177)
    r = io.read_acc1a(p)
    t = ds["time"].values
    np.testing.assert_array_equal(r.attrs["gap_starts"], t[[59, 149]])
    np.testing.assert_array_equal(r.attrs["gap_stops"], t[[63, 170]])


def test_irregular_whitespace_still_parses(acc_file, caplog):
    p, ds = acc_file
    edit_rows(p, lambda rows: [r.replace(" ", "  ", 3) for r in rows])
    r = io.read_acc1a(p)
    np.testing.assert_array_equal(r["time"].values, ds["time"].values)
    rel = np.abs(r["lin_acc"].values - ds["lin_acc"].values) / np.abs(ds["lin_acc"].values)
    assert rel.max() <= REL_16_DIGITS


def test_header_only_file_gives_empty_dataset(tmp_path):
    p = tmp_path / "a.txt"
    level1.write_acc1a(p, acc_dataset(0))
    r = io.read_acc1a(p)
    assert r.sizes["time"] == 0 and r.attrs["n_rows_read"] == 0


# ---------------------------------------------------------------------- windowed reads

@pytest.fixture
def long_acc(tmp_path, monkeypatch):
    monkeypatch.setattr(io.header, "_BISECT_STOP_BYTES", 512)  # exercise the bisection on a small file
    p = tmp_path / "long.txt"
    ds = acc_dataset(3000)
    level1.write_acc1a(p, ds)
    return p, io.read_acc1a(p)


@pytest.mark.parametrize("offsets", [
    (10.0, 20.0),            # interior
    (0.0, 0.5),              # the first sample exactly
    (12.3, 12.3),            # one sample, both edges on it
    (150.0, 299.9),          # to the last sample exactly
    (-100.0, 5.0),           # starts before the file
    (290.0, 1000.0),         # ends after the file
    (-500.0, -400.0),        # entirely before
    (400.0, 500.0),          # entirely after
    (None, 3.0), (297.0, None),
])
def test_windowed_read_equals_full_read_masked(long_acc, offsets):
    p, full = long_acc
    start = None if offsets[0] is None else T0 + offsets[0]
    stop = None if offsets[1] is None else T0 + offsets[1]
    w = io.read_acc1a(p, start=start, stop=stop)
    t = full["time"].values
    m = np.ones(t.size, bool)
    if start is not None:
        m &= t >= start
    if stop is not None:
        m &= t <= stop
    np.testing.assert_array_equal(w["time"].values, t[m])
    np.testing.assert_array_equal(w["lin_acc"].values, full["lin_acc"].values[m])
    np.testing.assert_array_equal(w["ang_acc"].values, full["ang_acc"].values[m])


def test_windowed_error_line_number(long_acc):
    p, _ = long_acc
    nh = header_lines(p)

    def spoil(rows):
        f = rows[2000].split()
        f[9] = "abc"
        rows[2000] = " ".join(f) + "\n"
        return rows
    edit_rows(p, spoil)
    with pytest.raises(Level1FormatError, match="ang_accl_x") as e:
        io.read_acc1a(p, start=T0 + 195.0, stop=T0 + 205.0)
    assert e.value.line == nh + 2001


def test_read_acc1a_files_concatenates(tmp_path):
    ds = acc_dataset(100)
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    level1.write_acc1a(a, ds.isel(time=slice(0, 60)))
    level1.write_acc1a(b, ds.isel(time=slice(55, 100)))   # 5 epochs in both files
    r = io.read_acc1a_files([a, b])
    np.testing.assert_array_equal(r["time"].values, ds["time"].values)
    assert r.attrs["n_duplicates_dropped"] == 5
    w = io.read_acc1a_files([a, b], start=T0 + 5.0, stop=T0 + 6.5)
    assert w.sizes["time"] == 16


def test_rewrite_is_byte_identical_and_crlf_trailing_blanks_parse(acc_file, tmp_path):
    p, ds = acc_file
    again = tmp_path / "again.txt"
    level1.write_acc1a(again, io.read_acc1a(p))
    assert again.read_bytes() == p.read_bytes()
    text = p.read_text()
    crlf = tmp_path / "crlf.txt"
    crlf.write_bytes(text.replace("\n", "\r\n").encode())
    trailing = tmp_path / "trailing.txt"
    trailing.write_text(text.replace("\n", " \n"))
    ref = io.read_acc1a(p)
    for q in (crlf, trailing):
        r = io.read_acc1a(q)
        np.testing.assert_array_equal(r["time"].values, ref["time"].values)
        np.testing.assert_array_equal(r["lin_acc"].values, ref["lin_acc"].values)
    w = io.read_acc1a(crlf, start=ds.time.values[10], stop=ds.time.values[20])
    np.testing.assert_array_equal(w["time"].values, ds.time.values[10:21])


def test_writer_refuses_non_finite(tmp_path):
    ds = acc_dataset(10)
    ds["lin_acc"][3, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        level1.write_acc1a(tmp_path / "a.txt", ds)
    assert not list(tmp_path.iterdir())


def test_sca1b_header_without_needed_variables(tmp_path):
    src = (SAMPLES / "SCA1B_2018-06-06_C_04.sample.txt").read_text()
    p = tmp_path / "SCA1B_bad.txt"
    p.write_text(src.replace("- qual_rss:", "- qual_xyz:"))
    with pytest.raises(Level1FormatError, match="SCA1B_bad.txt.*qual_rss"):
        io.read_sca1b(p)


def test_sca1b_and_mag1b_files_concatenate(tmp_path):
    n = 40
    t = 581536800.0 + np.arange(n)
    q = np.tile([0.5, 0.5, 0.5, 0.5], (n, 1))
    q[25:] *= -1   # the second file starts with the opposite sign
    sca = xr.Dataset({"quat": (("time", "q"), q)}, coords={"time": t, "q": io.QUAT})
    a, b = tmp_path / "s1.txt", tmp_path / "s2.txt"
    level1.write_sca1b(a, sca.isel(time=slice(0, 25)))
    level1.write_sca1b(b, sca.isel(time=slice(25, n)))
    r = io.read_sca1b_files([a, b], start=t[5], stop=t[34])
    np.testing.assert_array_equal(r["time"].values, t[5:35])
    # each file alone is continuous; its global sign is chosen with w >= 0: no flip
    assert np.all(r["quat"].values == 0.5) and r.attrs["n_sign_flips"] == 0
    rng = np.random.default_rng(4)
    mag = xr.Dataset({"mag": (("time", "axis"), rng.normal(size=(n, 3))),
                      "mtq_current": (("time", "torquer"), rng.normal(size=(n, 6)))},
                     coords={"time": t, "axis": io.AXES, "torquer": io.TORQUERS})
    m1, m2 = tmp_path / "m1.txt", tmp_path / "m2.txt"
    level1.write_mag1b(m1, mag.isel(time=slice(0, 22)))
    level1.write_mag1b(m2, mag.isel(time=slice(18, n)))
    r = io.read_mag1b_files([m1, m2])
    np.testing.assert_array_equal(r["time"].values, t)
    assert r.attrs["n_duplicates_dropped"] == 4


def test_flight_layout_takes_the_fast_parser(acc_file, caplog):
    """Runs of blanks of the same length on every row (the flight layout) are parsed by the C
    parser directly, without the whitespace-tolerant fallback; rows whose separators differ
    from the first row's still parse (blanks collapsed), with the same values."""
    p, ds = acc_file
    with caplog.at_level(logging.INFO, logger="cmoffset.io"):
        r = io.read_acc1a(p)
    assert "slower" not in caplog.text
    np.testing.assert_array_equal(r["time"].values, ds["time"].values)
    edit_rows(p, lambda rows: rows[:10] + [" ".join(x.split()) + "\n" for x in rows[10:20]] + rows[20:])
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="cmoffset.io"):
        r2 = io.read_acc1a(p)
    assert "slower" not in caplog.text
    np.testing.assert_array_equal(r2["lin_acc"].values, r["lin_acc"].values)


def test_prod_flag_meaning_must_name_the_field(acc_file):
    p, _ = acc_file
    text = p.read_text()
    p.write_text(text.replace('"bit 26 = ICU block number"', '"bit 26 = 10Hz clock count"', 1))
    with pytest.raises(Level1FormatError, match="bit 26") as e:
        io.read_acc1a(p)
    assert e.value.line == header_lines(p) + 1
    # and a header without the announced field
    p.write_text(text.replace("    - icu_blk_nr:", "    - icu_blk_nr_gone:", 1))
    with pytest.raises(Level1FormatError, match="header's variables lack it"):
        io.read_acc1a(p)
