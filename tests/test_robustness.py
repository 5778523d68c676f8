"""Worst case, Monte Carlo and the finite-element inductances (spmsm.robustness)
and their commands (spmsm.cli_robustness)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import run_cli

from spmsm.cli.common import to_json
from spmsm.studies import robustness
from spmsm.studies import tables
from spmsm.control import tuning
from spmsm.studies import schemes
from spmsm.model.parameters import PAPER
from spmsm.studies.robustness import PAPER_BOX, Box
from spmsm.sim.batch import simulate_batch
from spmsm.sim.run import TABLE5_METRICS

ROOT = Path(__file__).resolve().parents[1]

MEDIAN_TOLERANCE = 0.02
"""Two seeds' medians of every Table 5 metric agree within 2 % at 2000
samples (the standard error of a median there is below 0.3 %)."""


def spmsm(*args, cwd=None):
    """``python -m spmsm *args``, in this process (:func:`conftest.run_cli`)."""
    return run_cli(*args, cwd=cwd or ROOT)


def spmsm_process(*args, cwd=None):
    """``python -m spmsm *args`` in a new process."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "spmsm", *args], capture_output=True,
                          text=True, cwd=cwd or ROOT, env=env, timeout=300)


def corner_badness(scheme: str, objective: str) -> np.ndarray:
    """The 16 corners of the paper's box simulated on their own."""
    corners = PAPER_BOX.corners()
    assert corners.shape == (16, 4)
    gains = schemes.scheme(scheme, PAPER)
    df = simulate_batch(PAPER, [gains] * len(corners),
                        [PAPER_BOX.perturbation(c) for c in corners])
    return robustness.badness(df, objective)


# -- worst case -------------------------------------------------------------------
@pytest.fixture(scope="module")
def matched_worst():
    return robustness.worst_cases(PAPER, "matched", progress=False)


@pytest.mark.parametrize("objective", robustness.OBJECTIVES)
def test_worst_case_is_at_least_as_bad_as_every_corner(matched_worst, objective):
    wc = matched_worst[objective]
    corners = corner_badness("matched", objective)
    assert np.all(np.isfinite(corners))
    assert wc.value >= corners.max()
    assert wc.value >= wc.grid_value
    assert wc.metrics[objective] == pytest.approx(wc.value, rel=0, abs=0)
    for name, (lo, hi) in PAPER_BOX.ranges.items():
        assert lo <= wc.factors[name] <= hi


def test_worst_case_drop_exceeds_nominal_and_combined(matched_worst):
    wc = matched_worst["load_drop_rpm"]
    nominal = simulate_batch(PAPER, [tuning.matched(PAPER)]).loc[0, "load_drop_rpm"]
    assert wc.nominal["load_drop_rpm"] == pytest.approx(nominal, rel=1e-12)
    assert wc.value > nominal
    combined = simulate_batch(PAPER, [tuning.matched(PAPER)], [tables.COMBINED])
    assert wc.combined["metrics"]["load_drop_rpm"] == pytest.approx(
        combined.loc[0, "load_drop_rpm"], rel=1e-12)
    assert wc.combined["factors"] == tables.COMBINED
    assert wc.value >= wc.combined["metrics"]["load_drop_rpm"]
    rec = matched_worst["recovery_time_s"]
    assert rec.value >= wc.combined["metrics"]["recovery_time_s"]


def test_worst_case_reports_an_unstable_plant_without_crashing():
    box = Box({"Ldq": (0.2, 1.0)})          # L at 20 % of the tuning value: current loop diverges
    wc = robustness.worst_case(PAPER, "matched", "recovery_time_s", box, progress=False)
    assert wc.metrics["status"] == "unstable"
    assert math.isinf(wc.value) and wc.factors == {"Ldq": 0.2}
    assert wc.grid_unstable >= 1
    d = wc.as_dict()
    assert math.isinf(d["value"]) and d["status"] == "unstable"
    assert json.loads(to_json(d))["value"] is None      # the command line writes null


def test_worst_case_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown scheme"):
        robustness.worst_case(PAPER, "nope", "load_drop_rpm")
    with pytest.raises(ValueError, match="unknown objective"):
        robustness.worst_case(PAPER, "matched", "F")


# -- Monte Carlo ---------------------------------------------------------------------
def test_montecarlo_same_seed_same_frame_whatever_workers_and_chunks():
    a = robustness.montecarlo(PAPER, 150, 11, workers=1, progress=False)
    b = robustness.montecarlo(PAPER, 150, 11, progress=False)
    c = robustness.montecarlo(PAPER, 150, 11, chunk_size=7, progress=False)
    pd.testing.assert_frame_equal(a.frame, b.frame, check_exact=True)
    pd.testing.assert_frame_equal(a.frame, c.frame, check_exact=True)
    assert a.summary == b.summary == c.summary
    d = robustness.montecarlo(PAPER, 150, 12, progress=False)
    assert not np.array_equal(a.frame["Rs"], d.frame["Rs"])


def test_montecarlo_plants_are_shared_and_inside_the_box():
    mc = robustness.montecarlo(PAPER, 40, 5, progress=False)
    f = mc.frame
    assert len(f) == 3 * 40 and list(f["scheme"].unique()) == list(schemes.SCHEMES)
    per_scheme = [g[list(PAPER_BOX.names)].to_numpy() for _, g in f.groupby("scheme")]
    for other in per_scheme[1:]:
        assert np.array_equal(per_scheme[0], other)
    for name, (lo, hi) in PAPER_BOX.ranges.items():
        assert f[name].between(lo, hi).all()
    # a draw is a prefix of a larger draw with the same seed
    assert np.array_equal(robustness.draw_plants(10, 5), robustness.draw_plants(40, 5)[:10])
    # one sample's metrics are those of that plant simulated alone
    row = f[(f["scheme"] == "matched") & (f["sample"] == 3)].iloc[0]
    alone = simulate_batch(PAPER, [tuning.matched(PAPER)],
                           [{n: row[n] for n in PAPER_BOX.names}]).iloc[0]
    assert row["load_drop_rpm"] == alone["load_drop_rpm"]
    # Table 6's ordering over the whole box: every matched drop below every manual drop
    drops = f.groupby("scheme")["load_drop_rpm"]
    assert drops.max()["matched"] < drops.min()["manual"]
    assert mc.summary["schemes"]["matched"]["load_drop_rpm"]["p95"] < \
        mc.summary["schemes"]["manual"]["load_drop_rpm"]["p5"]


@pytest.fixture(scope="module")
def two_seeds():
    kw = dict(schemes=("matched",), progress=False)
    return (robustness.montecarlo(PAPER, 2000, 1, **kw),
            robustness.montecarlo(PAPER, 2000, 2, **kw))


def test_montecarlo_medians_of_two_seeds_agree(two_seeds):
    a, b = two_seeds
    for scheme in ("matched",):
        for m in TABLE5_METRICS:
            ma = a.summary["schemes"][scheme][m]["median"]
            mb = b.summary["schemes"][scheme][m]["median"]
            assert abs(ma - mb) <= MEDIAN_TOLERANCE * abs(ma), (scheme, m, ma, mb)


def test_montecarlo_summary_percentiles_ordered_and_shares(two_seeds):
    for mc in two_seeds:
        for scheme, s in mc.summary["schemes"].items():
            assert 0.0 <= s["share_unstable"] <= 1.0
            assert 0.0 <= s["share_not_settled"] <= 1.0
            for m in robustness.METRIC_COLUMNS:
                q = s[m]
                assert q["p5"] <= q["median"] <= q["p95"], (scheme, m)
                g = mc.frame.loc[mc.frame["scheme"] == scheme, m]
                assert q["median"] == pytest.approx(float(np.nanmedian(g)), rel=1e-12)


def test_montecarlo_rejects_bad_counts():
    from spmsm.model.parameters import ParameterError
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ParameterError, match="samples"):
            robustness.montecarlo(PAPER, bad, 1)
    with pytest.raises(ParameterError, match="seed"):
        robustness.montecarlo(PAPER, 5, -1)


# -- finite-element inductances --------------------------------------------------------
@pytest.fixture(scope="module")
def fe():
    return robustness.fe_inductance_study(PAPER)


def test_fe_retuned_matched_gain_follows_eq13(fe):
    Tsi = PAPER.timing.Tsi
    g = fe.gains.loc[("fe_retuned", "matched")]
    assert g["Kpi"] == pytest.approx(0.5 * 14.1e-3 / Tsi, rel=1e-12)        # Eq. 13: 70.5 V/A
    assert g["Kii"] == pytest.approx(g["Kpi"] * PAPER.motor.Rs / 14.1e-3, rel=1e-12)
    assert fe.gains.loc[("fe_plant", "matched"), "Kpi"] == pytest.approx(41.0)
    assert g["Kpw"] == pytest.approx(fe.gains.loc[("paper", "matched"), "Kpw"])


def test_fe_tables_shape_and_plant_only_variant(fe):
    assert list(fe.table5.index.names) == ["variant", "scheme"]
    assert list(fe.table6.index.names) == ["variant", "case"]
    assert set(fe.table5.index.get_level_values(0)) == set(robustness.FE_VARIANTS)
    assert len(fe.table6.loc["fe_plant"]) == len(tables.PERTURBATION_CASES)
    direct = simulate_batch(PAPER, [tuning.matched(PAPER)],
                            [{"Ld": 13.0 / 8.2, "Lq": 14.1 / 8.2}]).iloc[0]
    assert fe.table5.loc[("fe_plant", "matched"), "load_drop_rpm"] == pytest.approx(
        direct["load_drop_rpm"], rel=1e-12)
    assert fe.table5.loc[("paper", "matched"), "load_drop_rpm"] != pytest.approx(
        direct["load_drop_rpm"], rel=1e-3)
    # Table 6 of the FE plant: the nominal row is the FE plant itself
    assert fe.table6.loc[("fe_plant", "nominal"), "matched_drop_rpm"] == pytest.approx(
        direct["load_drop_rpm"], rel=1e-12)


def test_fe_docstring_claims_hold(fe):
    findings = robustness.fe_findings(fe)
    assert findings and all(findings.values()), [k for k, v in findings.items() if not v]
    t5 = fe.table5
    # drops grow with the FE plant, and re-tuning recovers part of it (docstring)
    for scheme in ("manual", "matched", "optimized"):
        assert t5.loc[("fe_plant", scheme), "load_drop_rpm"] > t5.loc[("paper", scheme),
                                                                       "load_drop_rpm"]
    assert (t5.loc[("paper", "matched"), "load_drop_rpm"]
            < t5.loc[("fe_retuned", "matched"), "load_drop_rpm"]
            < t5.loc[("fe_plant", "matched"), "load_drop_rpm"])


# -- command line ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def worst_manual(tmp_path_factory):
    out = tmp_path_factory.mktemp("wc") / "worst.json"
    r = spmsm("worst-case", "--scheme", "manual", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text()), json.loads(r.stdout.strip().splitlines()[-1])


def test_cli_worst_case_json(worst_manual):
    doc, line = worst_manual
    assert doc["scheme"] == "manual"
    assert set(doc["objectives"]) == set(robustness.OBJECTIVES)
    for obj, entry in doc["objectives"].items():
        assert set(entry["factors"]) == set(PAPER_BOX.names)
        assert entry["status"] == entry["metrics"]["status"]
        assert set(robustness.METRIC_COLUMNS) <= set(entry["metrics"])
        assert entry["combined"]["factors"] == tables.COMBINED
        assert obj in entry["combined"]["metrics"]
        assert entry["value"] >= corner_badness("manual", obj).max()
        assert line[obj]["value"] == entry["value"]
    assert "grid" in doc["method"]


def test_cli_montecarlo_csv_and_summary(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    r1 = spmsm("montecarlo", "--samples", "12", "--seed", "4", "--workers", "1",
               "--out", str(a))
    r2 = spmsm("montecarlo", "--samples", "12", "--seed", "4", "--no-progress", "--out", str(b))
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    assert a.read_bytes() == b.read_bytes()
    df = pd.read_csv(a)
    assert list(df.columns) == ["sample", "scheme", "Rs", "Ldq", "psi_f", "J", "status",
                                *robustness.METRIC_COLUMNS]
    assert len(df) == 36
    summary = json.loads(r1.stdout.strip().splitlines()[-1])
    assert summary["samples"] == 12 and summary["seed"] == 4 and summary["runs"] == 36
    assert set(summary["schemes"]) == set(schemes.SCHEMES)
    q = summary["schemes"]["matched"]["load_drop_rpm"]
    assert q["p5"] <= q["median"] <= q["p95"]
    api = robustness.montecarlo(PAPER, 12, 4, progress=False).frame
    assert np.allclose(df["load_drop_rpm"], api["load_drop_rpm"], rtol=1e-9, atol=0)


def test_cli_montecarlo_on_a_dask_scheduler_matches_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = tmp_path / "local.csv"
    remote = tmp_path / "remote.csv"
    assert spmsm("montecarlo", "--samples", "8", "--seed", "9", "--out",
                 str(local)).returncode == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        r = spmsm("montecarlo", "--samples", "8", "--seed", "9", "--scheduler",
                  cluster.scheduler_address, "--out", str(remote))
    assert r.returncode == 0, r.stderr
    assert local.read_bytes() == remote.read_bytes()


def test_cli_fe_inductance_writes_tables(tmp_path):
    r = spmsm("fe-inductance", "--out", str(tmp_path / "fe"))
    assert r.returncode == 0, r.stderr
    for v in robustness.FE_VARIANTS:
        t5 = pd.read_csv(tmp_path / "fe" / f"table5_{v}.csv", index_col=0)
        assert list(t5.index) == list(schemes.ALL_SCHEMES)   # the four, designed re-derived per variant
        assert list(t5.columns) == ["status", *TABLE5_METRICS]
        t6 = pd.read_csv(tmp_path / "fe" / f"table6_{v}.csv", index_col=0)
        assert list(t6.index) == list(tables.PERTURBATION_CASES)
    assert json.loads(r.stdout.strip().splitlines()[-1])["all_findings_hold"] is True


BAD_INPUT = [
    (("montecarlo", "--samples", "0", "--seed", "1"), "--samples"),
    (("montecarlo", "--samples", "abc", "--seed", "1"), "--samples"),
    (("montecarlo", "--samples", "2.5", "--seed", "1"), "--samples"),
    (("montecarlo", "--samples", "5", "--seed", "-1"), "--seed"),
    (("montecarlo", "--samples", "5", "--seed", "x"), "--seed"),
    (("montecarlo", "--samples", "5", "--seed", "1", "--workers", "0"), "--workers"),
    (("montecarlo", "--samples", "5", "--seed", "1", "--scheduler", "tcp://127.0.0.1:9"),
     "--scheduler"),
    (("montecarlo", "--samples", "5", "--seed", "1", "--scheduler", "not an address"),
     "--scheduler"),
    (("montecarlo", "--samples", "5", "--seed", "1", "--set", "Rs=-2"), "Rs"),
    (("worst-case", "--scheme", "nope"), "--scheme"),
    (("worst-case", "--scheme", "matched", "--workers", "0"), "--workers"),
    (("worst-case", "--scheme", "matched", "--workers", "1", "--scheduler",
      "tcp://127.0.0.1:9"), "--workers"),
    (("worst-case", "--scheme", "matched", "--scheduler", "tcp://127.0.0.1:9"), "--scheduler"),
    (("worst-case", "--scheme", "matched", "--set", "J=abc"), "J"),
    (("fe-inductance", "--set", "Lq=0"), "Lq"),
]
"""Every bad-input rule of the three commands, with the option the message names."""

SUBPROCESS_BAD = (3, 6)
"""The subset also run as a user would, in a new process: a bad option
value and an unreachable scheduler (every case runs in this process
above; tests/test_cli.py runs more in new processes)."""


@pytest.mark.parametrize("args,option", BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_cli_bad_input(tmp_path, capsys, args, option):
    from spmsm.cli import main
    out = tmp_path / "out.file"
    assert main([*args, "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and option in lines[0], lines
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args,option", [BAD_INPUT[i] for i in SUBPROCESS_BAD],
                         ids=[" ".join(BAD_INPUT[i][0]) for i in SUBPROCESS_BAD])
def test_cli_bad_input_subprocess(tmp_path, args, option):
    out = tmp_path / "out.file"
    r = spmsm_process(*args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and option in lines[0], r.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_cli_out_in_the_way(tmp_path):
    (tmp_path / "folder").mkdir()
    r = spmsm("montecarlo", "--samples", "2", "--seed", "1", "--out", str(tmp_path / "folder"))
    assert r.returncode == 2 and "--out" in r.stderr
    f = tmp_path / "file"
    f.write_text("keep")
    r = spmsm("fe-inductance", "--out", str(f))
    assert r.returncode == 2 and "--out" in r.stderr and f.read_text() == "keep"
