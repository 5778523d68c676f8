"""The kernel's inputs by name (spmsm.sim.layout) and the option code tables
(spmsm.base.options): both sides of the compiled boundary use one
definition, so a reordering or a new option cannot silently shift a value.
(About 1 s: no run is simulated.)"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from spmsm.control.tuning import Gains
from spmsm.base import options
from spmsm.model.parameters import PAPER, READING_OPTIONS, from_flat
from spmsm.sim import layout
from spmsm.sim.configuration import kernel_config, switching_values
from spmsm.sim.run import scenario_row

PACKAGE = Path(__file__).resolve().parents[1] / "spmsm"


@pytest.mark.parametrize("name", sorted(options.OPTIONS))
def test_every_option_word_round_trips_through_its_code(name):
    table = options.OPTIONS[name]
    codes = [options.code(name, w) for w in options.words(table)]
    assert codes == list(range(len(codes)))                     # dense, from 0
    assert [options.word(name, c) for c in codes] == list(options.words(table))


def test_the_parameter_rules_allow_exactly_the_words_of_each_table():
    from spmsm.model.parameter_rules import CHOICES
    for name, table in options.OPTIONS.items():
        assert CHOICES[name] == options.words(table)


@pytest.mark.parametrize("name", sorted(options.OPTIONS))
def test_each_option_reaches_the_kernel_as_its_code(name):
    """Every word of every option, set as a parameter, is the code at the
    option's position of the kernel's option array."""
    for word in options.words(options.OPTIONS[name]):
        if name == "dead_time_comp":            # the switching inverter's own values
            pwm = switching_values(from_flat({name: word, "inverter": "switching"}))
            assert pwm.comp == options.OPTIONS[name][word]
            continue
        _, opt = kernel_config(from_flat({name: word}))
        assert opt[layout.O._asdict()[name]] == options.OPTIONS[name][word]


def test_the_delays_reach_the_kernel_as_sample_counts():
    cfg, opt = kernel_config(from_flat({"current_delay": 1, "speed_delay_s": 3e-4}))
    assert (opt[layout.O.current_delay], cfg[layout.C.speed_delay_i]) == (1, 3)
    assert set(READING_OPTIONS) <= set(layout.OPT) | {"speed_delay_s"}


def test_a_scenario_row_holds_each_value_at_its_named_position():
    g = Gains(41.0, 14250.0, 0.75, 150.0)
    row = scenario_row(PAPER, g, {"Rs": 1.2, "J": 1.5})
    m = PAPER.motor
    R = layout.R
    assert row[R.Rs] == pytest.approx(1.2 * m.Rs) and row[R.Rs_c] == m.Rs
    assert row[R.J] == pytest.approx(1.5 * m.J) and row[R.Ld] == m.Ld == row[R.Ld_c]
    assert (row[R.Kpi], row[R.Kii], row[R.Kpw], row[R.Kiw]) == g.as_tuple()
    assert (row[R.Vdc], row[R.iq_max], row[R.p]) == (m.Vdc, m.iq_max, m.p)


def test_the_configuration_holds_each_value_at_its_named_position():
    cfg, _ = kernel_config(PAPER)
    C, s = layout.C, PAPER.scenario
    assert cfg[C.h] == PAPER.timing.h and cfg[C.n_steps] == PAPER.n_steps
    assert cfg[C.k_on] == round(s.t_load_on / PAPER.timing.h) and cfg[C.T_load] == s.T_load
    assert switching_values(PAPER) is None                     # the average inverter
    sw = PAPER.updated({"inverter": "switching", "t_dead": 3e-6})
    assert switching_values(sw).steps_per_period == sw.steps_per_carrier
    assert switching_values(sw).t_dead == 3e-6


def test_pack_refuses_a_missing_or_an_unknown_name():
    values = {n: 1.0 for n in layout.ROW}
    assert np.array_equal(layout.pack(layout.ROW, values), np.ones(len(layout.ROW)))
    with pytest.raises(KeyError, match="missing \\['Kpi'\\]"):
        layout.pack(layout.ROW, {k: v for k, v in values.items() if k != "Kpi"})
    with pytest.raises(KeyError, match="unknown \\['Kp'\\]"):
        layout.pack(layout.ROW, {**values, "Kp": 1.0})


def test_each_index_is_the_position_of_its_name():
    for names, index in ((layout.ROW, layout.R), (layout.CFG, layout.C), (layout.OPT, layout.O),
                         (layout.METRICS, layout.M), (layout.TRACE, layout.T)):
        assert index._fields == names and tuple(index) == tuple(range(len(names)))


def test_no_literal_index_into_the_kernel_arrays_anywhere():
    """``row[3]``, ``cfg[10]``, ``opt[7]`` (or a literal option code compared
    with an option) appear nowhere in the package: they are read by name."""
    literal = re.compile(r"\b(row|rows\[s\]|cfg|opt|metrics)\[\s*\d")
    found = [f"{p.relative_to(PACKAGE)}:{i}" for p in PACKAGE.rglob("*.py")
             for i, line in enumerate(p.read_text().splitlines(), 1) if literal.search(line)]
    assert not found, found
    kernel = (PACKAGE / "sim" / "kernel.py").read_text()
    for var in ("form", "form_w", "aw", "smeas", "vlim", "comp"):
        assert not re.search(rf"\b{var}\s*==\s*\d", kernel), var


def test_every_compiled_function_goes_through_the_one_decorator():
    """``numba.njit``/``numba.jit`` appear only in spmsm/base/jit.py, so the
    content-keyed cache locator is in place for every compiled function."""
    direct = re.compile(r"\bfrom numba import .*\b(njit|jit)\b|\bnumba\.n?jit\(|^@n?jit\b", re.M)
    found = [str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
             if p.name != "jit.py" and direct.search(p.read_text())]
    assert not found, found
