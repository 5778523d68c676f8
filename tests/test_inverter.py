"""The switching inverter (spmsm.sim.inverter, inverter=switching): physics
checks against the definitions of PWM, dead time and the energy balance, and
its convergence to the paper's average model."""

import math

import numpy as np
import pytest

from spmsm.base.frames import dq_to_abc
from spmsm.model.parameters import PAPER, ParameterError, from_flat
from spmsm.sim import inverter
from spmsm.sim.run import simulate
from spmsm.studies import schemes

SWITCHING = {"inverter": "switching"}


def _period_mean_alpha_beta(edges, t0, Tp, Vdc, t_dead, currents):
    """Exact mean stationary-frame voltage over one period: the pole states
    are constant between consecutive instants, so integrate piece by piece."""
    bounds = np.empty(inverter.EDGES_PER_PERIOD + 2)
    n = inverter.piece_bounds(edges, t0, t0 + Tp, bounds)
    mean = np.zeros(2)
    for j in range(n):
        a, b = bounds[j], bounds[j + 1]
        s = [inverter.pole_state(0.5 * (a + b), edges[x], edges[3 + x], t_dead, currents[x])
             for x in range(3)]
        u_alpha, u_beta = inverter.alpha_beta(*s, Vdc)
        mean += (b - a) * np.array([u_alpha, u_beta])
    return mean / Tp


def test_volt_second_balance_of_svpwm_without_dead_time():
    """Over each carrier period the switched voltage averages to the command,
    for commands all over the linear range and two start times: achieved
    2e-13 of the linear-range limit Vdc/sqrt(3), bound 1e-12 (the target is
    1e-9)."""
    rng = np.random.default_rng(3)
    Vdc, Tp = 540.0, 1e-4
    u_lin = Vdc / math.sqrt(3.0)
    worst = 0.0
    for _ in range(500):
        mag, ang = u_lin * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        cmd = np.array([mag * math.cos(ang), mag * math.sin(ang)])
        t0 = rng.choice([0.0, 0.123456])
        edges = inverter.period_edges(*cmd, Vdc, t0, Tp, 0.0)
        mean = _period_mean_alpha_beta(edges, t0, Tp, Vdc, 0.0, (1.0, -1.0, 1.0))
        worst = max(worst, np.max(np.abs(mean - cmd)) / u_lin)
    assert worst < 1e-12


def test_closed_loop_phase_voltage_averages_to_its_reference_each_period():
    """In a closed-loop run without dead time, the phase-a voltage the motor
    gets, averaged over each carrier period, is the voltage the modulator was
    asked for: achieved 3.2e-12 of Vdc/sqrt(3), bound 1e-11."""
    params = from_flat({**SWITCHING, "t_dead": 0.0})
    run = simulate(params, schemes.scheme("matched", params))
    steps = params.steps_per_carrier
    tr = run.trace.iloc[:-1]                        # the last row holds for no time
    ua = tr.ua_V.to_numpy().reshape(-1, steps).mean(axis=1)
    ref = tr.ua_ref_V.to_numpy().reshape(-1, steps)
    assert np.all(ref == ref[:, :1])                # one reference per period
    u_lin = params.motor.Vdc / math.sqrt(3.0)
    assert np.max(np.abs(ua - ref[:, 0])) / u_lin < 1e-11
    assert np.max(np.abs(ref)) > 100.0              # a real voltage was asked for


@pytest.mark.parametrize("t_dead", [2e-6, 1e-6])
def test_dead_time_shifts_the_mean_phase_voltage_by_t_dead_f_pwm_vdc(t_dead):
    """At the rated load, in each period where no phase current changes
    sign, the mean error of each pole voltage is -sign(i_x) t_dead f_pwm Vdc;
    against the isolated neutral, phase a sees that minus the mean of the
    three.  Checked for every such period: achieved 1.6e-10 of
    t_dead f_pwm Vdc (the error is exact, not approximate, when no current
    crosses zero); bound 1e-9 (the target is 5 %)."""
    params = from_flat({**SWITCHING, "t_dead": t_dead})
    run = simulate(params, schemes.scheme("matched", params))
    tr, steps, h = run.trace, params.steps_per_carrier, params.timing.h
    k0, k1 = int(round(0.3 / h)), int(round(0.4 / h))
    w = tr.iloc[k0:k1]
    err = (w.ua_V - w.ua_ref_V).to_numpy().reshape(-1, steps).mean(axis=1)
    # the three phase currents at every plant step, from the dq currents and the angle
    i_d, i_q, i_a = w.id_A.to_numpy(), w.iq_A.to_numpy(), w.ia_A.to_numpy()
    theta_e = params.motor.p * w.theta_m_rad.to_numpy()
    currents = np.stack(dq_to_abc(i_d, i_q, theta_e), axis=1)
    assert np.allclose(currents[:, 0], i_a, atol=1e-9)
    per_period = currents.reshape(-1, steps, 3)
    clear = np.all(np.abs(per_period) > 0.5, axis=(1, 2))
    signs = np.sign(per_period[:, 0, :])
    unit = t_dead * params.inverter.f_pwm * params.motor.Vdc
    expected = -unit * (signs[:, 0] - signs.sum(axis=1) / 3.0)
    assert clear.sum() > 500                        # most periods of 0.1 s
    dev = np.abs(err[clear] - expected[clear]) / unit
    assert dev.max() < 1e-9


def test_sign_compensation_cancels_the_dead_time_error():
    """With dead_time_comp=sign the duty carries sign(i*) t_dead f_pwm: in the
    periods where the reference and the actual currents have the same sign,
    the mean phase error is gone: achieved 5.5e-11 of t_dead f_pwm Vdc,
    bound 1e-9."""
    params = from_flat({**SWITCHING, "dead_time_comp": "sign"})
    run = simulate(params, schemes.scheme("matched", params))
    tr, steps, h = run.trace, params.steps_per_carrier, params.timing.h
    k0, k1 = int(round(0.3 / h)), int(round(0.4 / h))
    w = tr.iloc[k0:k1]
    err = (w.ua_V - w.ua_ref_V).to_numpy().reshape(-1, steps).mean(axis=1)
    theta_e = params.motor.p * w.theta_m_rad.to_numpy()
    currents = np.stack(dq_to_abc(w.id_A.to_numpy(), w.iq_A.to_numpy(), theta_e),
                        axis=1).reshape(-1, steps, 3)
    clear = np.all(np.abs(currents) > 0.5, axis=(1, 2))
    unit = params.inverter.t_dead * params.inverter.f_pwm * params.motor.Vdc
    assert clear.sum() > 500
    assert np.max(np.abs(err[clear])) / unit < 1e-9


@pytest.mark.parametrize("options", [{"t_dead": 2e-6}, {"t_dead": 0.0},
                                     {"dead_time_comp": "sign"}],
                         ids=["dead_time", "ideal", "compensated"])
def test_energy_balance_of_the_switching_model(options):
    """DC-link energy (Vdc sum s_x i_x over the switch states) = copper loss
    + load work + friction + change of stored energy (3/4 (L_d i_d^2 + L_q
    i_q^2) + J w^2/2), over the whole run.  Each integral is taken by RK4's own
    weights over each piece between switching instants, so the residual is
    RK4's error: 4.5e-10 to 5.6e-10 relative; bound 1e-9 (the target is
    0.1 %)."""
    params = from_flat({**SWITCHING, **options})
    run = simulate(params, schemes.scheme("matched", params))
    m, tr, motor = run.metrics, run.trace, params.motor

    def stored(k):
        return (0.5 * motor.J * tr.omega_m.iloc[k] ** 2
                + 0.75 * (motor.Ld * tr.id_A.iloc[k] ** 2 + motor.Lq * tr.iq_A.iloc[k] ** 2))
    e_out = (m["energy_copper_J"] + m["energy_load_J"] + m["energy_friction_J"]
             + stored(-1) - stored(0))
    assert m["energy_dc_J"] > 100.0
    assert abs(m["energy_dc_J"] - e_out) / m["energy_dc_J"] < 1e-9


def test_average_model_reports_no_switching_energies():
    m = simulate(PAPER).metrics
    assert math.isnan(m["energy_dc_J"])


CONVERGENCE_METRICS = ("overshoot_pct", "load_drop_rpm", "recovery_time_s")


def test_switching_model_converges_to_the_average_model():
    """Without dead time, overshoot, load drop and recovery time of the
    switching model approach the average model's as f_pwm rises (10, 20, 40
    kHz: 1, 2, 4 carrier periods per current update, the controller
    unchanged, h = 1/(5 f_pwm) in both models).  Achieved: 2.1e-4, 9.6e-5,
    1.3e-5 relative; bound 3e-5 at 40 kHz (the target is 1 %)."""
    worst = []
    for f_pwm in (10e3, 20e3, 40e3):
        common = {"h": 1.0 / (5.0 * f_pwm)}
        avg = from_flat(common)
        sw = from_flat({**common, **SWITCHING, "t_dead": 0.0, "f_pwm": f_pwm})
        a = simulate(avg, schemes.scheme("matched", avg)).metrics
        b = simulate(sw, schemes.scheme("matched", sw)).metrics
        worst.append(max(abs(b[k] - a[k]) / abs(a[k]) for k in CONVERGENCE_METRICS))
    assert worst[2] < worst[1] < worst[0]
    assert worst[2] < 3e-5


@pytest.mark.parametrize("setting, fragment", [
    ("f_pwm=5000", "f_pwm"),                   # half a carrier period per update
    ("f_pwm=30000", "f_pwm"),                  # carrier period not a multiple of h
    ("t_dead=2e-5", "t_dead"),                 # a fifth of the carrier period
    ("t_dead=-1e-6", "t_dead"),
    ("dead_time_comp=full", "dead_time_comp"),
])
def test_bad_inverter_settings_exit_2_with_one_line(tmp_path, cli, setting, fragment):
    out = tmp_path / "run.csv"
    proc = cli("simulate", "--scheme", "matched", "--set", "inverter=switching",
               "--set", setting, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]
    assert not out.exists()


def test_inverter_choice_is_checked():
    with pytest.raises(ParameterError, match="inverter"):
        from_flat({"inverter": "pwm"})


def test_rated_ripple_fundamental_is_the_dq_current_magnitude():
    """With the amplitude-invariant transform the phase current's
    fundamental equals the mean |i_dq| (achieved 4e-5, bound 1e-4); the ripple
    and the THD are small but not zero, and the dead time adds to both."""
    from spmsm.studies import inverter_check
    sw = from_flat(SWITCHING)
    ripple = inverter_check.rated_ripple(sw)
    t0, t1 = ripple.window
    tr = ripple.run.trace
    w = tr[(tr.t_s >= t0) & (tr.t_s < t1)]
    magnitude = np.hypot(w.id_A, w.iq_A).mean()
    assert abs(ripple.i_fund_A - magnitude) / magnitude < 1e-4
    ideal = inverter_check.rated_ripple(from_flat({**SWITCHING, "t_dead": 0.0}))
    assert 0.1 < ideal.i_ripple_pp_A < ripple.i_ripple_pp_A
    assert 0.0 < ideal.i_thd_pct < ripple.i_thd_pct < 5.0
