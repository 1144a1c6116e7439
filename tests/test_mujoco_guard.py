"""The conftest guard that fails a test in which MuJoCo warned (tests/conftest.py).

MuJoCo reports an unstable simulation through ``mju_warning`` and carries on; the guard
collects those messages through a process-wide hook. These tests show that the hook sees
a provoked warning, and that an unmarked test in which MuJoCo warns fails while a marked
one passes and can assert the message."""

from __future__ import annotations

from pathlib import Path

import mujoco
import pytest

#: a free hinge whose velocity is set beyond MuJoCo's 1e10 bound: mj_step warns
#: "Nan, Inf or huge value in QVEL" and resets the data
HINGE = ('<mujoco><worldbody><body><joint type="hinge"/><geom size=".1"/></body>'
         '</worldbody></mujoco>')


def _provoke() -> None:
    m = mujoco.MjModel.from_xml_string(HINGE)
    d = mujoco.MjData(m)
    d.qvel[0] = 1e20
    mujoco.mj_step(m, d)
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number == 1


@pytest.mark.mujoco_warning
def test_the_hook_receives_a_provoked_warning(mujoco_warnings):
    assert mujoco_warnings == []
    _provoke()
    assert len(mujoco_warnings) == 1 and "QVEL" in mujoco_warnings[0]


def test_an_unmarked_test_with_a_warning_fails(pytester):
    """A nested pytest run with this suite's conftest: a clean test passes, a marked test
    that provokes a warning passes, an unmarked one errors at teardown naming the
    message, and the test after it starts clean (the record is per test)."""
    here = Path(__file__).parent
    pytester.makeconftest((here / "conftest.py").read_text())
    pytester.makeini("[pytest]\nmarkers =\n    mujoco_warning: provokes a MuJoCo warning\n")
    pytester.makepyfile(test_inner=f'''
import mujoco
import pytest

HINGE = {HINGE!r}


def provoke():
    m = mujoco.MjModel.from_xml_string(HINGE)
    d = mujoco.MjData(m)
    d.qvel[0] = 1e20
    mujoco.mj_step(m, d)


def test_clean():
    pass


@pytest.mark.mujoco_warning
def test_marked(mujoco_warnings):
    provoke()
    assert "QVEL" in mujoco_warnings[0]


def test_unmarked():
    provoke()


def test_after(mujoco_warnings):
    assert mujoco_warnings == []
''')
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-rA")
    result.assert_outcomes(passed=4, errors=1)
    result.stdout.fnmatch_lines(["*ERROR at teardown of test_unmarked*",
                                 "*MuJoCo warned 1 time(s) during this test: Nan, Inf or huge "
                                 "value in QVEL*"])
