"""The named readings (reading = paper | firmware | practice) and the
encoder speed measurement."""


import pytest

from spmsm.model.parameters import PAPER, READING_OPTIONS, from_flat, preset_values
from spmsm.sim.run import simulate
from spmsm.studies import schemes


def test_practice_sets_the_seven_options_and_single_ones_override():
    p = from_flat({"reading": "practice"})
    assert {n: getattr(p.reading, n) for n in READING_OPTIONS} == preset_values("practice", p.timing)
    assert p.reading.current_delay == 1 and p.reading.speed_delay_s == p.timing.Tsw
    assert p.reading.speed_measurement == "encoder"
    assert p.explicit() == {"reading": "practice"}
    q = from_flat({"reading": "practice", "speed_delay": 0})
    assert q.reading.speed_delay_s == 0 and q.reading.current_delay == 1
    f = from_flat({"reading": "firmware"})
    assert f.reading.speed_delay_s == f.timing.Tsi and f.speed_delay_samples == 1
    assert f.reading.speed_measurement == "encoder" and f.reading.current_delay == 1
    assert q.updated({"Rs": 3.0}).reading == q.reading           # set values stay
    assert {n: getattr(PAPER.reading, n) for n in READING_OPTIONS} == preset_values("paper", PAPER.timing)


def test_encoder_tends_to_the_ideal_position_difference_as_counts_grow():
    """The encoder measurement is the position difference over Tsw of an
    angle quantised to 2 pi / counts: with 1e9 counts it is the ideal
    average (metrics within 1e-6 relative), with 2000 counts (a step of
    30 r/min in the measured speed) it is not."""
    base = {"speed_measurement": "average"}
    ideal = simulate(from_flat(base), schemes.scheme("manual", PAPER)).metrics
    fine = simulate(from_flat({"speed_measurement": "encoder", "encoder_counts": 10 ** 9}),
                    schemes.scheme("manual", PAPER)).metrics
    coarse = simulate(from_flat({"speed_measurement": "encoder", "encoder_counts": 2000}),
                      schemes.scheme("manual", PAPER)).metrics
    for k in ("overshoot_pct", "load_drop_rpm", "recovery_time_s"):
        assert fine[k] == pytest.approx(ideal[k], rel=1e-6)
    assert abs(coarse["load_drop_rpm"] / ideal["load_drop_rpm"] - 1) > 1e-2


def test_encoder_dither_is_not_called_an_oscillation():
    """With 10 000 counts the measured speed steps by 6 r/min and a stable
    loop dithers between steps: the status stays a settled one."""
    for name in ("manual", "matched", "optimized"):
        m = simulate(from_flat({"speed_measurement": "encoder"}),
                     schemes.scheme(name, PAPER)).metrics
        assert m["status"] in ("ok", "limited")


@pytest.mark.parametrize("setting, name", [("reading=lab", "reading"),
                                           ("encoder_counts=0", "encoder_counts"),
                                           ("encoder_counts=10.5", "encoder_counts"),
                                           ("speed_measurement=hall", "speed_measurement"),
                                           ("speed_delay_s=1.5e-4", "speed_delay_s"),
                                           ("speed_delay_s=-1e-4", "speed_delay_s"),
                                           ("speed_delay_s=2e-3", "speed_delay_s")])
def test_bad_reading_settings_exit_2(tmp_path, cli, setting, name):
    out = tmp_path / "run.csv"
    r = cli("simulate", "--scheme", "matched", "--set", setting, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0]
    assert not out.exists()
