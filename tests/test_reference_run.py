"""The fixture comparison of tests/reference_run.py: exact on the fixture's engine, to the
stated round-off bound on another, and a difference beyond either is reported with its path."""

from __future__ import annotations

import math

import pytest

import reference_run

ENGINE = {"mujoco": "4.2.0", "numpy": "2.4.6", "forces": "python callbacks"}


def _record(x: float, engine=ENGINE) -> dict:
    return {"engine": dict(engine), "whole_run": {"e": [1.0, x], "n": 3, "s": "ok"}}


def test_same_engine_is_bit_for_bit():
    ref = _record(0.5)
    reference_run.assert_reproduces(_record(0.5), ref, ["whole_run"])
    with pytest.raises(AssertionError, match=r"(?s)bit for bit.*whole_run\.e\[1\]"):
        reference_run.assert_reproduces(_record(math.nextafter(0.5, 1.0)), ref, ["whole_run"])


def test_another_engine_is_held_to_round_off():
    ref = _record(0.5)
    other = dict(ENGINE, mujoco="4.3.0")
    reference_run.assert_reproduces(_record(0.5 * (1 + 0.5 * reference_run.ROUND_OFF), other),
                                    ref, ["whole_run"])
    with pytest.raises(AssertionError, match=r"(?s)to 1e-09 relative.*4\.3\.0"):
        reference_run.assert_reproduces(_record(0.5 * (1 + 2 * reference_run.ROUND_OFF), other),
                                        ref, ["whole_run"])


def test_an_unrecorded_engine_is_another_engine_and_structure_must_match():
    ref = _record(0.5)
    del ref["engine"]
    reference_run.assert_reproduces(_record(0.5 * (1 + 1e-12)), ref, ["whole_run"])
    got = _record(0.5)
    got["whole_run"]["extra"] = 1
    with pytest.raises(AssertionError, match="keys"):
        reference_run.assert_reproduces(got, ref, ["whole_run"])
    got = _record(0.5)
    got["whole_run"]["n"] = 4
    with pytest.raises(AssertionError, match="whole_run.n"):
        reference_run.assert_reproduces(got, ref, ["whole_run"])
