"""Simulated GRACE-FO CoM-calibration mission: the ground truth of the project.

- `simulate_event(spec, rng) -> (acc_ds, sca_ds, truth)`: one event in memory (spec.py: what it is; plan.py: where and when; event.py: its dynamics and instruments).
- `generate_mission(cfg, out_dir)`: the demo mission written as the real archive tree,
  TN-01_SOE.txt and truth.json (mission.py); CLI `python -m cmoffset.simulate`.
"""

from cmoffset.simulate.event import simulate_event
from cmoffset.simulate.spec import EventSpec

__all__ = ["EventSpec", "simulate_event", "generate_mission"]


def generate_mission(cfg, out_dir, **kwargs):
    """Write the synthetic mission under out_dir (see `cmoffset.simulate.mission.generate_mission`).

    Parameters
    ----------
    cfg : dict
        The configuration (its ``simulation``, ``satellites``, ``trims_files`` and
        ``af_to_srf``).
    out_dir : str or path-like
        The mission directory.
    **kwargs
        ``n_events``, ``workers``, ``progress``: passed on to
        `cmoffset.simulate.mission.generate_mission`.

    Returns
    -------
    truth : dict
        The mission's truth (also written to out_dir/truth.json).

    Raises
    ------
    ValueError
        If the plan is invalid.
    RuntimeError
        If two simulated events share a UTC day.
    """
    from cmoffset.simulate.mission import generate_mission as _gen

    return _gen(cfg, out_dir, **kwargs)
