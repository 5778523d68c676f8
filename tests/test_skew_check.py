"""The skew factors' predictions of spmsm.fe.skew_check on waveforms whose
harmonics are known (the FE identity itself is tests/test_fe_maps.py's and
the FE chapter's); well under 1 s."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from spmsm.fe.skew import skew_factor, skew_factor_slices
from spmsm.fe.skew_check import predicted_cogging, predicted_emf, skew_comparison

P, SLOTS, SKEW, SLICES = 2, 24, 15.0, 5
PER_TURN = math.lcm(SLOTS, 2 * P)                                   # 24 cogging periods per turn


def _emf(n=720, amps=((1, 100.0), (5, 6.0), (7, 4.0), (11, 1.0))):
    x = np.arange(n) * 2 * math.pi / n
    return sum(a * np.sin(h * x + 0.2 * h) for h, a in amps)


def _cogging(n=60, amps=((1, 1.0), (2, 0.4), (5, 0.05))):
    x = np.arange(n) * 2 * math.pi / n
    return 0.01 + sum(a * np.cos(m * x + 0.3 * m) for m, a in amps)


def test_the_emf_prediction_scales_each_harmonic_by_its_factor():
    """E1 falls by the fundamental's factor (nu = p); the THD is that of the
    harmonics each times its own factor (nu = h p), computed by hand here
    for the 5th, 7th and 11th."""
    a = math.radians(SKEW)
    got = predicted_emf(_emf(), P, SKEW, SLICES)
    for i, k in enumerate((lambda nu: skew_factor_slices(nu, a, SLICES),
                           lambda nu: skew_factor(nu, a))):
        k1 = abs(k(P))
        assert got["E1_rms_V"][i] == pytest.approx(100.0 * k1 / math.sqrt(2), rel=1e-12)
        thd = 100 * math.sqrt(sum((v * k(h * P)) ** 2 for h, v in ((5, 6.0), (7, 4.0),
                                                                   (11, 1.0)))) / (100.0 * k1)
        assert got["emf_thd_pct"][i] == pytest.approx(thd, rel=1e-10)


def test_one_cogging_period_of_skew_keeps_only_every_nth_line_in_slices():
    """Skewed by one cogging period, the continuous skew cancels every line
    (the mean is kept); 5 slices cancel lines 1 and 2 and keep line 5 whole:
    the prediction is the mean plus line 5, to rounding."""
    n1, cont = predicted_cogging(_cogging(), PER_TURN, SKEW, SLICES)
    assert np.ptp(cont) < 1e-12 and np.allclose(cont, 0.01, atol=1e-12)
    x = np.arange(60) * 2 * math.pi / 60
    assert np.allclose(n1, 0.01 + 0.05 * np.cos(5 * x + 1.5), atol=1e-12)


def _result(skew_deg, e_a, cog, T, ripple):
    amp = 2 * np.abs(np.fft.rfft(e_a)) / len(e_a)
    scalars = {"E1_rms_V": amp[1] / math.sqrt(2),
               "emf_thd_pct": 100 * math.sqrt(float(np.sum(amp[2:] ** 2))) / amp[1],
               "cogging_pp_Nm": float(np.ptp(cog)), "torque_rated_Nm": T,
               "ripple_rated_pct": ripple}
    return SimpleNamespace(inputs={"skew_deg": skew_deg, "skew_slices": SLICES},
                           emf={"e_a": e_a}, cog={"torque_Nm": cog}, scalars=scalars)


def test_the_comparison_puts_the_fe_beside_the_predictions_and_refuses_a_swap():
    """A "skewed" result made exactly as the slices predict agrees with the
    prediction to rounding at no load; the torque row's prediction is the
    unskewed torque times the fundamental's factor; the ripple has none; the
    lines the slices keep are 5 and 10.  Unskewed and skewed swapped is a
    ValueError."""
    a = math.radians(SKEW)
    k1 = skew_factor_slices(P, a, SLICES)
    e0, c0 = _emf(), _cogging()
    e1 = _emf(amps=tuple((h, v * skew_factor_slices(h * P, a, SLICES))
                         for h, v in ((1, 100.0), (5, 6.0), (7, 4.0), (11, 1.0))))
    c1 = predicted_cogging(c0, PER_TURN, SKEW, SLICES)[0]
    flat = _result(0.0, e0, c0, 9.5, 26.0)
    skewed = _result(SKEW, e1, c1, 9.5 * k1 * 0.9998, 2.8)
    t = skew_comparison(flat, skewed, P, SLOTS)
    assert t["fe_vs_slices_pct"].iloc[:3].abs().max() < 1e-9
    torque = t.loc["mean torque at rated current (N m)"]
    assert torque["predicted, slices"] == pytest.approx(9.5 * k1, rel=1e-14)
    assert torque["fe_vs_slices_pct"] == pytest.approx(-0.02, rel=1e-6)
    assert np.isnan(t.loc["torque ripple at rated current, p-p / mean (%)", "predicted, slices"])
    assert t.attrs["kept_cogging_lines"] == [5, 10] and t.attrs["k1_slices"] == pytest.approx(k1)
    with pytest.raises(ValueError, match="unskewed"):
        skew_comparison(skewed, flat, P, SLOTS)
