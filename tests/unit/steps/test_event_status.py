"""pipeline.EventStatus: the one place a per-event notebook records a failing step as data."""

import logging

from cmoffset.steps.pipeline import EventStatus, failure_reason


def test_a_step_runs_while_ok_and_returns_its_value():
    state = EventStatus()
    assert state.ok and (state.status, state.reason) == ("ok", "")
    assert state.step("add", lambda a, b=0: a + b, 2, b=3) == 5
    assert state.ok


def test_a_failing_step_is_recorded_and_the_later_steps_are_skipped(caplog):
    state = EventStatus()
    calls = []

    def bad():
        raise ValueError("could not convert string to float: 'not-a-time'\nsecond line")

    with caplog.at_level(logging.WARNING, logger="cmoffset.steps.pipeline"):
        assert state.step("find the thruster pulses", bad) is None
    # the reason is exactly failure_reason's: what filtered.nc and estimate.json have always carried
    assert (state.status, state.reason) == ("failed", "ValueError: could not convert string to float: 'not-a-time'")
    assert state.reason == failure_reason(ValueError("could not convert string to float: 'not-a-time'"))
    assert "find the thruster pulses failed" in caplog.text
    assert state.step("later", lambda: calls.append(1)) is None and calls == []
    assert state.status == "failed"                # a skipped step changes nothing


def test_an_event_without_data_skips_every_step_and_keeps_its_reason():
    state = EventStatus("no_data", "missing days: 2018-06-06")
    assert not state.ok
    assert state.step("read ACC1A", lambda: 1) is None
    assert (state.status, state.reason) == ("no_data", "missing days: 2018-06-06")
