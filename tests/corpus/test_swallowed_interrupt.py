"""A Ctrl-C that a library swallows still ends the command with exit 130 (issue 21).

CasADi converts a numpy argument of a ``casadi.Function`` call in Python
(``casadi.casadi.DM_from_array``) and wraps ``m.astype(float)`` there in a bare ``except:``:
a KeyboardInterrupt raised on that line is caught, the conversion is retried, and the call
returns normally. ``drmpc run`` then drove its scenario to the end and exited 0 (seen once
in 45 Ctrl-Cs of ``tests/corpus/test_interrupts.py``; ``benchmarks/interrupt_hunt.py`` found
the line). These tests put the Ctrl-C exactly there, deterministically: an ndarray subclass
whose ``astype`` raises a real SIGINT (``signal.raise_signal``, so the handler the command
installed runs) is passed to the real CasADi function, and CasADi's own code swallows it.
"""

import signal

import casadi as ca
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from drmpc.model import ParametricModel
from scenarios.cli import app
from scenarios.io import interrupts
from scenarios.io.exits import EXIT_INTERRUPTED, guarded

runner = CliRunner()

LONG = """\
name = "long"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [2.0, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 12.0
stop_at_goal = false
"""


class _SigintOnAstype(np.ndarray):
    """An array whose first ``astype`` sends this process SIGINT (the handler runs there)."""

    fired = 0

    def astype(self, *args, **kwargs):
        if type(self).fired == 0:
            type(self).fired = 1
            signal.raise_signal(signal.SIGINT)
        return np.ndarray.astype(self, *args, **kwargs)


@pytest.fixture
def trap():
    _SigintOnAstype.fired = 0
    return _SigintOnAstype


def test_casadi_swallows_a_keyboard_interrupt_raised_in_its_numpy_conversion(trap):
    """The trap itself (casadi 3.8.2): if this fails, CasADi lets the interrupt through now."""
    x = ca.SX.sym("x", 3)
    f = ca.Function("f", [x], [2 * x])
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    out = f(np.array([1.0, 2.0, 3.0]).view(trap))   # no KeyboardInterrupt escapes
    assert trap.fired == 1
    np.testing.assert_array_equal(np.asarray(out).ravel(), [2.0, 4.0, 6.0])


def _sigint_inside_casadi(monkeypatch, trap, at_call=5):
    """Make the ``at_call``-th linearization pass its numpy argument through ``trap``."""
    original = ParametricModel._along
    calls = {"n": 0, "returned_after_trap": 0}

    def along(self, n_stages, closed):
        fn = original(self, n_stages, closed)

        def call(z):
            calls["n"] += 1
            if calls["n"] == at_call:
                z = np.asarray(z).view(trap)
            out = fn(z)   # CasADi's DM_from_array swallows the KeyboardInterrupt here
            if trap.fired:
                calls["returned_after_trap"] += 1
            return out
        return call

    monkeypatch.setattr(ParametricModel, "_along", along)
    return calls


def test_a_ctrl_c_swallowed_inside_casadi_still_ends_drmpc_run_with_130(tmp_path, monkeypatch,
                                                                        trap):
    (tmp_path / "long.toml").write_text(LONG)
    out = tmp_path / "run"
    calls = _sigint_inside_casadi(monkeypatch, trap)
    result = runner.invoke(app, ["run", str(tmp_path / "long.toml"), "-c", "nominal", "-o",
                                 str(out)])
    assert trap.fired == 1 and calls["returned_after_trap"] >= 1   # CasADi did swallow it
    assert result.exit_code == EXIT_INTERRUPTED, result.output
    assert "interrupted" in result.output and "Traceback" not in result.output
    assert calls["returned_after_trap"] <= 2   # stopped after the period it came in
    assert not out.exists()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler   # restored


def test_a_ctrl_c_swallowed_inside_casadi_still_ends_drmpc_compare_with_130(tmp_path,
                                                                            monkeypatch, trap):
    (tmp_path / "long.toml").write_text(LONG)
    out = tmp_path / "campaign"
    calls = _sigint_inside_casadi(monkeypatch, trap)
    result = runner.invoke(app, ["compare", str(tmp_path / "long.toml"), "--controllers",
                                 "nominal", "--seeds", "1", "--scheduler", "synchronous",
                                 "--out", str(out)])
    assert trap.fired == 1 and calls["returned_after_trap"] >= 1
    assert result.exit_code == EXIT_INTERRUPTED, result.output
    assert "interrupted" in result.output and "Traceback" not in result.output
    assert calls["returned_after_trap"] <= 2
    assert not list(out.glob("runs/*/*/metrics.json"))   # the run was not finished


def _swallowing(then=None):
    """A command that swallows a real SIGINT the way CasADi does, then returns or exits."""
    def command():
        try:
            signal.raise_signal(signal.SIGINT)
        except:  # noqa: E722  (what casadi.casadi.DM_from_array does)
            pass
        if then is not None:
            raise typer.Exit(then)
        return "done"
    return guarded(command)


@pytest.mark.parametrize("then", [None, 0, 1, 2])
def test_a_command_that_ends_in_any_way_after_a_swallowed_ctrl_c_exits_130(then, capsys):
    with pytest.raises(typer.Exit) as stop:
        _swallowing(then)()
    assert stop.value.exit_code == EXIT_INTERRUPTED
    assert "interrupted" in capsys.readouterr().err
    assert not interrupts.pending()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_command_without_a_ctrl_c_keeps_its_exit_code():
    def command():
        raise typer.Exit(2)
    with pytest.raises(typer.Exit) as stop:
        guarded(command)()
    assert stop.value.exit_code == 2


def test_the_latch_leaves_an_ignored_sigint_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)   # a background job
    try:
        with interrupts.latch() as state:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal.raise_signal(signal.SIGINT)   # ignored: nothing happens
            interrupts.check()
        assert not state.installed and not state.pending
    finally:
        signal.signal(signal.SIGINT, previous)


def test_check_raises_again_while_the_ctrl_c_is_pending():
    with pytest.raises(KeyboardInterrupt), interrupts.latch():
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            pass                                    # swallowed
        assert interrupts.pending()
        with pytest.raises(KeyboardInterrupt):
            interrupts.check()
        with pytest.raises(KeyboardInterrupt):
            interrupts.check()                       # still pending: a second swallow too
    assert not interrupts.pending()
    interrupts.check()                               # no latch, nothing pending: no-op


def _sigint_becomes_an_error(monkeypatch, at_call=5):
    """At the ``at_call``-th linearization, a real SIGINT surfaces as a SystemError.

    What CPython does when C code runs the handler (the KeyboardInterrupt is set) and then
    returns a result: ``SystemError: ... returned a result with an exception set``, its
    cause the KeyboardInterrupt (``benchmarks/interrupt_hunt.py`` saw it 19 times in 600).
    """
    original = ParametricModel.linearize
    calls = {"n": 0}

    def linearize(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == at_call:
            try:
                signal.raise_signal(signal.SIGINT)
            except KeyboardInterrupt as ki:
                raise SystemError("returned a result with an exception set") from ki
        return original(self, *args, **kwargs)

    monkeypatch.setattr(ParametricModel, "linearize", linearize)
    return calls


def test_a_ctrl_c_that_became_a_failed_run_ends_compare_with_130(tmp_path, monkeypatch):
    """The synchronous campaign records an error as a failed run and goes on; not this one."""
    (tmp_path / "long.toml").write_text(LONG)
    out = tmp_path / "campaign"
    calls = _sigint_becomes_an_error(monkeypatch)
    result = runner.invoke(app, ["compare", str(tmp_path / "long.toml"), "--controllers",
                                 "nominal", "--seeds", "1", "--scheduler", "synchronous",
                                 "--out", str(out)])
    assert calls["n"] == 5    # stopped where the Ctrl-C came
    assert result.exit_code == EXIT_INTERRUPTED, result.output
    assert "interrupted" in result.output and "failed" not in result.output
    assert "Traceback" not in result.output
