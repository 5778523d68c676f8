"""Parameters: the paper's defaults, values that follow the motor, and every
rule through every way of making parameters."""

import functools
import math

import numpy as np
import pytest
import yaml

from spmsm.model import parameter_files as PF
from spmsm.model import parameters as P
from spmsm.model import rated


# -- defaults ------------------------------------------------------------------
def test_defaults_are_the_papers():
    m, t, s = P.PAPER.motor, P.PAPER.timing, P.PAPER.scenario
    assert (m.Rs, m.Ld, m.Lq, m.psi_f, m.J, m.B, m.Vdc, m.p) == (2.85, 8.2e-3, 8.2e-3, 0.32,
                                                                 0.0012, 0.0008, 540.0, 2)
    assert (t.Tsi, t.Tsw, t.h) == (100e-6, 1e-3, 20e-6)
    assert (s.n_ref, s.t_ramp, s.T_load, s.t_load_on, s.t_load_off, s.band) == \
        (1500.0, 0.12, 9.55, 0.2, 0.4, 0.02)
    assert P.PAPER.steps_per_current_sample == 5 and P.PAPER.current_samples_per_speed_sample == 10


def test_the_papers_scenario_follows_its_motor():
    s, m = P.PAPER.scenario, P.PAPER.motor
    assert s.T_load == 9.55                    # Eq. 1: 9550 * 1.5 / 1500, the paper's load step
    assert s.n_ref == 1500.0                   # n_N
    assert m.iq_max == pytest.approx(2 * 9.55 / 0.96, rel=1e-12)   # 2 T_N / K_t (Eq. 11)
    assert round(m.iq_max, 1) == 19.9
    assert P.PAPER.derived == {"iq_max", "n_ref", "T_load", *P.READING_OPTIONS}   # + the reading's
    assert P.PAPER.explicit() == {}


def test_another_motor_gets_its_own_rated_scenario():
    p = P.from_flat({"P_N": 1000, "n_N": 3000, "p": 4, "psi_f": 0.05})
    assert p.scenario.T_load == pytest.approx(3.183, abs=5e-4)
    assert p.scenario.T_load == pytest.approx(rated.rated_torque(p.motor), rel=1e-15)
    assert p.scenario.n_ref == 3000.0
    assert p.motor.iq_max == pytest.approx(2 * 3.18333 / (1.5 * 4 * 0.05), rel=1e-5)
    assert p.derived - set(P.READING_OPTIONS) == {"iq_max", "n_ref", "T_load"}


def test_explicit_values_stay_and_derived_ones_follow_an_update():
    assert P.PAPER.updated({"n_N": 3000}).scenario.n_ref == 3000.0
    assert P.PAPER.updated({"n_N": 3000}).scenario.T_load == pytest.approx(4.775)
    pinned = P.from_flat({"n_ref": 1000, "T_load": 5, "iq_max": 20})
    assert pinned.derived == set(P.READING_OPTIONS)        # only the reading's
    after = pinned.updated({"n_N": 3000, "P_N": 3000})
    assert (after.scenario.n_ref, after.scenario.T_load, after.motor.iq_max) == (1000.0, 5.0, 20.0)
    assert after.explicit() == {"n_N": 3000.0, "P_N": 3000.0, "n_ref": 1000.0,
                                "T_load": 5.0, "iq_max": 20.0}
    # None makes a name follow the motor again
    again = after.updated({"n_ref": None})
    assert again.scenario.n_ref == 3000.0 and again.derived - set(P.READING_OPTIONS) == {"n_ref"}


def test_a_value_set_equal_to_the_derived_one_is_still_set():
    p = P.PAPER.updated({"T_load": 9.55})
    assert p.scenario.T_load == 9.55 and "T_load" not in p.derived
    assert p.explicit() == {"T_load": 9.55}
    assert p.updated({"n_N": 3000}).scenario.T_load == 9.55


def test_explicit_round_trips_and_lists_only_what_was_set():
    p = P.from_flat({"Rs": 3.0, "anti_windup": "none", "manual_Kpw": 0.5, "Ld": 8.2e-3})
    assert p.explicit() == {"Rs": 3.0, "anti_windup": "none", "manual_Kpw": 0.5}
    assert P.from_flat(p.explicit()) == p


def test_direct_construction_follows_the_motor_too():
    p = P.Parameters(motor=P.Motor(n_N=3000.0))
    assert p.scenario.n_ref == 3000.0 and p.motor.iq_max == pytest.approx(2 * 4.775 / 0.96)
    assert P.Motor().iq_max is None and P.Scenario().n_ref is None   # raw until resolved
    assert P.Parameters() == P.PAPER == P.from_flat({}) == PF.load_parameters()


def test_resolved_values_are_plain_numbers_and_strings():
    p = P.from_flat({"Rs": np.float64(3), "J": np.int64(1), "p": "4", "current_delay": 1.0,
                     "manual_Kii": 7})
    for group in (p.motor, p.timing, p.scenario, p.reading):
        for name, value in vars(group).items():
            assert type(value) in (float, int, str), name
    assert type(p.motor.Rs) is float and type(p.motor.p) is int and p.motor.p == 4
    assert type(p.reading.current_delay) is int and type(p.manual.manual_Kii) is float


def test_parameters_are_hashable_and_compare_by_value():
    calls = []

    @functools.lru_cache(maxsize=None)
    def run(params):
        calls.append(params)
        return params.motor.Rs

    assert run(P.PAPER) == run(P.Parameters()) == run(P.from_flat({"Rs": "2.85"})) == 2.85
    assert len(calls) == 1
    assert P.PAPER.updated({"Rs": 3.0}) != P.PAPER
    assert P.PAPER.updated({"T_load": 9.55}) != P.PAPER        # set, no longer following
    with pytest.raises(AttributeError):
        P.PAPER.motor.Rs = 1.0


# -- the rules, through every way in ------------------------------------------
BAD = [
    ({"Rx": 1}, "unknown parameter 'Rx'"),
    ({"Rs": "abc"}, "'Rs' must be a number"),
    ({"Rs": True}, "'Rs' must be a number"),
    ({"Rs": None}, "'Rs' must be a number"),
    ({"Rs": math.nan}, "'Rs' must be finite"),
    ({"J": math.inf}, "'J' must be finite"),
    ({"Rs": -1}, "'Rs' must be positive"),
    ({"Ld": 0}, "'Ld' must be positive"),
    ({"psi_f": -0.3}, "'psi_f' must be positive"),
    ({"iq_max": 0}, "'iq_max' must be positive"),
    ({"n_ref": 0}, "'n_ref' must be positive"),
    ({"n_ref": -1500}, "'n_ref' must be positive"),
    ({"h": 30e-6}, "'Tsi' must be a whole multiple of h"),
    ({"Tsi": 30e-6}, "'Tsi' must be a whole multiple of h"),
    ({"Tsw": 1.05e-3}, "'Tsw' must be a whole multiple of Tsi"),
    ({"Tsw": 50e-6}, "'Tsw' must be a whole multiple of Tsi"),
    ({"h": 20e-6 * (1 + 1e-7)}, "'Tsi' must be a whole multiple of h"),
    ({"Tsw": 0.4}, "'t_end' must exceed two speed samples"),
    ({"t_load_off": 0.7}, "'t_load_off' must lie inside the simulation"),
    ({"t_load_on": 0.5}, "'t_load_off' must come after t_load_on"),
    ({"t_ramp": 0.3}, "'t_ramp' must end before t_load_on"),
    ({"band": 1}, "'band' must be below 1"),
    ({"p": 2.5}, "'p' must be a whole number"),
    ({"anti_windup": "magic"}, "'anti_windup' must be one of"),
    ({"current_delay": 2}, "'current_delay' must be one of 0, 1"),
    ({"speed_delay": 0.5}, "'speed_delay' must be a whole number"),
    ({"speed_delay_s": 1.5e-4}, "'speed_delay_s' must be a whole number of current samples"),
    ({"speed_delay_s": -1e-4}, "'speed_delay_s' must not be negative"),
    ({"speed_delay_s": 2e-3}, "'speed_delay_s' must be at most one speed sample"),
    ({"speed_delay": 1, "speed_delay_s": 0.0}, "exclude each other"),
    ({"reading": "lab"}, "'reading' must be one of paper, firmware, practice"),
    ({"B": -1}, "'B' must not be negative"),
    ({"T_load": -1}, "'T_load' must not be negative"),
    ({"manual_Kpi": -1}, "'manual_Kpi' must not be negative"),
    ({"manual_Kii": math.inf}, "'manual_Kii' must be finite"),
    ({"manual_Kpw": "fast"}, "'manual_Kpw' must be a number"),
    ({"manual_Kiw": -0.1}, "'manual_Kiw' must not be negative"),
]


def _file(values, tmp_path):
    f = tmp_path / "params.yaml"
    f.write_text(yaml.safe_dump(values))
    return f


ROUTES = {
    "from_flat": lambda values, tmp_path: P.from_flat(values),
    "updated": lambda values, tmp_path: P.PAPER.updated(values),
    "load_mapping": lambda values, tmp_path: PF.load_parameters(values),
    "load_overrides": lambda values, tmp_path: PF.load_parameters(None, values),
    "load_file": lambda values, tmp_path: PF.load_parameters(_file(values, tmp_path)),
    "load_file_str": lambda values, tmp_path: PF.load_parameters(str(_file(values, tmp_path))),
}


@pytest.mark.parametrize("route", ROUTES)
@pytest.mark.parametrize("values, message", BAD, ids=[m for _, m in BAD])
def test_bad_values_are_named_in_one_line_by_every_route(values, message, route, tmp_path):
    with pytest.raises(P.ParameterError, match=message) as exc:
        ROUTES[route](values, tmp_path)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("build, message", [
    (lambda: P.Motor(Rs=-1.0), "'Rs' must be positive"),
    (lambda: P.Motor(Rs="2.85*2"), "'Rs' must be a number"),
    (lambda: P.Motor(p=2.5), "'p' must be a whole number"),
    (lambda: P.Motor(B=-1), "'B' must not be negative"),
    (lambda: P.Motor(iq_max=-20), "'iq_max' must be positive"),
    (lambda: P.Motor(n_N=0), "'n_N' must be positive"),
    (lambda: P.Timing(h=30e-6), "'Tsi' must be a whole multiple of h"),
    (lambda: P.Timing(Tsw=1.05e-3), "'Tsw' must be a whole multiple of Tsi"),
    (lambda: P.Timing(Tsi=0), "'Tsi' must be positive"),
    (lambda: P.Scenario(n_ref=0), "'n_ref' must be positive"),
    (lambda: P.Scenario(n_ref=-1500.0), "'n_ref' must be positive"),
    (lambda: P.Scenario(T_load=-9.55), "'T_load' must not be negative"),
    (lambda: P.Scenario(band=1.5), "'band' must be below 1"),
    (lambda: P.Scenario(t_load_on=0.5), "'t_load_off' must come after t_load_on"),
    (lambda: P.Scenario(t_end=0.3), "'t_load_off' must lie inside the simulation"),
    (lambda: P.Reading(anti_windup="magic"), "'anti_windup' must be one of"),
    (lambda: P.Reading(current_delay=2), "'current_delay' must be one of 0, 1"),
    (lambda: P.ManualGains(manual_Kpi=-1.0), "'manual_Kpi' must not be negative"),
    (lambda: P.ManualGains(manual_Kiw=math.nan), "'manual_Kiw' must be finite"),
    (lambda: P.Parameters(timing=P.Timing(Tsw=0.4)), "'t_end' must exceed two speed samples"),
    (lambda: P.Parameters(motor={"Rs": 1}), "group 'motor' must be a Motor"),
], ids=lambda x: x if isinstance(x, str) else "")
def test_direct_construction_meets_the_same_rules(build, message):
    with pytest.raises(P.ParameterError, match=message) as exc:
        build()
    assert "\n" not in str(exc.value) and isinstance(exc.value, ValueError)


def test_direct_construction_converts_values():
    m = P.Motor(Rs=3, p=2.0, iq_max="15")
    assert (m.Rs, m.p, m.iq_max) == (3.0, 2, 15.0) and type(m.Rs) is float and type(m.p) is int
    assert P.Reading(speed_delay_s=1e-4).speed_delay_s == 1e-4
    assert P.Timing(Tsi="1e-4").Tsi == 1e-4


def test_whole_ratios_are_exact_to_1e_9_and_never_rounded():
    assert P.from_flat({"h": 100e-6 / 3}).steps_per_current_sample == 3
    assert P.from_flat({"h": 20e-6 * (1 + 1e-12)}).steps_per_current_sample == 5
    with pytest.raises(P.ParameterError, match=r"Tsi/h = 3\.33333"):
        P.Timing(h=30e-6)
    # even a timing changed behind the rules' back is not rounded into 90 us
    t = P.Timing()
    object.__setattr__(t, "h", 30e-6)
    with pytest.raises(P.ParameterError, match="'Tsi' must be a whole multiple of h"):
        t.steps_per_current_sample


def test_values_are_never_evaluated():
    with pytest.raises(P.ParameterError, match="'Rs' must be a number"):
        P.from_flat({"Rs": "2.85*2"})
    with pytest.raises(P.ParameterError, match="'Rs' must be a number"):
        P.from_flat({"Rs": "__import__('os').getcwd()"})


# -- manual gains ----------------------------------------------------------------
def test_manual_gains_are_parameters_derived_unless_set():
    names = ("manual_Kpi", "manual_Kii", "manual_Kpw", "manual_Kiw")
    assert all(n in P.NAMES for n in names)
    assert {n: P.PAPER.flat()[n] for n in names} == dict.fromkeys(names)
    p = P.from_flat({"manual_Kpi": "30", "manual_Kii": 0, "manual_Kpw": 0.5})
    assert (p.manual.manual_Kpi, p.manual.manual_Kii, p.manual.manual_Kpw,
            p.manual.manual_Kiw) == (30.0, 0.0, 0.5, None)
    assert p.explicit() == {"manual_Kpi": 30.0, "manual_Kii": 0.0, "manual_Kpw": 0.5}
    assert p.updated({"manual_Kpi": None}).manual.manual_Kpi is None


# -- files -----------------------------------------------------------------------
def test_a_yaml_subset_keeps_the_other_defaults(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("Rs: 1.5\nJ: 0.004\nanti_windup: none\nmanual_Kiw: 120\n")
    p = PF.load_parameters(f)
    assert p.motor.Rs == 1.5 and p.motor.J == 0.004 and p.reading.anti_windup == "none"
    assert p.motor.Ld == 8.2e-3 and p.manual.manual_Kiw == 120.0


def test_a_file_value_of_null_follows_the_motor(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("n_N: 3000\nn_ref: null\nT_load: ~\n")
    p = PF.load_parameters(f)
    assert p.scenario.n_ref == 3000.0 and p.derived - set(P.READING_OPTIONS) == {"n_ref", "T_load", "iq_max"}


@pytest.mark.parametrize("text, lines", [
    ("Rs: 1\nRs: 2\n", "lines 1 and 2"),
    ("Rs: 1\nJ: 0.002\n'Rs': 1\n", "lines 1 and 3"),
    ("{Rs: 1, Rs: 1}\n", "lines 1 and 1"),
])
def test_a_name_set_twice_in_a_file_is_an_error(tmp_path, text, lines):
    f = tmp_path / "twice.yaml"
    f.write_text(text)
    with pytest.raises(P.ParameterError, match="parameter 'Rs' is set twice") as exc:
        PF.load_parameters(f)
    assert lines in str(exc.value) and str(f) in str(exc.value)
    assert "\n" not in str(exc.value)


def test_yaml_is_read_with_a_safe_loader(tmp_path):
    f = tmp_path / "evil.yaml"
    f.write_text("Rs: !!python/object/apply:os.system ['echo hacked']\n")
    with pytest.raises(P.ParameterError, match="not valid YAML"):
        PF.load_parameters(f)


@pytest.mark.parametrize("text, message", [
    ("- Rs\n- 1\n", "must be a mapping"),
    ("Rs: [1, 2]\n", "'Rs' must be a number"),
    ("Rs: 1\n  J: 2\n", "not valid YAML"),
])
def test_bad_files_are_named_in_one_line(tmp_path, text, message):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(P.ParameterError, match=message) as exc:
        PF.load_parameters(f)
    assert "\n" not in str(exc.value)


def test_missing_file_is_a_parameter_error(tmp_path):
    with pytest.raises(P.ParameterError, match="parameter file"):
        PF.load_parameters(tmp_path / "absent.yaml")


def test_load_parameters_sources_and_precedence(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("Rs: 1.5\nJ: 0.004\n")
    p = PF.load_parameters(f, {"Rs": "2.0"})
    assert (p.motor.Rs, p.motor.J) == (2.0, 0.004)
    assert PF.load_parameters({"Rs": 1.5, "J": 0.004}) == PF.load_parameters(str(f))
    with pytest.raises(P.ParameterError, match="file path or a mapping"):
        PF.load_parameters(42)
    with pytest.raises(P.ParameterError, match="overrides must be a mapping"):
        PF.load_parameters(None, ["Rs=1"])


def test_updated_and_from_namespace():
    p = P.PAPER.updated({"Rs": "3.1"})
    assert p.motor.Rs == 3.1
    assert P.from_namespace({"Rs": 3.1, "unrelated": object()}) == p
    assert P.from_namespace({"n_N": 3000.0, "n_ref": None}).scenario.n_ref == 3000.0


def test_the_rules_name_only_parameters_and_each_reading_sets_its_seven_options():
    """The rule sets of :mod:`spmsm.model.parameter_rules` are written by
    name: each name must be a parameter, every reading preset must set
    exactly the seven reading options, and every name that may be ``None``
    defaults to ``None`` or to a value (never missing from the groups)."""
    from dataclasses import fields

    from spmsm.model import parameter_rules as R
    names = set(P.NAMES)
    for rule in (R.CHOICES, R.POSITIVE, R.NON_NEGATIVE, R.INTEGERS, R.OPTIONAL):
        assert set(rule) <= names, set(rule) - names
    assert tuple(P.READING_PRESETS) == R.READINGS
    for preset in P.READING_PRESETS.values():
        assert tuple(preset) == R.READING_OPTIONS
    assert R.MANUAL_GAINS == tuple(f.name for f in fields(P.ManualGains))
    assert all(P.DEFAULTS[name] is None for name in R.FOLLOWS_MOTOR)
    with pytest.raises(P.ParameterError, match="'reading' must be one of"):
        P.from_flat({"reading": "bench"})
