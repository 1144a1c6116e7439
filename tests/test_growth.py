"""The growth report of metrics.json (ur5_hd.metrics.growth) on constructed series: a
bounded periodic response is not flagged, a growing one is, and the window maxima equal a
direct computation over each window."""

from __future__ import annotations

import numpy as np
import pytest

from ur5_hd import metrics

LAP = 2.0          # [s]
DT = 1e-3


def _results(t_end: float, grow_joint: int | None = None, rate: float = 0.0,
             grow_rotor: int | None = None, seed: int = 0) -> dict:
    """A run's arrays: per-lap periodic errors with 20 % noise on their amplitude, and
    optionally one joint's error or one rotor's speed growing like exp(rate t)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(t_end / DT)) + 1) * DT
    n = len(t)
    phase = 2 * np.pi * t / LAP
    q_des = 0.5 * np.sin(phase)[:, None] * np.ones(6)
    amp = 1e-4 * (1 + 0.2 * rng.uniform(-1, 1, (n, 6)))
    e = amp * np.sin(3 * phase[:, None] + np.arange(6))
    dq_w = 100 * np.cos(phase)[:, None] * np.ones(6)
    if grow_joint is not None:
        e[:, grow_joint] *= np.exp(rate * t)
    if grow_rotor is not None:
        dq_w[:, grow_rotor] += 5 * np.exp(rate * t) * np.sin(40 * phase)
    ee_des = np.column_stack([np.cos(phase), np.sin(phase), np.full(n, 0.65)])
    ee = ee_des + 1e-5 * np.sin(phase)[:, None]
    return {"t": t, "q": q_des + e, "q_des": q_des, "dq_w": dq_w, "ee_pos": ee,
            "ee_pos_des": ee_des}


def test_bounded_response_is_not_flagged():
    r = _results(61.0)
    g, warnings = metrics.growth(r, (3.0, 61.0), LAP)
    assert g["flagged"] is False and warnings == [] and g["check"]["grown"] == []
    assert g["window_s"] == metrics.GROWTH_WINDOW_S
    assert np.all(np.array(g["check"]["ratio"]["joint_error_max_rad"]) < metrics.GROWTH_RATIO)


def test_growing_joint_error_is_flagged_and_named():
    # the README's ideal-sensor case: x 32 over 29 laps of 2 s
    r = _results(61.0, grow_joint=4, rate=np.log(32) / 58)
    g, warnings = metrics.growth(r, (3.0, 61.0), LAP)
    assert g["flagged"] is True
    assert g["check"]["grown"] == ["joint 5 error"]
    assert len(warnings) == 1 and "joint 5 error" in warnings[0]
    # the windows' maxima are at their ends, 48 s apart: a ratio of exp(rate * 48 s)
    ratio = g["check"]["ratio"]["joint_error_max_rad"][4]
    assert ratio == pytest.approx(32 ** (48 / 58), rel=0.25)


def test_growing_rotor_speed_is_flagged():
    r = _results(61.0, grow_rotor=2, rate=0.08)
    g, _ = metrics.growth(r, (3.0, 61.0), LAP)
    assert g["check"]["grown"] == ["rotor 3 speed"]


def test_window_maxima_equal_a_direct_computation():
    r = _results(25.0, grow_joint=1, rate=0.05)
    g, _ = metrics.growth(r, (3.0, 25.0), LAP)
    t = r["t"]
    edges = [(0, 10), (10, 20), (20, 25)]
    assert [(w["start"], w["end"]) for w in g["windows"]] == edges
    for w, (a, b) in zip(g["windows"], edges):
        idx = [k for k in range(len(t)) if a <= round(t[k], 9) and (round(t[k], 9) < b or b == 25)]
        e = np.abs(r["q"][idx] - r["q_des"][idx]).max(axis=0)
        assert w["joint_error_max_rad"] == pytest.approx(e.tolist(), rel=0, abs=0)
        assert w["rotor_speed_max_rad_s"] == pytest.approx(np.abs(r["dq_w"][idx]).max(axis=0))
        pos = 1e3 * np.sqrt(((r["ee_pos"][idx] - r["ee_pos_des"][idx]) ** 2).sum(axis=1))
        assert w["position_error_max_mm"] == pytest.approx(pos.max())
    # 22 s of steady state: two windows of 10 s fit
    assert g["check"]["first"]["start"] == 3.0 and g["check"]["last"]["end"] == 25.0


def test_short_runs_have_no_check_and_say_why():
    g, w = metrics.growth(_results(5.0), (3.0, 5.0), LAP)
    assert g["check"] is None and g["flagged"] is None and w == []
    assert "shorter than two windows" in g["note"]
    assert len(g["windows"]) == 1 and g["steady_state"]["start"] == 3.0
    g, _ = metrics.growth(_results(5.0), None, LAP)
    assert g["steady_state"] is None and "no steady-state window" in g["note"]


def test_window_is_at_least_one_lap():
    slow = 16.0
    g, _ = metrics.growth(_results(70.0), (20.0, 70.0), slow)
    assert g["window_s"] == slow


def test_printed_summary_names_the_grown_quantity():
    from ur5_hd.outputs.text import format_metrics

    timing = {"loop_wall_s": 1.0, "simulated_s": 61.0, "real_time_factor": 61.0}
    g, _ = metrics.growth(_results(61.0, grow_joint=4, rate=0.06), (3.0, 61.0), LAP)
    assert "): joint 5 error; largest ratio" in format_metrics({"growth": g, "timing": timing})
    g, _ = metrics.growth(_results(5.0), (3.0, 5.0), LAP)
    assert "growth: no growth check" in format_metrics({"growth": g, "timing": timing})


def test_real_run_window_maxima_agree_with_the_run_figures(tmp_path, monkeypatch):
    """A closed-loop run of 4 laps with one-lap windows: the default gear's response is
    bounded (not flagged), the windows' maxima are the whole run's and the peak rotor speed
    of the limits table, and the steady-state maxima are the steady-state section's."""
    import json

    from ur5_hd.cli import main

    monkeypatch.setattr(metrics, "GROWTH_WINDOW_S", LAP)
    out = tmp_path / "run"
    assert main(["simulate", "--no-plots", "--quiet", "--out", str(out),
                 "--set", "trajectory.laps=4"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    g = m["growth"]
    assert g["window_s"] == pytest.approx(LAP) and g["flagged"] is False
    assert g["check"]["first"]["start"] == m["steady_state_window_s"]["start"]
    assert g["check"]["last"]["end"] == m["steady_state_window_s"]["end"]
    err = np.array([w["joint_error_max_rad"] for w in g["windows"]]).max(axis=0)
    assert err.tolist() == m["whole_run"]["joint_error_rad"]["max"]
    assert g["steady_state"]["joint_error_max_rad"] == m["steady_state"]["joint_error_rad"]["max"]
    speed = np.array([w["rotor_speed_max_rad_s"] for w in g["windows"]]).max(axis=0)
    assert speed.tolist() == m["limits"]["input_speed_peak_rad_s"]
    assert max(w["position_error_max_mm"] for w in g["windows"]) == \
        m["whole_run"]["position_error_mm"]["max"]
