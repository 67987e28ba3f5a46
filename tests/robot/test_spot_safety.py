"""SafetyMonitor: conditions clear by themselves, faults latch until reset."""

from __future__ import annotations

import pytest

from telekit.errors import UserError
from telekit.robot.safety import SafetyConfig, SafetyMonitor


def test_operator_loss_beyond_half_a_second_stops_and_clears_when_seen_again():
    monitor = SafetyMonitor(SafetyConfig(require_map=False))
    assert monitor.check(0.0).reason == "operator not seen yet"
    monitor.operator_seen(1.0)
    assert monitor.check(1.5).ok
    status = monitor.check(1.6)
    assert not status.ok and "operator lost for 0.60 s" in status.reason
    monitor.operator_seen(1.6)
    assert monitor.check(1.6).ok
    assert "operator lost" in monitor.reason  # the last stop is remembered


def test_stale_map_stops():
    monitor = SafetyMonitor(SafetyConfig(require_operator=False))
    assert monitor.check(0.0).reason == "no distance map yet"
    monitor.map_updated(2.0)
    assert monitor.check(2.9).ok
    assert "map stale" in monitor.check(3.2).reason


def test_overrun_and_trips_latch_until_reset():
    monitor = SafetyMonitor(SafetyConfig(require_operator=False, require_map=False))
    monitor.cycle_time(0.02)
    assert monitor.check(0.0).ok
    monitor.cycle_time(0.25)
    assert "control loop overrun: cycle took 250 ms" in monitor.check(0.0).reason
    monitor.cycle_time(0.02)
    monitor.trip("lease lost")
    assert "overrun" in monitor.check(1.0).reason  # the first fault is kept
    monitor.reset()
    assert monitor.check(1.0).ok and monitor.fault is None


def test_config_from_dict():
    assert SafetyConfig.from_dict({"operator_timeout_s": 0.3}).operator_timeout_s == 0.3
    with pytest.raises(UserError, match="unknown key 'timeout'"):
        SafetyConfig.from_dict({"timeout": 1})
