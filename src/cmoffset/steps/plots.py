"""Figures of the paper (Fig. 2-7), in a style fit for a paper: SI units, labelled axes,
one panel per axis. Every figure made from simulated data says so in its title."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from cmoffset.atomic import write_figure_atomic  # noqa: E402
from cmoffset.timeutil import gps_to_datetime64  # noqa: E402

AXES = ("x", "y", "z")
COLORS = {"acc": "#1f77b4", "acc_cal": "#ff7f0e", "series": "#9467bd", "sca1b": "#d62728", "jpl": "#2ca02c", "truth": "0.3", "raw": "0.65"}
# Constrained layout (labels, titles and legends kept inside the figure when it is drawn) in
# place of a tight bounding box at saving: that costs a second full draw of every figure per file,
# 40 % of the time of a save.
plt.rcParams.update({"figure.dpi": 110, "savefig.dpi": 200, "font.size": 9, "axes.grid": True,
                     "grid.alpha": 0.3, "axes.titlesize": 9, "legend.fontsize": 8,
                     "figure.constrained_layout.use": True})


def _inline_figures_at_their_size() -> None:
    """In a Jupyter kernel with the inline backend, figures are shown at their size, as they
    are saved: constrained layout keeps them tidy, and the backend's default tight bounding box
    costs a second draw of every figure shown."""
    try:
        from IPython import get_ipython
        from matplotlib_inline.backend_inline import set_matplotlib_formats
        from matplotlib_inline.config import InlineBackend
    except ImportError:
        return
    if get_ipython() is None or "inline" not in matplotlib.get_backend():
        return
    set_matplotlib_formats(*InlineBackend.instance().figure_formats, bbox_inches=None)


_inline_figures_at_their_size()


def _title(text: str, simulated: bool) -> str:
    """A figure's title, SIMULATED DATA first for the simulated mission (titles are set with
    ``wrap=True``: a long one wraps at the figure's width, which constrained layout keeps)."""
    return f"SIMULATED DATA — {text}" if simulated else text


def save_figure(fig, stem, formats=("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``<stem>.png`` and ``<stem>.pdf``, each atomically, and close it.

    A figure with a layout engine (this module's figures: constrained layout) is saved at its
    size; one without is cropped to what is drawn (``bbox_inches="tight"``).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    stem : str or Path
        Target path without suffix.
    formats : sequence of str

    Returns
    -------
    list of Path
        The files written (:func:`cmoffset.atomic.write_figure_atomic`).
    """
    if fig.get_layout_engine() is None or len(formats) < 2:
        return write_figure_atomic(fig, stem, formats, bbox_inches=None if fig.get_layout_engine() else "tight")
    # the layout found for the first file is kept for the others: constrained layout, run at
    # every draw, is half the cost of one
    out = write_figure_atomic(fig, stem, formats[:1], close=False, bbox_inches=None)
    fig.set_layout_engine("none")
    return out + write_figure_atomic(fig, stem, formats[1:], bbox_inches=None)


def show_figure(fig) -> None:
    """Show ``fig`` in the notebook, drawn once as a PNG at ``figure.dpi``, and close it.

    Left to the inline backend, a figure is drawn twice: once for interactive mode when the
    cell ends, once for its PNG.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    """
    import io

    from IPython.display import Image, display

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=plt.rcParams["figure.dpi"],
                bbox_inches=None if fig.get_layout_engine() else "tight")
    plt.close(fig)
    display(Image(data=buf.getvalue()))


def fig2_spectral_density(freq, psd_before, psd_after, frame="AF", simulated=False, label="", f_mark_hz=1 / 12.0):
    """Fig. 2: amplitude spectral density of the linear accelerations before/after filtering.

    Parameters
    ----------
    freq : array_like
        Frequencies [Hz].
    psd_before, psd_after : array_like
        (n_freq, 3) PSD [(m/s²)²/Hz]; the plot shows √PSD.
    frame : str
        Frame of the axes' labels.
    simulated : bool
        Say SIMULATED DATA in the title.
    label : str
        Appended to the title (event, window).
    f_mark_hz : float, optional
        The manoeuvre frequency marked with a vertical line (Hz; 1 / ``windows.period_s``,
        83 mHz for the 12 s square wave).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axs = plt.subplots(3, 1, figsize=(6.5, 6.5), sharex=True)
    freq = np.asarray(freq, float)
    for i, ax in enumerate(axs):
        before = np.sqrt(np.asarray(psd_before, float)[1:, i])
        after = np.sqrt(np.asarray(psd_after, float)[1:, i])
        ax.loglog(freq[1:], before, color=COLORS["raw"], lw=0.8, label="before filtering")
        ax.loglog(freq[1:], after, color=COLORS["acc"], lw=0.9, label="after filtering")
        ax.axvline(f_mark_hz, color="k", ls=":", lw=0.8)
        ax.set_ylabel(f"{AXES[i]}$_{{{frame}}}$ [m/s²/√Hz]")
        lo_hi = passband_limits(freq[1:], before, after, f_mark_hz)
        if lo_hi is not None:
            ax.set_ylim(*lo_hi)
    # the legend above the panels, off the traces
    axs[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, fontsize=7, frameon=False)
    axs[0].annotate(f" {1e3 * f_mark_hz:.0f} mHz", (f_mark_hz, 0.97), xycoords=("data", "axes fraction"),
                    va="top", fontsize=7)
    axs[-1].set_xlabel("frequency [Hz]")
    axs[0].set_title(_title(f"Fig. 2 Linear acceleration spectral density {label}", simulated), wrap=True, pad=16)
    return fig


def utc_window(kind: str, start_gps: float, stop_gps: float) -> str:
    """A sub-manoeuvre window for a title, in UTC: ``roll 2018-06-06 11:44:05–11:47:05 UTC``.

    Parameters
    ----------
    kind : str
        roll, pitch or yaw.
    start_gps, stop_gps : float
        The window (GPS s past J2000).

    Returns
    -------
    str
    """
    from cmoffset.timeutil import gps_to_utc

    a, b = gps_to_utc(float(start_gps)), gps_to_utc(float(stop_gps))
    end = f"{b:%H:%M:%S}" if b.date() == a.date() else f"{b:%Y-%m-%d %H:%M:%S}"
    return f"{kind} {a:%Y-%m-%d %H:%M:%S}–{end} UTC"


def passband_limits(freq, before, after, f_mark_hz, decades_below: float = 1.5):
    """y-limits of a spectrum panel that keep the passband in view: from the filtered spectrum's
    floor around the manoeuvre frequency (a decade and a half below its lowest value within a
    factor 3 of ``f_mark_hz``) to above the unfiltered spectrum's highest value, so the stop band's
    ~1e-18 does not set the range.

    Parameters
    ----------
    freq : array_like
        Frequencies [Hz] (no zero).
    before, after : array_like
        √PSD before and after the filter, same length.
    f_mark_hz : float
        The manoeuvre frequency [Hz].
    decades_below : float, optional
        How far below the passband's lowest value the axis goes (decades).

    Returns
    -------
    tuple of float or None
        ``(bottom, top)``; None when the passband holds no finite positive value.
    """
    f = np.asarray(freq, float)
    a, b = np.asarray(after, float), np.asarray(before, float)
    band = (f >= f_mark_hz / 3) & (f <= f_mark_hz * 3) & np.isfinite(a) & (a > 0)
    top = b[np.isfinite(b) & (b > 0)]
    if not band.any() or not top.size:
        return None
    return float(a[band].min() * 10 ** -decades_below), float(top.max() * 3)


def _time_panels(t_gps, series: dict, ylabel: str, title: str, frame: str, simulated: bool, scale: float):
    t = np.asarray(t_gps) - np.asarray(t_gps)[0]
    fig, axs = plt.subplots(3, 1, figsize=(6.5, 6.0), sharex=True)
    for i, ax in enumerate(axs):
        for name, (values, style) in series.items():
            ax.plot(t, np.asarray(values)[:, i] * scale, label=name, **style)
        ax.set_ylabel(f"{AXES[i]}$_{{{frame}}}$ [{ylabel}]")
    axs[0].legend(loc="upper right", ncol=len(series))
    axs[-1].set_xlabel(f"time since {np.datetime_as_string(gps_to_datetime64(t_gps[0]), unit='s')} GPS [s]")
    axs[0].set_title(_title(title, simulated), wrap=True)
    return fig


def fig3_linear_acceleration(t_gps, raw_detrended, filtered, frame="AF", simulated=False, label=""):
    """Fig. 3: linear acceleration of a sub-manoeuvre, detrended and filtered (nm/s²).

    Parameters
    ----------
    t_gps : array_like
        Time [GPS s past J2000].
    raw_detrended, filtered : array_like
        (time, 3) [m/s²].
    frame : str
        Frame of the axes' labels.
    simulated : bool
        Say SIMULATED DATA in the title.
    label : str
        Appended to the title (event, window).

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _time_panels(t_gps, {"detrended": (raw_detrended, {"color": COLORS["raw"], "lw": 0.5}),
                                "filtered": (filtered, {"color": COLORS["acc"], "lw": 0.9})},
                        "nm/s²", f"Fig. 3 Linear acceleration {label}", frame, simulated, 1e9)


def fig4_angular_acceleration(t_gps, raw_detrended, filtered, frame="AF", simulated=False, label=""):
    """Fig. 4: ACC angular acceleration of a sub-manoeuvre, detrended and filtered (µrad/s²).

    Parameters
    ----------
    t_gps : array_like
        Time [GPS s past J2000].
    raw_detrended, filtered : array_like
        (time, 3) [rad/s²].
    frame : str
        Frame of the axes' labels.
    simulated : bool
        Say SIMULATED DATA in the title.
    label : str
        Appended to the title (event, window).

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _time_panels(t_gps, {"detrended": (raw_detrended, {"color": COLORS["raw"], "lw": 0.5}),
                                "filtered": (filtered, {"color": COLORS["acc"], "lw": 0.9})},
                        "µrad/s²", f"Fig. 4 Accelerometer angular acceleration {label}", frame, simulated, 1e6)


def fig5_angular_acceleration_comparison(t_gps, acc, sca, frame="AF", simulated=False, label=""):
    """Fig. 5: filtered angular acceleration from the ACC and from SCA1B quaternions (µrad/s²).

    Parameters
    ----------
    t_gps : array_like
        Time [GPS s past J2000].
    acc, sca : array_like
        (time, 3) band-passed ω̇ [rad/s²] of the ACC and of SCA1B, same frame and grid.
    frame : str
        Frame of the axes' labels.
    simulated : bool
        Say SIMULATED DATA in the title.
    label : str
        Appended to the title (event, window).

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _time_panels(t_gps, {"ACC1A": (acc, {"color": COLORS["acc"], "lw": 0.9}),
                                "SCA1B": (sca, {"color": COLORS["sca1b"], "lw": 0.8, "alpha": 0.8})},
                        "µrad/s²", f"Fig. 5 Angular acceleration, ACC1A vs SCA1B {label}", frame, simulated, 1e6)


def _epochs(df):
    return pd.to_datetime([e for e in df["epoch"]])


def _satellite_rows(df: pd.DataFrame, satellite) -> pd.DataFrame:
    return df[df["satellite"].astype(str) == str(satellite)] if "satellite" in df else df


def _panels(axs):
    """Three stacked axes (one per SRF axis): new ones, or the column ``axs`` of a larger figure."""
    if axs is None:
        return plt.subplots(3, 1, figsize=(7.0, 6.5), sharex=True)
    return axs[0].figure, list(axs)


def trim_steps_um(epochs, trims: pd.DataFrame | None, axis: str) -> np.ndarray:
    """The sum of the commanded trims on ``axis`` at or before each epoch (µm): the steps of d(t).

    Parameters
    ----------
    epochs : array_like of datetime64 or pandas.Timestamp
        The epochs (GPS scale, as the results' ISO epochs).
    trims : pandas.DataFrame or None
        The satellite's trims (``date`` UTC day, ``axis``, ``amount_um``); a trim counts from the
        start of its UTC day, as the time series' jump does (``mission.timeseries``).
    axis : str
        ``x``, ``y`` or ``z`` (SRF).

    Returns
    -------
    numpy.ndarray
        One sum per epoch (0 without trims).
    """
    from cmoffset.timeutil import utc_to_gps

    t = pd.to_datetime(pd.Series(epochs)).to_numpy().astype("datetime64[ns]")
    t_gps = (t - np.datetime64("2000-01-01T12:00:00", "ns")) / np.timedelta64(1, "s")   # the epochs are GPS-scale
    out = np.zeros(t.size)
    if trims is None or not len(trims):
        return out
    for _, tr in trims.iterrows():
        if str(tr["axis"]).lower() == axis:
            out += np.where(t_gps > utc_to_gps(str(tr["date"])), float(tr["amount_um"]), 0.0)
    return out


#: drawing of each method in Fig. 6/7: marker, filled, offset along time in units of
#: :data:`DODGE_FRACTION` of the span shown (overlapping markers stay visible)
METHOD_STYLE = {"acc": ("o", True, -1.0), "acc_cal": ("D", False, 1.0), "sca1b": ("^", False, 0.0),
                "jpl": ("s", False, 0.0), "truth": ("_", True, 0.0)}
#: the time offset of one unit of dodge: this fraction of the span of the epochs shown (at least an hour)
DODGE_FRACTION = 0.005


def _dodge_unit(epochs) -> pd.Timedelta:
    ep = pd.to_datetime(pd.Series(epochs))
    span = (ep.max() - ep.min()) if len(ep) else pd.Timedelta(0)
    return max(span * DODGE_FRACTION, pd.Timedelta(hours=1))


def _dodged(epochs, units: float, unit: pd.Timedelta):
    return pd.to_datetime(pd.Series(epochs)).reset_index(drop=True) + units * unit


def fig6_com_time_series(cm: pd.DataFrame, trims: pd.DataFrame | None, simulated=False, satellite="C",
                         methods=("acc",), series: pd.DataFrame | None = None, axs=None, warning: str = "",
                         remove_trims: bool = True):
    """Fig. 6: CoM offset per SRF axis over the mission of one satellite.

    Rows of ``cm`` and ``series`` of other satellites are left out. With ``remove_trims`` (default)
    the commanded trim steps are taken out of every value (:func:`trim_steps_um`: d minus the
    trims at or before the epoch), so that the µm scatter of the estimates shows instead of the
    ~100 µm jumps; the trims stay marked (dashed) with their amounts in a band above the data. The
    estimates carry 1σ bars, each method with its own marker (ACC filled circles, ACC calibrated
    open diamonds, the truth as bars), ACC and ACC calibrated drawn a little either side of
    the epoch (:data:`DODGE_FRACTION` of the span) so that neither hides the other.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cmoffset.mission.aggregate.cm_offsets_table`; µm, SRF); only rows with
        status ok or truth are drawn.
    trims : pandas.DataFrame or None
        The satellite's trims table (date, axis, amount_um; :func:`cmoffset.mission.aggregate.read_trims`).
    simulated : bool, optional
        Say SIMULATED DATA in the title.
    satellite : str, optional
        "C" (default) or "D".
    methods : sequence of str, optional
        The methods drawn (default acc only).
    series : pandas.DataFrame, optional
        cm_timeseries.csv rows (:func:`cmoffset.mission.timeseries.time_series_table`): the smoothed
        d(t) and its 1σ band.
    axs : sequence of 3 matplotlib.axes.Axes, optional
        Axes to draw into (a column of :func:`per_satellite_figure`); default a new figure.
    warning : str, optional
        Shown under the title, in red (e.g. :func:`cmoffset.mission.aggregate.acc_degradation_warning`).
    remove_trims : bool, optional
        Take the commanded trim steps out (default True); False: d as estimated, with its jumps.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.
    """
    fig, axs = _panels(axs)
    cm = _satellite_rows(cm, satellite)
    all_trims = trims if trims is not None else pd.DataFrame(columns=["date", "axis", "amount_um"])
    trims = all_trims
    shown = cm[cm["method"].isin(methods)]
    if len(trims) and len(shown):           # the trims within the span of the events shown
        ep = _epochs(shown)
        day = pd.to_datetime(trims["date"].astype(str))
        trims = trims[(day >= ep.min().normalize()) & (day <= ep.max())]
    steps = (lambda e, a: trim_steps_um(e, all_trims, a)) if remove_trims else (lambda e, a: 0.0)
    unit = _dodge_unit(_epochs(shown))
    if series is not None and len(series):
        sr = series[series["satellite"].astype(str) == str(satellite)]
        te = pd.to_datetime(sr["epoch"])
        for i, ax in enumerate(axs):
            a = AXES[i]
            x = sr[f"{a}_um"].to_numpy(float) - steps(te, a)
            s = sr[f"sigma_{a}_um"].to_numpy(float)
            ax.fill_between(te, x - s, x + s, color=COLORS["series"], alpha=0.25, lw=0,
                            label="smoothed d(t) ±1σ" if i == 0 else None)
            ax.plot(te, x, color=COLORS["series"], lw=0.8)
    for m in methods:
        sub = cm[(cm["method"] == m) & cm["status"].isin(["ok", "truth"])]
        marker, filled, dodge = METHOD_STYLE.get(m, ("s", False, 0.0))
        for i, ax in enumerate(axs):
            a = AXES[i]
            color = COLORS.get(m, None)
            y = sub[f"{a}_um"].to_numpy(float) - steps(_epochs(sub), a)
            ax.errorbar(_dodged(_epochs(sub), dodge, unit), y, yerr=sub[f"sigma_{a}_um"].fillna(0).to_numpy(float),
                        fmt=marker, ms=6 if m == "truth" else 3.5, lw=0.8, capsize=0 if m == "truth" else 2,
                        color=color, mfc=color if filled else "none", mew=1.0, zorder=4 if m == "truth" else 3,
                        label=m.upper() if m != "truth" else "truth (simulated)")
    for i, ax in enumerate(axs):
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.3 * (hi - lo))          # a band above the data for the trims' amounts
        for _, tr in trims.iterrows():
            ax.axvline(pd.Timestamp(str(tr["date"])), color="0.4", ls="--", lw=0.8, zorder=1)
            if str(tr["axis"]).lower() == AXES[i]:
                ax.annotate(f"trim {tr['amount_um']:+.0f} µm", (pd.Timestamp(str(tr["date"])), 0.97),
                            xycoords=("data", "axes fraction"), xytext=(2, 0), textcoords="offset points",
                            va="top", ha="left", fontsize=6.5, color="0.25")
        if not remove_trims:
            ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(f"{AXES[i].upper()}$_{{SRF}}$ {'− Σ trims ' if remove_trims else ''}[µm]")
    # the legend above the panels, off the data
    axs[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=len(methods) + 1, fontsize=7, frameon=False)
    what = "commanded trim steps removed" if remove_trims else "dashed: trims, Table 2"
    axs[0].set_title(_title(f"Fig. 6 GRACE-FO {satellite} centre-of-mass offset ({what})", simulated)
                     + (f"\n{warning}" if warning else ""), color="#b00020" if warning else "black", wrap=True,
                     pad=16)
    fig.autofmt_xdate()
    return fig


def fig7_three_way_comparison(cm: pd.DataFrame, before_iso: str | None = None, simulated=False, satellite="C",
                              axs=None, warning: str = "", trims: pd.DataFrame | None = None):
    """Fig. 7: ACC1A, SCA1B and JPL offsets per SRF axis of one satellite, over the whole span.

    Rows with status ok of acc, acc_cal (when present), sca1b and jpl (when a jpl_file gave
    values; else the title says there is no JPL reference) are drawn, each with its own marker
    (open where another may lie beneath), with the commanded trim steps taken out as in Fig. 6
    when ``trims`` are given. The events from ``before_iso`` on are drawn too, on a grey
    background that says the paper's comparison stops there.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cmoffset.mission.aggregate.cm_offsets_table`; µm, SRF).
    before_iso : str, optional
        A date ``YYYY-MM-DD``: where the paper's comparison with JPL ends (2021-10; comparison.csv's
        ``before`` subset); the span after it is shaded and labelled. None: nothing shaded.
    simulated : bool, optional
        Say SIMULATED DATA in the title.
    satellite : str, optional
        "C" (default) or "D".
    axs : sequence of 3 matplotlib.axes.Axes, optional
        Axes to draw into, as in :func:`fig6_com_time_series`.
    warning : str, optional
        Shown under the title, in red.
    trims : pandas.DataFrame, optional
        The satellite's trims: their steps are taken out (:func:`trim_steps_um`); None: d as estimated.

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.
    """
    fig, axs = _panels(axs)
    cm = _satellite_rows(cm, satellite)
    has_jpl = bool(((cm["method"] == "jpl") & (cm["status"] == "ok")).any())
    names = {"acc": "ACC1A", "acc_cal": "ACC1A calibrated", "sca1b": "SCA1B", "jpl": "JPL"}
    last = None
    ok = cm[cm["status"] == "ok"]
    unit = _dodge_unit(_epochs(ok)) if len(ok) else pd.Timedelta(hours=1)
    for m in ("acc", "acc_cal", "sca1b", "jpl"):
        sub = cm[(cm["method"] == m) & (cm["status"] == "ok")]
        if m in ("acc_cal", "jpl") and sub.empty:
            continue            # no calibrated solution, or no JPL reference (jpl_file): left out
        marker, filled, dodge = METHOD_STYLE[m]
        ep = _epochs(sub)
        last = ep.max() if len(ep) and (last is None or ep.max() > last) else last
        for i, ax in enumerate(axs):
            a = AXES[i]
            y = sub[f"{a}_um"].to_numpy(float) - (trim_steps_um(ep, trims, a) if trims is not None else 0.0)
            ax.plot(_dodged(ep, dodge, unit), y, marker, ms=4, color=COLORS[m], label=names[m],
                    mfc=COLORS[m] if filled else "none", mew=1.0, ls="none")
    for i, ax in enumerate(axs):
        ax.set_ylabel(f"{AXES[i].upper()}$_{{SRF}}$ {'− Σ trims ' if trims is not None else ''}[µm]")
        if before_iso and last is not None and pd.Timestamp(before_iso) < last:
            ax.axvspan(pd.Timestamp(before_iso), last + pd.Timedelta(days=15), color="0.92", zorder=0)
            if i == 0:
                ax.annotate(f"after {before_iso}: not in the paper's JPL comparison", (pd.Timestamp(before_iso), 0.03),
                            xycoords=("data", "axes fraction"), xytext=(3, 0), textcoords="offset points",
                            fontsize=6.5, color="0.3", va="bottom")
    axs[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4, fontsize=7, frameon=False)
    versus = "ACC1A vs SCA1B vs JPL" if has_jpl else "ACC1A vs SCA1B (no JPL reference given)"
    removed = ", commanded trim steps removed" if trims is not None else ""
    axs[0].set_title(_title(f"Fig. 7 GRACE-FO {satellite} CoM offset: {versus}{removed}", simulated)
                     + (f"\n{warning}" if warning else ""), color="#b00020" if warning else "black", wrap=True,
                     pad=16)
    fig.autofmt_xdate()
    return fig


def per_satellite_figure(satellites, width_in: float = 7.0, height_in: float = 6.5):
    """A figure with one column of three stacked SRF-axis panels per satellite (Fig. 6, 7).

    Parameters
    ----------
    satellites : sequence of str
        The satellites, one column each (at least one column).
    width_in : float, optional
        Width of one column (inches).
    height_in : float, optional
        Height of the figure (inches).

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axs : ndarray of matplotlib.axes.Axes, shape (3, n)
        The panels; column j is satellite j (pass ``axs[:, j]`` to :func:`fig6_com_time_series`).
    """
    n = max(len(satellites), 1)
    fig, axs = plt.subplots(3, n, figsize=(width_in * n, height_in), sharex="col", squeeze=False)
    return fig, axs


def placeholder_figure(stem: Path, text: str) -> None:
    """A declared figure that cannot be drawn: a page (PNG and PDF) that says why.

    Parameters
    ----------
    stem : Path
        Target path without suffix (:func:`save_figure`).
    text : str
        Why the figure could not be drawn.
    """
    fig, ax = plt.subplots(figsize=(6, 2))
    ax.axis("off")
    ax.text(0.5, 0.5, text, ha="center", va="center", wrap=True)
    save_figure(fig, stem)


def plot_cascade_response(f_hz, gain, delay_s=None, f_mark_hz=1 / 12.0, zero_phase=True, simulated=False, label=""):
    """The Butterworth cascade of paper §2.1: gain and group delay over frequency.

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz].
    gain : array_like
        |H(f)| of the cascade as applied (for the zero-phase filter, |H|² of one pass); drawn
        in dB.
    delay_s : array_like, optional
        Group delay [s] of the causal cascade; not drawn when None.
    f_mark_hz : float
        The manoeuvre frequency marked with a vertical line (83 mHz: 12 s square wave).
    zero_phase : bool
        The cascade runs forward and backward (no delay in the data); said in the delay panel.
    simulated : bool, optional
        Say SIMULATED DATA in the title.
    label : str, optional
        Appended to the title (event).

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = 1 if delay_s is None else 2
    fig, axs = plt.subplots(n, 1, figsize=(6.5, 2.6 * n + 0.6), sharex=True, squeeze=False)
    axs = axs[:, 0]
    axs[0].semilogx(f_hz, 20 * np.log10(np.maximum(np.abs(gain), 1e-300)), color=COLORS["acc"], lw=1.0)
    axs[0].set_ylim(-80, 5)
    axs[0].set_ylabel("gain [dB]")
    if delay_s is not None:
        axs[1].semilogx(f_hz, delay_s, color=COLORS["raw"], lw=1.0,
                        label="causal cascade" + (" (the data: forward-backward, no delay)" if zero_phase else ""))
        axs[1].set_ylabel("group delay [s]")
        axs[1].legend(loc="upper right")
    for ax in axs:
        ax.axvline(f_mark_hz, color="k", ls=":", lw=0.8)
    axs[0].text(f_mark_hz, 2, f" {1e3 * f_mark_hz:.0f} mHz", va="top", fontsize=7)
    axs[-1].set_xlabel("frequency [Hz]")
    axs[0].set_title(_title(f"Butterworth cascade (paper §2.1) {label}", simulated), wrap=True)
    return fig


def pulses_overview(t_gps, raw, bridged, pulses, channel=0, unit="nm/s²", scale=1e9, margin_s=20.0,
                    max_panels=4, simulated=False, label=""):
    """Attitude-thruster pulses: a channel around each of the first pulses, before and after bridging.

    Parameters
    ----------
    t_gps : array_like
        Time [GPS s past J2000].
    raw, bridged : array_like
        (time, n) the series before and after the pulses are bridged.
    pulses : list of (start, stop)
        The pulse intervals [GPS s].
    channel : int
        The column of ``raw`` drawn.
    unit, scale : str, float
        Axis unit and the factor from the data's SI unit to it.
    margin_s : float, optional
        Time shown on either side of a pulse [s].
    max_panels : int, optional
        The first this many pulses are drawn, one panel each.
    simulated : bool, optional
        Say SIMULATED DATA in the title.
    label : str, optional
        Appended to the title (event).

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(t_gps)
    show = list(pulses)[:max_panels]
    fig, axs = plt.subplots(max(len(show), 1), 1, figsize=(6.5, 1.9 * max(len(show), 1) + 0.6), squeeze=False)
    axs = axs[:, 0]
    if not show:
        axs[0].axis("off")
        axs[0].text(0.5, 0.5, "no attitude-thruster pulse found", ha="center", va="center")
    for ax, (a, b) in zip(axs, show):
        sel = (t >= a - margin_s) & (t <= b + margin_s)
        ax.plot(t[sel] - a, np.asarray(raw)[sel, channel] * scale, color=COLORS["raw"], lw=0.7, label="measured")
        ax.plot(t[sel] - a, np.asarray(bridged)[sel, channel] * scale, color=COLORS["acc"], lw=0.9, label="bridged")
        ax.axvspan(0.0, b - a, color=COLORS["sca1b"], alpha=0.15, lw=0)
        ax.set_ylabel(f"[{unit}]")
        ax.set_title(f"pulse at {a:.1f} GPS s ({b - a:.1f} s)", fontsize=8)
    axs[0].legend(loc="upper right")
    axs[-1].set_xlabel("time since the pulse's start [s]")
    fig.suptitle(_title(f"Attitude-thruster pulses {label}", simulated), fontsize=9, wrap=True)
    return fig


def window_residuals(t_gps, residuals, window, kinds, frame="AF", unit="nm/s²", scale=1e9, simulated=False, label=""):
    """Residuals l - A d of eq. 7, one panel per axis, each sub-manoeuvre window in its own colour.

    Each window is labelled with its kind and its RMS (in ``unit``).

    Parameters
    ----------
    t_gps : array_like
        Time of the observations [GPS s].
    residuals : array_like
        (time, 3) residuals [m/s²].
    window : array_like of int
        Window index of each observation (negative: not drawn).
    kinds : sequence of str
        Label of each window index (e.g. ``roll``).
    frame : str, optional
        Frame of the axes' labels.
    unit, scale : str, float
        Axis unit and the factor from m/s² to it (default nm/s², 1e9).
    simulated : bool, optional
        Say SIMULATED DATA in the title.
    label : str, optional
        Appended to the title (event).

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(t_gps)
    e = np.asarray(residuals)
    window = np.asarray(window)
    t0 = t[0] if t.size else 0.0
    fig, axs = plt.subplots(3, 1, figsize=(7.0, 5.5), sharex=True)
    for k in (int(i) for i in np.unique(window) if i >= 0):
        m = window == k
        for i, ax in enumerate(axs):
            line, = ax.plot((t[m] - t0) / 60.0, e[m, i] * scale, lw=0.4)
            rms = np.sqrt(np.mean(e[m, i] ** 2)) * scale
            ax.text((t[m][0] - t0) / 60.0, 1.0, f"{kinds[k] if k < len(kinds) else k}\nrms {rms:.2g}",
                    transform=ax.get_xaxis_transform(), va="top", fontsize=6, color=line.get_color())
    for i, ax in enumerate(axs):
        ax.set_ylabel(f"{AXES[i]}$_{{{frame}}}$ [{unit}]")
    axs[-1].set_xlabel("minutes since the first window")
    axs[0].set_title(_title(f"Residuals of eq. 7 per window {label}", simulated), pad=14, wrap=True)
    return fig


def noise_spectral_density(freq, psd, frame="AF", simulated=False, label="", f_mark_hz=1 / 12.0):
    """Amplitude spectral density √PSD of the linear accelerations outside the sub-manoeuvres.

    The first frequency (0 Hz) is left out; the 83 mHz manoeuvre line is marked.

    Parameters
    ----------
    freq : array_like
        Frequencies [Hz] (n_freq,).
    psd : array_like
        (n_freq, 3) PSD [(m/s²)²/Hz].
    frame : str, optional
        Frame of the axes' labels.
    simulated : bool, optional
        Say SIMULATED DATA in the title.
    label : str, optional
        Appended to the title (event).
    f_mark_hz : float, optional
        The manoeuvre frequency marked with a vertical line (Hz; 1 / ``windows.period_s``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(6.5, 3.0))
    for i, a in enumerate(AXES):
        ax.loglog(freq[1:], np.sqrt(psd[1:, i]), lw=0.8, label=f"{a}$_{{{frame}}}$")
    ax.axvline(f_mark_hz, color="k", ls=":", lw=0.8)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("[m/s²/√Hz]")
    ax.legend(loc="upper right", ncol=3)
    ax.set_title(_title(f"Linear acceleration noise outside the sub-manoeuvres {label}", simulated), wrap=True)
    return fig
