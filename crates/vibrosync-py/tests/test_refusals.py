"""Refusals: a run over its work budget and a machine the model does not describe raise the
package's exceptions with the command line's message, before anything runs or is written."""

import pytest

import vibrosync
from vibrosync import Scenario


def test_a_run_over_the_step_budget_is_refused_with_the_cli_message(cli, tmp_path):
    # 40 s with steps of at most 1e-7 s: 4e8 steps, more than solver.max_steps = 5e7.
    s = Scenario("paper-fig9").with_params({"solver.max_step": 1e-7})
    with pytest.raises(vibrosync.SimulationError) as ei:
        vibrosync.simulate(s)
    e = ei.value
    assert isinstance(e, RuntimeError) and e.t == 0.0
    msg = str(e)
    assert msg.startswith(
        "run refused before it starts: estimated 4.000e8 steps over 40 s, set by solver.max_step = 1e-7 s"
    ), msg
    assert "more than the step budget solver.max_steps = 50000000" in msg, msg
    # The command line refuses the same scenario with the same words, and writes nothing.
    f = tmp_path / "long.toml"
    f.write_text(s.to_toml())
    p = cli("simulate", f, "--out", tmp_path / "o", check=False)
    assert p.returncode == 2
    assert msg in p.stderr, p.stderr
    assert not (tmp_path / "o").exists()


def test_a_run_over_the_time_budget_is_refused_unless_allowed():
    s = Scenario("paper-fig9").with_params({"limits.max_seconds": 1e-3})
    with pytest.raises(vibrosync.SimulationError) as ei:
        vibrosync.simulate(s)
    msg = str(ei.value)
    assert msg.startswith("run refused before it starts: estimated "), msg
    assert "over the time budget limits.max_seconds = 0.001 s" in msg, msg
    assert "--allow-long (or limits.allow_long = true)" in msg, msg
    # limits.allow_long lifts it: the run goes.
    r = vibrosync.simulate(s.with_params({"limits.allow_long": True}))
    assert r.windows[1]["synchronized"]


# A sweep whose second point (steps of at most 1e-7 s over 40 s) exceeds the step budget.
TOO_LONG = """
name = "too-long"
base = "paper-fig9"
compute = "simulation"

[[axis]]
path = "solver.max_step"
values = [1e-2, 1e-7]
"""


def test_a_sweep_over_the_budget_is_refused_before_its_first_point(tmp_path):
    desc = TOO_LONG
    with pytest.raises(vibrosync.SweepError) as ei:
        vibrosync.sweep(desc, tmp_path / "s")
    msg = str(ei.value)
    assert msg.startswith(
        "point 1 (solver.max_step = 1e-7): run refused before it starts: estimated 4.000e8 steps"
    ), msg
    assert not (tmp_path / "s").exists()


def test_a_dask_sweep_over_the_budget_is_refused_before_anything_is_sent(tmp_path):
    # The Dask driver checks the budget when it opens the sweep's store, before the plan is
    # scattered or any task mapped: a client that records what it is asked to do sees nothing.
    class Recorder:
        def __init__(self):
            self.calls = []

        def __getattr__(self, name):
            self.calls.append(name)
            raise AssertionError(f"the client was used: {name}")

    desc = TOO_LONG
    pytest.importorskip("distributed")
    client = Recorder()
    with pytest.raises(vibrosync.SweepError) as ei:
        vibrosync.sweep(desc, tmp_path / "d", client=client)
    assert str(ei.value).startswith(
        "point 1 (solver.max_step = 1e-7): run refused before it starts: estimated 4.000e8 steps"
    ), str(ei.value)
    assert client.calls == []
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize(
    "params, path, value, rule",
    [
        ({"gravity": 100.0}, "gravity", "100", "limits.any_gravity"),
        ({"rotor[1].radius": 2.0}, "rotor[1].radius", "2", "<= 1 m"),
    ],
)
def test_a_machine_the_model_does_not_describe_is_a_scenario_error(cli, tmp_path, params, path, value, rule):
    s = Scenario("paper-fig9")
    with pytest.raises(vibrosync.ScenarioError) as ei:
        s.with_params(params)
    e = ei.value
    assert isinstance(e, ValueError)
    assert (e.path, e.value) == (path, value), (e.path, e.value, str(e))
    assert rule in e.rule, e.rule
    assert f"{path}: {e.rule}, got {value}" in str(e), str(e)
    # The command line refuses a file with that value in the same words.
    f = tmp_path / "bad.toml"
    if path == "gravity":
        # Not in the built-in's text (its default): a top-level key first.
        assert "gravity" not in s.to_toml()
        text = "gravity = 100.0\n" + s.to_toml()
    else:
        head, sep, tail = s.to_toml().rpartition("radius = 0.042")  # the last rotor's
        text = head + "radius = 2.0" + tail
    f.write_text(text)
    p = cli("simulate", f, "--out", tmp_path / "o", check=False)
    assert p.returncode == 2
    assert f"{path}: {e.rule}, got {value}" in p.stderr, p.stderr


def test_any_gravity_lets_a_strong_gravity_through():
    # 25 m/s^2: beyond twice Earth's, yet the motors still start their rotors (m g r = 7.98 N m
    # against a locked-rotor torque of 8.14 N m).
    with pytest.raises(vibrosync.ScenarioError) as ei:
        Scenario("paper-fig9").with_params({"gravity": 25.0})
    assert ei.value.path == "gravity"
    s = Scenario("paper-fig9").with_params({"gravity": 25.0, "limits.any_gravity": True})
    assert s.get("gravity") == 25.0
