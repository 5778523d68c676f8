"""The parameter rules through the command line: exit status 2, one line on
stderr naming the parameter, no output file.  (The commands run in this
process, :func:`conftest.run_cli`; tests/test_cli.py runs a few in a new
process.  The rules themselves are covered in test_parameters.py.)"""

from pathlib import Path

import pytest

from conftest import run_cli

ROOT = Path(__file__).resolve().parents[1]


def simulate(tmp_path, *args):
    out = tmp_path / "run.csv"
    r = run_cli("simulate", "--scheme", "matched", *args, "--out", str(out), cwd=ROOT)
    return r, out


@pytest.mark.parametrize("setting, named", [
    ("n_ref=0", "'n_ref' must be positive"),
    ("h=30e-6", "'Tsi' must be a whole multiple of h"),
    ("Rs=-1", "'Rs' must be positive"),
    ("Rz=1", "unknown parameter 'Rz'"),
    ("manual_Kpi=-1", "'manual_Kpi' must not be negative"),
])
def test_a_bad_set_exits_2_with_one_line(tmp_path, setting, named):
    r, out = simulate(tmp_path, "--set", setting)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], r.stderr
    assert not out.exists()


def test_a_file_setting_a_name_twice_exits_2_with_one_line(tmp_path):
    f = tmp_path / "twice.yaml"
    f.write_text("Rs: 1\nRs: 2\n")
    r, out = simulate(tmp_path, "-f", str(f))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "parameter 'Rs' is set twice" in lines[0], r.stderr
    assert not out.exists()
