import math

import pytest

from spmsm.model import parameters as P


def test_defaults_are_the_papers():
    m, t, s = P.PAPER.motor, P.PAPER.timing, P.PAPER.scenario
    assert (m.Rs, m.Ld, m.Lq, m.psi_f, m.J, m.B, m.Vdc, m.p) == (2.85, 8.2e-3, 8.2e-3, 0.32,
                                                                 0.0012, 0.0008, 540.0, 2)
    assert (t.Tsi, t.Tsw, t.h) == (100e-6, 1e-3, 20e-6)
    assert (s.n_ref, s.t_ramp, s.T_load, s.t_load_on, s.t_load_off, s.band) == \
        (1500.0, 0.12, 9.55, 0.2, 0.4, 0.02)
    assert P.PAPER.steps_per_current_sample == 5 and P.PAPER.current_samples_per_speed_sample == 10


def test_a_yaml_subset_keeps_the_other_defaults(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("Rs: 1.5\nJ: 0.004\nanti_windup: none\n")
    p = P.load(f)
    assert p.motor.Rs == 1.5 and p.motor.J == 0.004 and p.reading.anti_windup == "none"
    assert p.motor.Ld == 8.2e-3


def test_yaml_is_read_with_a_safe_loader(tmp_path):
    f = tmp_path / "evil.yaml"
    f.write_text("Rs: !!python/object/apply:os.system ['echo hacked']\n")
    with pytest.raises(P.ParameterError, match="not valid YAML"):
        P.load(f)


def test_values_are_never_evaluated():
    with pytest.raises(P.ParameterError, match="'Rs' must be a number"):
        P.from_flat({"Rs": "2.85*2"})


@pytest.mark.parametrize("values, message", [
    ({"Rx": 1}, "unknown parameter 'Rx'"),
    ({"Rs": "abc"}, "'Rs' must be a number"),
    ({"Rs": math.nan}, "'Rs' must be finite"),
    ({"J": math.inf}, "'J' must be finite"),
    ({"Ld": 0}, "'Ld' must be positive"),
    ({"psi_f": -0.3}, "'psi_f' must be positive"),
    ({"Tsi": 30e-6}, "'Tsi' must be a whole multiple of h"),
    ({"Tsw": 1.05e-3}, "'Tsw' must be a whole multiple of Tsi"),
    ({"t_load_off": 0.7}, "'t_load_off' must lie inside the simulation"),
    ({"t_load_on": 0.5}, "'t_load_off' must come after t_load_on"),
    ({"p": 2.5}, "'p' must be a whole number"),
    ({"anti_windup": "magic"}, "'anti_windup' must be one of"),
    ({"B": -1}, "'B' must not be negative"),
])
def test_bad_values_are_named_in_one_line(values, message):
    with pytest.raises(P.ParameterError, match=message) as exc:
        P.from_flat(values)
    assert "\n" not in str(exc.value)


def test_updated_and_from_namespace():
    p = P.PAPER.updated({"Rs": "3.1"})
    assert p.motor.Rs == 3.1
    assert P.from_namespace({"Rs": 3.1, "unrelated": object()}) == p
