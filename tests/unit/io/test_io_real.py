"""The readers on the real GRACE-FO Level-1 fragments (../shared/real, README.md there).

Each fragment holds its real header (num_records of the full day) and the first rows only:
as published it must be refused as truncated; with ``num_records`` set to the rows present
(in a tmp copy) every value must equal an independent split of the rows (``line.split()``
here). The simulator's writers must round-trip through the readers in the same layouts.
"""

from __future__ import annotations

import re
import tarfile

import numpy as np
import pytest
import xarray as xr

from cmoffset import sources
from cmoffset import io
from cmoffset.errors import Level1FormatError
from cmoffset.simulate import level1

DAY = "2023-06-01"


def real_file(real_dir, product):
    return real_dir / f"{product}_{DAY}_C_04.txt"


def data_rows(path):
    """The data rows of a file, each split on whitespace (the test's own parse)."""
    text = path.read_text()
    return [ln.split() for ln in text.split(io.END_OF_HEADER + "\n", 1)[1].splitlines() if ln.strip()]


def header_variables(path):
    import yaml

    text = path.read_text()
    h = yaml.safe_load(text[:text.index(io.END_OF_HEADER)])["header"]
    return [next(iter(v)) for v in h["variables"]], h


@pytest.fixture
def complete(real_dir, tmp_path):
    """A tmp copy of a real fragment with num_records set to the rows it holds."""
    def make(product):
        src = real_file(real_dir, product)
        n = len(data_rows(src))
        dst = tmp_path / src.name
        dst.write_text(re.sub(r"num_records: \d+", f"num_records: {n}", src.read_text(), count=1))
        return dst
    return make


def column(rows, names, name, kind=float):
    j = names.index(name)
    return np.array([kind(r[j]) for r in rows])


# ---------------------------------------------------------------------- truncated as published

@pytest.mark.parametrize("product, reader", [
    ("ACC1A", io.read_acc1a), ("SCA1B", io.read_sca1b), ("MAG1B", io.read_mag1b),
    ("THR1B", io.read_thr1b), ("CLK1B", io.read_clk1b), ("TIM1B", io.read_tim1b)])
def test_published_fragment_is_refused_as_truncated(real_dir, product, reader):
    path = real_file(real_dir, product)
    n_rows = len(data_rows(path))
    with pytest.raises(Level1FormatError, match=rf"num_records = \d+ but the file holds {n_rows} data rows") as e:
        reader(path)
    assert path.name in str(e.value)


def test_empty_product_reads_empty(real_dir):
    hdr, table = io.read_level1_table(real_dir / "ACT1B_2024-04-01_D_04.txt")
    assert hdr["dimensions"]["num_records"] == 0 and len(table) == 0
    assert list(table.columns)[:2] == ["gps_time", "GRACEFO_id"]


# ---------------------------------------------------------------------- ACC1A

def test_acc1a_columns_are_the_prod_flag_fields(real_dir, complete):
    path = complete("ACC1A")
    rows = data_rows(path)
    names, hdr = header_variables(path)
    # the header lists every possible column (35), the rows hold 13
    assert len(names) == 35 and {len(r) for r in rows} == {13}
    assert names[-4:] == ["icu_blk_nr", "Tenhz_count", "Mhz_count", "statusflag"]
    assert {r[5] for r in rows} == {io.DEFAULT_PROD_FLAG}
    fields = io.prod_flag_fields(rows[0][5], hdr, path)
    assert fields == ["lin_accl_x", "lin_accl_y", "lin_accl_z", "ang_accl_x", "ang_accl_y",
                      "ang_accl_z", "icu_blk_nr"]
    # a bit whose field the header lacks is refused
    hdr2 = dict(hdr, variables=[v for v in hdr["variables"] if next(iter(v)) != "icu_blk_nr"])
    with pytest.raises(Level1FormatError, match="icu_blk_nr"):
        io.prod_flag_fields(rows[0][5], hdr2, path, 329)


def test_acc1a_values_equal_the_split_rows(complete):
    path = complete("ACC1A")
    rows = data_rows(path)
    names = io.ACC1A_LEAD + ["lin_accl_x", "lin_accl_y", "lin_accl_z", "ang_accl_x", "ang_accl_y",
                             "ang_accl_z", "icu_blk_nr"]
    r = io.read_acc1a(path)
    t = column(rows, names, "rcvtime_intg", int) + column(rows, names, "rcvtime_frac", int) * 1e-6
    np.testing.assert_array_equal(r["time"].values, t)
    for k, a in enumerate("xyz"):
        np.testing.assert_array_equal(r["lin_acc"].values[:, k], column(rows, names, f"lin_accl_{a}"))
        np.testing.assert_array_equal(r["ang_acc"].values[:, k], column(rows, names, f"ang_accl_{a}"))
    np.testing.assert_array_equal(r["icu_blk_nr"].values, column(rows, names, "icu_blk_nr"))
    assert r.attrs["time_ref"] == "R" and r.attrs["time_conversion"] == "none (CLK1B absent)"
    assert r.attrs["n_large_range_mode"] == 0 and not r["large_range_mode"].values.any()
    assert r.attrs["n_rows_read"] == len(rows) == r.sizes["time"]


def test_clk1b_values_and_gps_of_the_first_acc1a_epoch(complete):
    cpath = complete("CLK1B")
    rows = data_rows(cpath)
    clk = io.read_clk1b(cpath)
    # the first row is repeated (once with qualflg bit 1): one duplicate dropped
    assert rows[0][0] == rows[1][0] and clk.attrs["n_duplicates_dropped"] == 1
    names, _ = header_variables(cpath)
    np.testing.assert_array_equal(clk["rcv_time"].values, column(rows[1:], names, "rcv_time"))
    np.testing.assert_array_equal(clk["eps_time"].values, column(rows[1:], names, "eps_time"))
    assert clk["eps_time"].values[0] == -0.01666656140839928
    assert clk["eps_drift"].values[0] == -1.536399985660976e-08
    acc = io.read_acc1a(complete("ACC1A"), clk1b=clk)
    t_rcv = 738849600 + 7739e-6
    # the CLK1B row at 738849600 (receiver time) gives eps directly; the ACC1A epoch lies
    # 7.739 ms later: eps changes by 7.739e-3 s * (eps difference over 10 s) / 10 s
    e0, e1 = -0.01667117252715108, -0.01667132624935141     # rows 738849600, 738849610
    eps = e0 + (e1 - e0) * 7739e-6 / 10.0
    assert acc["time"].values[0] == pytest.approx(t_rcv + eps, abs=np.spacing(t_rcv))   # one float64 ulp
    assert acc.attrs["time_ref"] == "G" and acc.attrs["time_conversion"] == "CLK1B eps_time"
    assert acc.attrs["eps_time_mean_s"] == pytest.approx(-0.016671, abs=1e-6)
    assert acc.attrs["clk1b_source"] == str(cpath)


def test_acc1a_gps_window_and_bad_row_line(complete):
    path = complete("ACC1A")
    clk = io.read_clk1b(complete("CLK1B"))
    full = io.read_acc1a(path, clk1b=clk)
    t = full["time"].values
    w = io.read_acc1a(path, start=t[20], stop=t[40], clk1b=clk)
    np.testing.assert_array_equal(w["time"].values, t[20:41])
    # a bad row among the flight-layout rows is named by its file line
    lines = path.read_text().splitlines(keepends=True)
    nh = next(i for i, ln in enumerate(lines, 1) if ln.strip() == io.END_OF_HEADER)
    lines[nh + 49] = lines[nh + 49].rstrip("\n") + " 7\n"       # data row 50: a 14th field
    path.write_text("".join(lines))
    with pytest.raises(Level1FormatError, match="14 columns") as e:
        io.read_acc1a(path, clk1b=clk)
    assert e.value.line == nh + 50


def test_receiver_to_gps_extrapolates_one_day_at_most(complete):
    clk = io.read_clk1b(complete("CLK1B"))
    r_last = float(clk["rcv_time"].values[-1])
    e_last, d_last = float(clk["eps_time"].values[-1]), float(clk["eps_drift"].values[-1])
    t = np.array([r_last + 3600.0])
    # to one float64 ulp of the GPS time (1.2e-7 s at 7.4e8 s)
    np.testing.assert_allclose(io.receiver_to_gps(t, clk), t + (e_last + d_last * 3600.0), rtol=0,
                               atol=np.spacing(t[0]))
    with pytest.raises(io.ClockCoverageError, match="extrapolated"):
        io.receiver_to_gps(np.array([r_last + 86400.0 + 10.0]), clk)
    g = io.receiver_to_gps(t, clk)
    np.testing.assert_allclose(io.gps_to_receiver(g, clk), t, rtol=0, atol=np.spacing(t[0]))


# ---------------------------------------------------------------------- MAG1B, SCA1B, TIM1B

def test_mag1b_torquer_labels_map_to_their_columns(complete):
    path = complete("MAG1B")
    rows = data_rows(path)
    names, _ = header_variables(path)
    assert names == io.MAG1B_COLUMNS and names.index("torque3A") == 9   # the 10th field
    r = io.read_mag1b(path)
    t = column(rows, names, "time_intg", int) + column(rows, names, "time_frac", int) * 1e-6
    np.testing.assert_array_equal(r["time"].values, t)
    assert np.all(np.diff(r["time"].values) == pytest.approx(0.5, abs=1e-6))    # 2 Hz
    for lab in io.TORQUERS:
        np.testing.assert_array_equal(r["mtq_current"].sel(torquer=lab).values,
                                      column(rows, names, f"torque{lab}"))
    np.testing.assert_array_equal(r["mag"].values[:, 2], column(rows, names, "MfvZ_RAW"))
    assert r["mtq_current"].attrs["units"] == "mA" and r.attrs["sampling_hz"] == 2.0
    assert r.attrs["gap_threshold_s"] == 1.0


def test_sca1b_and_tim1b_values(complete):
    spath, tpath = complete("SCA1B"), complete("TIM1B")
    srows, trows = data_rows(spath), data_rows(tpath)
    s = io.read_sca1b(spath)
    np.testing.assert_array_equal(s["time"].values, [float(r[0]) for r in srows])
    q = np.array([[float(x) for x in r[3:7]] for r in srows])
    q /= np.linalg.norm(q, axis=1)[:, None]
    np.testing.assert_allclose(s["quat"].values, q * np.sign(q[:, :1]), rtol=0, atol=1e-15)
    t = io.read_tim1b(tpath)
    np.testing.assert_array_equal(t["obc_time"].values, [float(r[0]) for r in trows])
    # rcvtime_frac in nanoseconds: 738849620 999999881 is 119 ns before 738849621
    np.testing.assert_array_equal(t["rcv_time"].values, [int(r[3]) + int(r[4]) * 1e-9 for r in trows])
    np.testing.assert_array_equal(t["rcvtime_intg"].values, [int(r[3]) for r in trows])
    np.testing.assert_array_equal(t["rcvtime_frac_ns"].values, [int(r[4]) for r in trows])
    assert (t["rcvtime_intg"].values[2], t["rcvtime_frac_ns"].values[2]) == (738849620, 999999881)


# ---------------------------------------------------------------------- THR1B

def test_thr1b_values_and_activations(complete):
    path = complete("THR1B")
    rows = data_rows(path)
    names, _ = header_variables(path)
    assert len(names) == 47 and {len(r) for r in rows} == {47}
    r = io.read_thr1b(path)
    assert list(r["thruster"].values) == io.THRUSTERS
    t = column(rows, names, "time_intg", int) + column(rows, names, "time_frac", int) * 1e-6
    np.testing.assert_array_equal(r["time"].values, t)
    for lab in io.THRUSTERS:
        np.testing.assert_array_equal(r["on_time_ms"].sel(thruster=lab).values,
                                      column(rows, names, f"on_time_{lab}"))
    np.testing.assert_array_equal(r["thrust_count"].sel(thruster="att_ctrl_1_1").values,
                                  column(rows, names, "thrust_count_att_ctrl_1_1"))
    assert np.isnan(r["thrust_count"].sel(thruster="orb_ctrl_1").values).all()
    acts = io.thruster_activations(r)
    # by hand, first row: "738849620 83329 G C  328319 ... 0 0 50 0 0 0 0 0 50 0 ...": the
    # 19th and 25th fields, on_time_att_ctrl_1_1 and on_time_att_ctrl_2_1, 50 ms each
    first = acts[acts["start_gps"] == 738849620.083329]
    assert list(first["thruster"]) == ["att_ctrl_1_1", "att_ctrl_2_1"]
    assert list(first["on_time_ms"]) == [50.0, 50.0]
    np.testing.assert_allclose(first["stop_gps"], 738849620.083329 + 0.050, rtol=0, atol=1e-6)
    # the counters of those two advance by one per activation; the accumulated duration by 100 ms
    np.testing.assert_array_equal(np.diff(r["accum_dur_att_ctrl_ms"].values[:2]), [100.0])
    assert len(acts) == int(np.count_nonzero(r["on_time_ms"].values))


# ---------------------------------------------------------------------- the real archives

@pytest.mark.parametrize("level", ["1A", "1B"])
def test_real_archives_extract_without_rpt_or_appledouble(real_dir, tmp_path, level):
    tgz = real_dir / f"gracefo_{level}_{DAY}_RL04.ascii.noLRI.tgz"
    with tarfile.open(tgz) as tf:
        all_names = tf.getnames()
    req, opt = sources.member_names(level, DAY, "C")
    if level == "1B":
        assert any(n.startswith("._") for n in all_names)
        assert set(opt) >= {f"{p}_{DAY}_C_04.txt" for p in ("MAG1B", "CLK1B", "TIM1B", "THR1B")}
    got = sources.extract_members_needed(tgz, req, tmp_path / "f", opt)
    assert set(got) == set(req + opt)
    out = sorted(p.name for p in (tmp_path / "f").iterdir() if not p.name.endswith(".json")
                 and not p.name.startswith("."))
    assert all(n.endswith(".txt") and not n.startswith("._") for n in out)
    assert not any(n.endswith(".rpt") for n in out)
    for n, p in got.items():   # the bytes of the data member, not of its AppleDouble twin
        with tarfile.open(tgz) as tf:
            assert p.read_bytes() == tf.extractfile(n).read()
    got2 = io.extract_members(tgz, req, tmp_path / "h")
    assert set(got2) == set(req)
    with pytest.raises(Exception, match="not Level-1 data"):
        io.extract_members(tgz, [req[0].replace(".txt", ".rpt")], tmp_path / "h")


def test_real_archive_member_read_in_place(real_dir):
    tgz = real_dir / f"gracefo_1B_{DAY}_RL04.ascii.noLRI.tgz"
    with pytest.raises(Level1FormatError, match="truncated"):
        io.read_mag1b(f"{tgz}::MAG1B_{DAY}_C_04.txt")


# ---------------------------------------------------------------------- simulator round trips

def _acc_ds(n, t0=738849600.0077389, seed=1):
    rng = np.random.default_rng(seed)
    t = np.round((t0 + 0.1 * np.arange(n)) * 1e6) / 1e6
    return xr.Dataset({"lin_acc": (("time", "axis"), 1e-6 * rng.normal(size=(n, 3))),
                       "ang_acc": (("time", "axis"), 1e-6 * rng.normal(size=(n, 3)))},
                      coords={"time": t, "axis": io.AXES})


def test_simulated_acc1a_has_the_real_row_layout(real_dir, tmp_path):
    p = tmp_path / "ACC1A.txt"
    level1.write_acc1a(p, _acc_ds(50))
    sim_row = p.read_text().split(io.END_OF_HEADER + "\n", 1)[1].splitlines()[0]
    real_row = real_file(real_dir, "ACC1A").read_text().split(io.END_OF_HEADER + "\n", 1)[1].splitlines()[0]
    runs = [len(x) for x in re.findall(" +", real_row)]
    assert [len(x) for x in re.findall(" +", sim_row)] == runs
    sim_names, _ = header_variables(p)
    real_names, _ = header_variables(real_file(real_dir, "ACC1A"))
    assert sim_names == real_names
    assert io.marked_simulated(p)


def test_simulated_flight_layouts_round_trip(tmp_path):
    ds = _acc_ds(600)
    eps0, drift = -0.0166666, -1.536e-8
    t_gps = ds.time.values
    t_rcv = np.round((t_gps - (eps0 + drift * (t_gps - t_gps[0]))) * 1e6) / 1e6
    q = np.zeros(600, int)
    q[100:110] = 0b10000
    level1.write_acc1a(tmp_path / "ACC1A.txt", ds.assign_coords(time=t_rcv), qualflg=q)
    r = np.arange(np.floor(t_rcv[0] / 10) * 10 - 300, t_rcv[-1] + 310, 10.0)
    level1.write_clk1b(tmp_path / "CLK1B.txt", r, eps0 + drift * (r - t_gps[0]), drift)
    acc = io.read_acc1a_files([tmp_path / "ACC1A.txt"], clk1b=[tmp_path / "CLK1B.txt"])
    # back to GPS to within the 1 us of the time tags, a float64 ulp of rcv + eps, and eps's
    # change over eps (3e-10 s)
    tol = 0.5e-6 + np.spacing(t_gps[-1]) + 1e-9
    np.testing.assert_allclose(acc["time"].values, t_gps, rtol=0, atol=tol)
    np.testing.assert_array_equal(acc["large_range_mode"].values, q == 0b10000)
    rel = np.abs(acc["lin_acc"].values - ds["lin_acc"].values) / np.abs(ds["lin_acc"].values)
    assert rel.max() <= 5e-16 + 2.0 ** -53    # 16 significant digits
    # a GPS window: converted to receiver time for the bisection, cut exactly in GPS
    w = io.read_acc1a(tmp_path / "ACC1A.txt", t_gps[200], t_gps[300], clk1b=tmp_path / "CLK1B.txt")
    np.testing.assert_allclose(w["time"].values, t_gps[200:301], rtol=0, atol=tol)

    # MAG1B at 2 Hz, torquers by label
    tm = 738849600.0 + 0.5 * np.arange(40)
    rng = np.random.default_rng(2)
    cur = rng.normal(size=(40, 6))
    mag = xr.Dataset({"mag": (("time", "axis"), rng.normal(size=(40, 3))),
                      "mtq_current": (("time", "torquer"), cur)},
                     coords={"time": tm, "axis": io.AXES, "torquer": io.TORQUERS})
    level1.write_mag1b(tmp_path / "MAG1B.txt", mag)
    m = io.read_mag1b(tmp_path / "MAG1B.txt")
    np.testing.assert_array_equal(m["time"].values, tm)
    for lab in io.TORQUERS:
        np.testing.assert_allclose(m["mtq_current"].sel(torquer=lab).values,
                                   mag["mtq_current"].sel(torquer=lab).values, rtol=1e-15, atol=0)
    names, _ = header_variables(tmp_path / "MAG1B.txt")
    assert names == io.MAG1B_COLUMNS

    # THR1B: one row per pulse
    starts = [738849700.25, 738850000.5, 738851000.125]
    labels = ["att_ctrl_1_3", "att_ctrl_1_6", "att_ctrl_1_3"]
    level1.write_thr1b(tmp_path / "THR1B.txt", starts, labels, [120.0, 800.0, 350.0])
    th = io.read_thr1b(tmp_path / "THR1B.txt")
    acts = io.thruster_activations(th)
    assert list(acts["thruster"]) == labels and list(acts["on_time_ms"]) == [120.0, 800.0, 350.0]
    np.testing.assert_allclose(acts["start_gps"], starts, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(th["thrust_count"].sel(thruster="att_ctrl_1_3").values, [1, 1, 2])
    np.testing.assert_array_equal(th["accum_dur_att_ctrl_ms"].values, [120, 920, 1270])

    # TIM1B
    o = 738849608.0 + 8.0 * np.arange(5)
    level1.write_tim1b(tmp_path / "TIM1B.txt", o, o + np.array([0, 119e-9, -119e-9, 0, 0]))
    tb = io.read_tim1b(tmp_path / "TIM1B.txt")
    np.testing.assert_allclose(tb["rcv_time"].values - o, [0, 119e-9, -119e-9, 0, 0], rtol=0, atol=1e-7)


# ---------------------------------------------------------------------- the product, first

READERS = {"ACC1A": io.read_acc1a, "SCA1B": io.read_sca1b, "MAG1B": io.read_mag1b,
           "THR1B": io.read_thr1b, "CLK1B": io.read_clk1b, "TIM1B": io.read_tim1b}


def test_thr1b_given_to_the_acc1a_reader_is_named_as_thr1b(real_dir):
    path = real_file(real_dir, "THR1B")
    with pytest.raises(Level1FormatError) as e:
        io.read_acc1a(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: this is a THR1B file, ACC1A expected")
    assert "'GRACE-FO Level-1B Thruster Data'" in msg       # the header's title told
    assert "prod_flag" not in msg and "num_records" not in msg   # before any column or count


@pytest.mark.parametrize("given, expected", [(g, e) for g in sorted(READERS)
                                               for e in sorted(READERS) if g != e])
def test_every_reader_names_every_other_real_product(real_dir, given, expected):
    with pytest.raises(Level1FormatError, match=f"this is an? {given} file, {expected} expected"):
        READERS[expected](real_file(real_dir, given))


def test_real_titles_name_their_products(real_dir):
    import yaml

    for f in sorted(real_dir.glob("*_04.txt")):
        text = f.read_text()
        hdr = yaml.safe_load(text[:text.index(io.END_OF_HEADER)])["header"]
        assert io.header_product(hdr) == f.name[:5] == io.filename_product(f), f.name


def test_a_header_without_a_title_is_judged_by_the_file_name(real_dir, tmp_path):
    src = real_file(real_dir, "THR1B")
    dst = tmp_path / src.name
    dst.write_text(re.sub(r"\n    title: [^\n]*", "", src.read_text(), count=1))
    with pytest.raises(Level1FormatError, match="this is a THR1B file, ACC1A expected "
                                                r"\(by its file name"):
        io.read_acc1a(dst)
    # a name outside the mission's pattern and no title: nothing to judge, the reader goes on
    # (and refuses the fragment for its own reasons)
    anon = tmp_path / "thrusters.txt"
    anon.write_text(dst.read_text())
    with pytest.raises(Level1FormatError) as e:
        io.read_acc1a(anon)
    assert "expected" in str(e.value) and "THR1B file" not in str(e.value)


def test_archive_member_is_judged_by_its_header(real_dir):
    tgz = real_dir / "gracefo_1B_2023-06-01_RL04.ascii.noLRI.tgz"
    with pytest.raises(Level1FormatError, match="this is a SCA1B file, MAG1B expected"):
        io.read_mag1b(f"{tgz}::SCA1B_{DAY}_C_04.txt")


def test_level1_table_checks_the_product_when_asked(real_dir):
    act = real_dir / "ACT1B_2024-04-01_D_04.txt"
    assert len(io.read_level1_table(act, product="ACT1B")[1]) == 0
    with pytest.raises(Level1FormatError, match="this is an ACT1B file, ACC1A expected"):
        io.read_level1_table(act, product="ACC1A")
