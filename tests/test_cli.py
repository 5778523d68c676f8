"""The command line, as a user runs it: outputs, and every bad-input rule.

The commands run in this process (:func:`conftest.run_cli`: the same parser,
checks, exit status and files); the tests marked "a new process" start
``python -m spmsm`` as a user does, for what only a process shows: the exit
status and the one line on the real stderr, and the import of the package
from its entry point.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import run_cli

ROOT = Path(__file__).resolve().parents[1]


def spmsm(*args, cwd=None):
    """``python -m spmsm *args`` in this process."""
    return run_cli(*args, cwd=cwd or ROOT)


def spmsm_process(*args, cwd=None):
    """``python -m spmsm *args`` in a new process."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "spmsm", *args], capture_output=True,
                          text=True, cwd=cwd or ROOT, env=env, timeout=300)


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    out = tmp_path_factory.mktemp("tables")
    r = spmsm("tables", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_tables_files_and_columns(tables):
    cols = {
        "table4.csv": "scheme,Kpi,Kii,Kpw,Kiw",
        "table5.csv": "scheme,start_time_s,overshoot_pct,load_drop_rpm,recovery_time_s,iq_error_A",
        "table6.csv": "case,manual_drop_rpm,matched_drop_rpm,manual_recovery_s,matched_recovery_s",
        "sweep.csv": "speed_scale,current_scale,Kpi,Kii,Kpw,Kiw,overshoot_pct,load_drop_rpm,"
                     "recovery_time_s,iq_error_A,F",
    }
    for name, header in cols.items():
        first = (tables / name).read_text().splitlines()[0]
        assert first.startswith(header), name
    t5 = pd.read_csv(tables / "table5.csv", index_col=0)
    assert list(t5.index) == ["manual", "matched", "optimized"]
    t6 = pd.read_csv(tables / "table6.csv", index_col=0)
    assert list(t6.index) == ["nominal", "Rs+20%", "Rs-20%", "Ldq+20%", "Ldq-20%",
                              "psi_f-10%", "J+50%", "combined"]
    t4 = pd.read_csv(tables / "table4.csv", index_col=0)
    assert t4.loc["matched"].tolist() == pytest.approx([41, 14250, 0.75, 150])
    assert len(pd.read_csv(tables / "sweep.csv")) == 45


@pytest.mark.parametrize("runner", [spmsm, spmsm_process], ids=["in process", "a new process"])
def test_simulate_writes_the_trace_and_prints_metrics(tmp_path, runner):
    out = tmp_path / "run.csv"
    r = runner("simulate", "--scheme", "matched", "--out", str(out))
    assert r.returncode == 0, r.stderr
    metrics = json.loads(r.stdout.strip().splitlines()[-1])
    # the matched scheme touches the voltage limit for one current sample at the load step
    assert metrics["status"] == "limited" and metrics["limit"] == "voltage"
    assert metrics["stable"] is True and metrics["shortfall_rpm"] == 0.0
    assert set(["start_time_s", "overshoot_pct", "load_drop_rpm", "recovery_time_s",
                "iq_error_A"]) <= set(metrics)
    tr = pd.read_csv(out)
    assert list(tr.columns) == ["t_s", "n_rpm", "n_ref_rpm", "id_A", "iq_A", "iq_ref_A",
                                "Te_Nm", "ud_V", "uq_V"]
    assert len(tr) == 30001 and tr.t_s.iloc[-1] == pytest.approx(0.6)
    assert 1500 - tr[(tr.t_s >= 0.2) & (tr.t_s < 0.4)].n_rpm.min() == \
        pytest.approx(metrics["load_drop_rpm"], rel=1e-6)


def test_set_changes_the_motor_perturb_only_the_plant(tmp_path):
    base = json.loads(spmsm("simulate", "--scheme", "matched", "--out",
                            str(tmp_path / "a.csv")).stdout.splitlines()[-1])
    setr = spmsm("simulate", "--scheme", "matched", "--set", "Lq=16.4e-3", "--set", "Ld=16.4e-3",
                 "--out", str(tmp_path / "b.csv"))
    pert = spmsm("simulate", "--scheme", "matched", "--perturb", "Ldq=2",
                 "--out", str(tmp_path / "c.csv"))
    gains = spmsm("simulate", "--gains", "82,28500,0.75,150", "--perturb", "Ldq=2",
                  "--out", str(tmp_path / "d.csv"))
    s, p, g = (json.loads(x.stdout.splitlines()[-1]) for x in (setr, pert, gains))
    # --set: a 16.4 mH motor, matched gains re-tuned (Kpi = 82) and decoupled with 16.4 mH.
    # --perturb: the plant has 16.4 mH, the controller keeps 41 V/A and 8.2 mH.
    # --gains 82,... with --perturb: re-tuned gains, but decoupling still with 8.2 mH.
    assert len({base["load_drop_rpm"], s["load_drop_rpm"], p["load_drop_rpm"],
                g["load_drop_rpm"]}) == 4
    assert abs(g["load_drop_rpm"] - s["load_drop_rpm"]) < abs(p["load_drop_rpm"] - s["load_drop_rpm"])


def test_sweep_command_with_a_custom_grid(tmp_path):
    out = tmp_path / "sw.csv"
    r = spmsm("sweep", "--speed-scales", "0.5:1.5:3", "--current-scales", "1:1:1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(out)
    assert df.speed_scale.tolist() == [0.5, 1.0, 1.5] and (df.current_scale == 1).all()
    assert json.loads(r.stdout.splitlines()[-1])["best_speed_scale"] == 1.5


def test_unstable_gains_are_marked_in_every_output(tmp_path):
    out = tmp_path / "u.csv"
    r = spmsm("simulate", "--gains", "1640,570000,0.75,150", "--out", str(out))
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout.splitlines()[-1])
    assert m["status"] == "unstable" and m["stable"] is False and m["load_drop_rpm"] is None
    sw = tmp_path / "sw.csv"
    r = spmsm("sweep", "--speed-scales", "1:30:2", "--current-scales", "1:1:1", "--out", str(sw))
    assert r.returncode == 0, r.stderr
    text = sw.read_text()
    assert "nan" not in text.lower()
    df = pd.read_csv(sw)
    assert df.stable.tolist() == [True, False]
    assert df.loc[1, "F"] == "unstable" and df.loc[1, "load_drop_rpm"] == "unstable"


def test_bench_prints_json():
    r = spmsm("bench", "--batch", "20", "--repeats", "2", "--no-compile-times")
    assert r.returncode == 0, r.stderr
    b = json.loads(r.stdout.splitlines()[-1])
    assert b["batch_scenarios"] == 20 and b["single_run_s"] > 0 and b["steps_per_run"] == 30000


BAD = [
    (["--set", "Rx=1"], "unknown parameter 'Rx'"),
    (["--set", "Rs=abc"], "'Rs' must be a number"),
    (["--set", "Rs=nan"], "'Rs' must be finite"),
    (["--set", "J=inf"], "'J' must be finite"),
    (["--set", "Rs=0"], "'Rs' must be positive"),
    (["--set", "Rs=-2.85"], "'Rs' must be positive"),
    (["--set", "Ld=0"], "'Ld' must be positive"),
    (["--set", "Lq=-1e-3"], "'Lq' must be positive"),
    (["--set", "J=0"], "'J' must be positive"),
    (["--set", "psi_f=0"], "'psi_f' must be positive"),
    (["--set", "Vdc=-540"], "'Vdc' must be positive"),
    (["--set", "h=0"], "'h' must be positive"),
    (["--set", "Tsi=-1e-4"], "'Tsi' must be positive"),
    (["--set", "Tsw=0"], "'Tsw' must be positive"),
    (["--set", "Tsi=30e-6"], "'Tsi' must be a whole multiple of h"),
    (["--set", "Tsw=1.05e-3"], "'Tsw' must be a whole multiple of Tsi"),
    (["--set", "t_load_off=0.7"], "'t_load_off' must lie inside the simulation"),
    (["--set", "t_load_on=0.45"], "'t_load_off' must come after t_load_on"),
    (["--set", "Rs"], "not of the form NAME=VALUE"),
    (["--perturb", "Kx=1.2"], "unknown perturbation 'Kx'"),
    (["--perturb", "Rs=-1"], "perturbation 'Rs' must be a positive finite factor"),
    (["--perturb", "J=nan"], "perturbation 'J' must be a positive finite factor"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_input_one_line_exit_2_no_file(tmp_path, extra, message):
    out = tmp_path / "run.csv"
    r = spmsm("simulate", "--scheme", "matched", *extra, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


PROCESS_BAD = [(["simulate", "--scheme", "matched", "--set", "Rs=-1", "--out", "X"],
                "'Rs' must be positive"),
               (["simulate", "--gains", "1,2,3", "--out", "X"], "four numbers"),
               (["tables", "-f", "twice.yaml", "--out", "D"], "parameter 'Rs' is set twice"),
               (["frobnicate"], "invalid choice")]
"""Bad input as a user meets it, in a new process: a parameter, an option,
a parameter file, a command (each rule is checked in this process below and
in test_parameters.py)."""


@pytest.mark.parametrize("args, message", PROCESS_BAD, ids=[a[0] + " " + m for a, m in PROCESS_BAD])
def test_bad_input_in_a_new_process_is_one_line_and_exit_2(tmp_path, args, message):
    (tmp_path / "twice.yaml").write_text("Rs: 1\nRs: 2\n")
    r = spmsm_process(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0], r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["twice.yaml"]


def test_help_in_a_new_process():
    r = spmsm_process("--help")
    assert r.returncode == 0 and "simulate" in r.stdout and r.stderr == ""


@pytest.mark.parametrize("args, message", [
    (["simulate", "--gains", "1,2,3", "--out", "X"], "four numbers"),
    (["simulate", "--gains", "1,2,x,4", "--out", "X"], "gain 'Kpw'"),
    (["simulate", "--gains", "1,2,-3,4", "--out", "X"], "gain 'Kpw'"),
    (["simulate", "--scheme", "best", "--out", "X"], "invalid choice"),
    (["simulate", "--out", "X"], "one of the arguments --scheme --gains is required"),
    (["sweep", "--speed-scales", "1:2", "--out", "X"], "START:STOP:N"),
    (["sweep", "--speed-scales", "0:2:3", "--out", "X"], "positive finite scales"),
    (["tables", "-f", "missing.yaml", "--out", "D"], "parameter file 'missing.yaml'"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_options(tmp_path, args, message):
    r = spmsm(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert list(tmp_path.iterdir()) == []


def test_bad_parameter_file_writes_nothing(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("Rs: 2.85\nLd: [1, 2]\n")
    out = tmp_path / "out"
    r = spmsm("tables", "-f", str(f), "--out", str(out))
    assert r.returncode == 2 and "'Ld' must be a number" in r.stderr
    assert not out.exists()
    f.write_text("Rs: !!python/object/apply:os.getcwd []\n")
    r = spmsm("tables", "-f", str(f), "--out", str(out))
    assert r.returncode == 2 and "not valid YAML" in r.stderr and not out.exists()


def test_parameter_file_feeds_the_tables(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("J: 0.0018\n")
    out = tmp_path / "out"
    r = spmsm("tables", "-f", str(f), "--out", str(out))
    assert r.returncode == 0, r.stderr
    t4 = pd.read_csv(out / "table4.csv", index_col=0)
    assert t4.loc["matched", "Kpw"] == pytest.approx(1.125)   # J omega_c / K_t


@pytest.mark.parametrize("args", [("tables", "--out", "/proc/nope"),
                                  ("simulate", "--scheme", "matched", "--out", "/proc/x/run.csv"),
                                  ("sweep", "--out", "/proc/sweep.csv")])
def test_an_output_path_that_cannot_be_written_is_bad_input(args):
    r = spmsm(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write" in lines[0] and args[-1] in lines[0]
    assert "Traceback" not in r.stderr


def test_a_bug_is_a_traceback_not_bad_input(monkeypatch):
    """Only ParameterError and usage errors are exit 2; any other exception
    (here a ValueError raised inside a command) propagates."""
    from spmsm import cli
    from spmsm.cli import core

    def broken(args):
        raise ValueError("an internal bug")
    monkeypatch.setattr(core, "cmd_bench", broken)
    with pytest.raises(ValueError, match="an internal bug"):
        cli.main(["bench"])


def test_simulate_reports_the_limit_and_the_shortfall(tmp_path):
    """The honest statuses through the command line: at 4640 r/min the
    voltage limit holds the loaded drive outside the band (not_reached, with
    the shortfall); at 6000 r/min too, further."""
    lines = {}
    for n in (4640, 6000):
        r = spmsm("simulate", "--scheme", "matched", "--set", f"n_ref={n}", "--set", "T_load=2",
                  "--out", str(tmp_path / f"r{n}.csv"))
        assert r.returncode == 0, r.stderr
        lines[n] = json.loads(r.stdout.strip().splitlines()[-1])
    for n, m in lines.items():
        assert m["status"] == "not_reached" and m["stable"] is True
        assert "voltage" in m["limit"] and m["recovery_time_s"] is None
    assert 0 < lines[4640]["shortfall_rpm"] < lines[6000]["shortfall_rpm"]
