"""The ``designed`` scheme closed-form, delay-aware tuning.

The formulas are checked against the textbook rules written out here, not by
calling the code under test: the modulus optimum (Betragsoptimum) for the
current loop and Kessler's symmetric optimum for the speed loop, each on the
small time constants of the reading (:mod:`spmsm.control.design`).  Then the
exact discrete margins of the result under each named reading, and one run.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import spmsm
from spmsm.cli import build_parser
from spmsm.control import design, loop_analysis, loops, tuning
from spmsm.model.parameters import PAPER, READINGS
from spmsm.paper import inputs
from spmsm.sim import status
from spmsm.sim.run import simulate
from spmsm.studies import schemes

ROOT = Path(__file__).resolve().parents[1]
SERVO = spmsm.load_parameters(ROOT / "examples" / "servo_1kw.yaml")
MOTORS = {"paper": PAPER, "servo_1kw": SERVO}

PM_MIN_DEG, GM_MIN_DB, MS_MAX = 45.0, 6.0, 2.0
"""The shipping bounds, for both loops."""


def textbook(params) -> dict[str, float]:
    """The design written out from the textbook rules (module docstring of
    :mod:`spmsm.control.design`), from the raw parameters of ``params``."""
    m, t, r = params.motor, params.timing, params.reading
    T_si = r.current_delay * t.Tsi + t.Tsi / 2               # computation + ZOH
    Kpi = m.Lq / (2 * T_si)                                   # modulus optimum
    Kii = Kpi / (m.Lq / m.Rs)                                 # T_i = L/R
    averaged = r.speed_measurement in ("average", "encoder")
    T_sw = 2 * T_si + r.speed_delay_s + (t.Tsw / 2 if averaged else 0.0) + t.Tsw / 2
    K_t = 1.5 * m.p * m.psi_f                                 # Eq. 11
    a = 2.0
    Kpw = m.J / (a * K_t * T_sw)                              # symmetric optimum
    Kiw = Kpw / (a ** 2 * T_sw)
    return {"Kpi": Kpi, "Kii": Kii, "Kpw": Kpw, "Kiw": Kiw, "T_sigma_i": T_si,
            "T_sigma_w": T_sw}


@pytest.mark.parametrize("reading", READINGS)
@pytest.mark.parametrize("motor", MOTORS)
def test_designed_is_the_textbook_rule(motor, reading):
    params = MOTORS[motor].updated({"reading": reading})
    want = textbook(params)
    got = design.design(params)
    for name in ("Kpi", "Kii", "Kpw", "Kiw"):
        assert getattr(got.gains, name) == pytest.approx(want[name], rel=1e-12, abs=0), name
    assert got.T_sigma_i_s == pytest.approx(want["T_sigma_i"], rel=1e-12, abs=0)
    assert got.T_sigma_w_s == pytest.approx(want["T_sigma_w"], rel=1e-12, abs=0)
    assert design.designed(params) == got.gains
    assert schemes.scheme("designed", params) == got.gains


def test_the_designed_numbers_meet_the_shipping_bounds():
    """Paper's motor: Kpi = L/(3 Tsi) with one sample of computation delay,
    L/Tsi without; T_sigma,w = 0.3 + 1 + 0.5 + 0.5 = 2.3 ms for the practice
    reading, Kpw = J/(2 K_t 2.3 ms), Kiw = Kpw/(4 x 2.3 ms)."""
    L, Tsi = 8.2e-3, 100e-6
    practice = design.design(PAPER.updated({"reading": "practice"}))
    assert practice.gains.Kpi == pytest.approx(L / (3 * Tsi), rel=1e-12)    # 27.3 V/A
    assert design.designed(PAPER).Kpi == pytest.approx(L / Tsi, rel=1e-12)  # 82 V/A
    s = practice.speed
    assert (s.current_loop_s, s.iq_delay_s, s.measurement_s, s.hold_s) == pytest.approx(
        (0.3e-3, 1e-3, 0.5e-3, 0.5e-3), rel=1e-12)
    assert practice.T_sigma_w_s == pytest.approx(2.3e-3, rel=1e-12)
    assert practice.gains.Kpw == pytest.approx(0.2717, abs=1e-4)
    assert practice.gains.Kiw == pytest.approx(29.54, abs=1e-2)
    firmware = design.design(PAPER.updated({"reading": "firmware"}))
    assert firmware.T_sigma_w_s == pytest.approx(0.3e-3 + 0.1e-3 + 0.5e-3 + 0.5e-3, rel=1e-12)


def test_eq13_is_the_modulus_optimum_with_T_sigma_Tsi():
    """The paper's Kpi = 0.5 L/Tsi is L/(2 T_sigma,i) with T_sigma,i = Tsi,
    with the same pole-zero cancellation Kii = Kpi R/L."""
    m, Tsi = PAPER.motor, PAPER.timing.Tsi
    Kpi, Kii = tuning.current_loop_gains(PAPER)
    assert Kpi == pytest.approx(m.Lq / (2 * Tsi), rel=1e-12)
    assert Kii / Kpi == pytest.approx(m.Rs / m.Lq, rel=1e-12)


def test_the_symmetric_optimum_parameter():
    """Crossover 1/(a T_sigma,w), integral time a^2 T_sigma,w, and the
    continuous phase margin arctan((a^2 - 1)/(2 a)): 36.87 deg at a = 2,
    45 deg at a = 1 + sqrt(2); a <= 1 has none and is refused."""
    params = PAPER.updated({"reading": "practice"})
    T, J, K_t = 2.3e-3, PAPER.motor.J, 0.96
    for a in (1.5, 2.0, 1 + math.sqrt(2), 3.0):
        s = design.design(params, a).speed
        assert s.Kpw == pytest.approx(J / (a * K_t * T), rel=1e-12)
        assert s.Kiw == pytest.approx(J / (a ** 3 * K_t * T ** 2), rel=1e-12)
        assert K_t * s.Kpw / J == pytest.approx(s.crossover_rad_s, rel=1e-12)
        # the loop K_t Kpw (1 + s Ti)/(J Ti s^2 (1 + s T)) has unit gain at the crossover
        w = s.crossover_rad_s
        loop = K_t * s.Kpw * (1 + 1j * w * s.T_i_s) / (J * s.T_i_s * (1j * w) ** 2
                                                        * (1 + 1j * w * T))
        assert abs(loop) == pytest.approx(1.0, rel=1e-12)
        assert 180 + math.degrees(math.atan2(loop.imag, loop.real)) == pytest.approx(
            s.phase_margin_deg, rel=1e-9)
    assert design.design(params).speed.phase_margin_deg == pytest.approx(36.870, abs=1e-3)
    assert design.design(params, 1 + math.sqrt(2)).speed.phase_margin_deg == pytest.approx(45.0)
    for bad in (1.0, 0.5, math.nan):
        with pytest.raises(ValueError, match="above 1"):
            design.designed(params, bad)


SPEED_PM_DEG = {"paper": 40.4768, "firmware": 36.7046, "practice": 35.7305}
"""The exact discrete phase margin of the designed speed loop, designed for
and measured under each reading (paper's motor)."""


def _figures(params, gains):
    c, s = loops.current_margins(params, gains), loops.speed_margins(params, gains)
    ms = {loop: loop_analysis.sensitivity(params, gains, loop).attrs["Ms"]
          for loop in ("current", "speed")}
    return c, s, ms


@pytest.mark.parametrize("reading", READINGS)
def test_margins_of_the_design_for_each_reading(reading):
    """Designed for a reading, measured under it (exact discrete loops).

    What holds, under every reading: both loops stable; current loop
    PM >= 45 deg, GM >= 6 dB, Ms <= 2; speed loop GM >= 6 dB and Ms <= 2.

    What does not: the speed loop's phase margin, 35.7 to 40.5 deg, below
    45 deg under all three.  That is the symmetric optimum itself: with the
    classic a = 2 it has arctan(3/4) = 36.9 deg in continuous time by
    construction (Kessler's tuning trades damping for a fast load response).
    The sampled loop differs by a few degrees: the pure delays lumped into
    T_sigma,w cost more phase than the first-order lag that stands for them
    (0.5 rad against arctan 0.5 at omega T_sigma,w = 1/2), and the
    backward-Euler speed integrator leads the ideal one by omega Tsw/2, most
    for the paper's reading, whose crossover is highest (about 1070 rad/s,
    omega Tsw about 1): with a trapezoidal speed integrator the three are
    38.5, 35.6 and 35.0 deg.  a = 1 + sqrt(2) gives 45 deg in continuous time at
    the cost of a slower speed loop (the test above).

    The current loop designed for the paper's reading (no computation
    delay, Kpi = L/Tsi) meets its bounds narrowly: its cancelled discrete loop
    is Kpi Tsi/(L (z - 1)), whose gain at z = -1 is 1/2, so GM is about
    20 log10 2 = 6.0 dB (6.17 measured) and Ms about 1.97.
    """
    params = PAPER.updated({"reading": reading})
    c, s, ms = _figures(params, design.designed(params))
    assert c.stable and s.stable
    assert c.phase_margin_deg >= PM_MIN_DEG
    assert c.gain_margin_dB >= GM_MIN_DB
    assert ms["current"] <= MS_MAX
    assert s.gain_margin_dB >= GM_MIN_DB
    assert ms["speed"] <= MS_MAX
    assert s.phase_margin_deg < PM_MIN_DEG
    assert s.phase_margin_deg == pytest.approx(SPEED_PM_DEG[reading], abs=2e-3)
    if reading == "paper":
        assert c.gain_margin_dB == pytest.approx(6.174, abs=2e-3)
        assert ms["current"] == pytest.approx(1.966, abs=2e-3)


def test_the_practice_design_under_the_other_readings():
    """The gains designed for the longest delays keep every bound under the
    shorter ones (speed PM 57.0 deg under paper, 48.5 deg under firmware),
    where the design for the paper's reading loses the current loop
    (PM 1.7 deg under firmware and practice) and, under practice, the speed
    loop too."""
    gains = design.designed(PAPER.updated({"reading": "practice"}))
    for reading in ("paper", "firmware"):
        c, s, ms = _figures(PAPER.updated({"reading": reading}), gains)
        assert min(c.phase_margin_deg, s.phase_margin_deg) >= PM_MIN_DEG, reading
        assert min(c.gain_margin_dB, s.gain_margin_dB) >= GM_MIN_DB, reading
        assert max(ms.values()) <= MS_MAX, reading
    paper_gains = design.designed(PAPER)
    practice = PAPER.updated({"reading": "practice"})
    assert loops.current_margins(practice, paper_gains).phase_margin_deg < 5.0
    assert not loops.speed_margins(practice, paper_gains).stable


def test_the_practice_design_runs_under_practice():
    params = PAPER.updated({"reading": "practice"})
    run = simulate(params, schemes.scheme("designed", params))
    assert status.is_valid(run.status), run.status
    assert run.metrics["status"] in (status.OK, status.LIMITED)


def test_designed_is_a_scheme_but_not_one_of_the_papers():
    assert schemes.SCHEMES == ("manual", "matched", "optimized")
    assert schemes.ALL_SCHEMES == (*schemes.SCHEMES, "designed") == inputs.ALL_SCHEMES
    assert set(schemes.schemes(PAPER)) == set(schemes.SCHEMES)
    text = schemes.designed_origin(PAPER.updated({"reading": "practice"}))
    assert "2.3 ms" in text and "0.15 ms" in text
    with pytest.raises(ValueError, match="designed"):
        schemes.scheme("best", PAPER)


def test_the_command_line_takes_designed(cli, tmp_path):
    args = build_parser().parse_args(["worst-case", "--scheme", "designed", "--out", "w.json"])
    assert args.scheme == "designed"
    out = tmp_path / "run.csv"
    r = cli("simulate", "--scheme", "designed", "--set", "reading=practice", "--out", out)
    assert r.returncode == 0, r.stderr
    assert out.exists() and '"status": "ok"' in r.stdout
