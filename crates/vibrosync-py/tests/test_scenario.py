"""Scenarios: every way in, the round trip, variants by path, and the errors with their field."""

import os
import pathlib
import pickle

import pytest

import vibrosync
from vibrosync import Scenario, ScenarioError


@pytest.mark.parametrize("name", vibrosync.builtin_scenarios())
def test_round_trip_toml_dict_pickle_gives_the_same_machine(name, tmp_path):
    s = Scenario(name)
    assert s.name == name
    text = s.to_toml()
    again = Scenario.from_toml(text)
    assert again == s and again.to_toml() == text
    assert Scenario(text) == s
    assert Scenario(s.to_dict()) == s
    assert Scenario.from_dict(s.to_dict()) == s
    assert pickle.loads(pickle.dumps(s)) == s
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    assert Scenario(f) == s and Scenario(str(f)) == s and Scenario.from_file(f) == s
    assert Scenario.builtin(name) == s


def test_a_file_is_named_by_its_stem_as_the_cli_names_it(tmp_path):
    text = Scenario("paper-fig9").to_toml()
    assert text.startswith('name = "paper-fig9"\n')
    f = tmp_path / "my-rig.toml"
    f.write_text(text.split("\n", 1)[1])
    assert Scenario(f).name == "my-rig"


def test_with_params_sets_plain_and_derived_paths_and_validates():
    s = Scenario("paper-fig9")
    v = s.with_params({"rotor[1].mass": 6.0, "r_psi": 0.8, "motor.motor2.voltage_rms": 190})
    assert v.get("rotor[1].mass") == 6.0
    assert abs(v.get("r_psi") - 0.8) < 1e-12
    assert v.get("motor[1].voltage_rms") == 190.0
    # eta = m2/m1 is applied after the plain paths (as in a sweep): it scales rotor[0].mass.
    e = s.with_params({"eta": 0.5, "rotor[0].mass": 10.0})
    assert e.get("rotor[1].mass") == pytest.approx(5.0)
    # The original is unchanged.
    assert s.get("rotor[1].mass") == 7.6
    # A TOML value that is not a number: a schedule.
    w = s.with_params({"schedule": [{"t": 0.0, "motor": "motor1", "action": "on"}]})
    assert "motor2" not in w.to_toml().split("[[schedule]]", 1)[1]


def test_an_invalid_value_raises_the_cli_message_with_path_value_rule(cli, tmp_path):
    s = Scenario("paper-fig9")
    with pytest.raises(ScenarioError) as ei:
        s.with_params({"rotor[1].mass": -6.0})
    e = ei.value
    assert isinstance(e, ValueError)
    assert (e.path, e.value, e.rule) == ("rotor[1].mass", "-6", "must be > 0")
    assert e.errors == [("rotor[1].mass", "-6", "must be > 0")]
    # The command line says the same about a file with that value.
    f = tmp_path / "bad.toml"
    head, sep, tail = s.to_toml().rpartition("mass = 7.6")  # the last rotor's mass
    f.write_text(head + "mass = -6.0" + tail)
    p = cli("simulate", f, "--out", tmp_path / "o", check=False)
    assert p.returncode != 0
    assert "rotor[1].mass: must be > 0, got -6" in p.stderr
    assert "rotor[1].mass: must be > 0, got -6" in str(e)


def test_every_error_names_its_field():
    s = Scenario("paper-fig9")
    cases = [
        ({"rotor[7].mass": 1.0}, "rotor[7].mass", "out of range"),
        ({"rotor[1].mas": 1.0}, "rotor[1].mas", "is not a scenario parameter"),
        ({"body.mass": 0.0}, "body.mass", "must be > 0"),
        ({"motor[0].pole_pairs": 2.5}, "motor[0].pole_pairs", "whole number"),
        ({"duration": float("nan")}, "duration", ""),
    ]
    for params, path, rule in cases:
        with pytest.raises(ScenarioError) as ei:
            s.with_params(params)
        assert ei.value.path == path, (params, str(ei.value))
        assert rule in ei.value.rule, (params, str(ei.value))
    with pytest.raises(ScenarioError) as ei:
        Scenario("no-such-scenario")
    assert ei.value.path == "SCENARIO" and ei.value.value == '"no-such-scenario"'
    assert "paper-fig9" in ei.value.rule
    # A TOML syntax error has no field: the parser's message, no path.
    with pytest.raises(ScenarioError) as ei:
        Scenario("a = [")
    assert ei.value.path is None and "TOML parse error" in str(ei.value)
    # Several violations: all of them, the first as path/value/rule.
    with pytest.raises(ScenarioError) as ei:
        s.with_params({"rotor[0].mass": -1.0, "rotor[1].radius": -0.1})
    paths = [p for p, _, _ in ei.value.errors]
    assert "rotor[0].mass" in paths and "rotor[1].radius" in paths
    with pytest.raises(ScenarioError) as ei:
        s.get("no.such.path")
    assert ei.value.path == "no.such.path"


def test_a_dict_with_none_leaves_the_default():
    d = Scenario("paper-fig9").to_dict()
    d["gravity"] = None
    assert Scenario(d) == Scenario("paper-fig9")


def test_help_and_docstrings_give_units():
    assert "r/min" in vibrosync.SimResult.windows.__doc__
    assert "KeyboardInterrupt" in vibrosync.simulate.__doc__
    assert "rad" in vibrosync.SimResult.phi.__doc__
    assert os.path.exists(pathlib.Path(vibrosync.__file__).parent / "_core.pyi")
