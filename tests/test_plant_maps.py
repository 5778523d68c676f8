"""``plant=fe`` with ``fe_maps`` left unset: the maps come from the FE
parameters and the results cache, from the command line, ``import spmsm``
and the book's parameter reading; a motor the FE model cannot build is a
one-line exit 2 with nothing written; ``tuning_inductance=fe`` resolved into
the map's incremental inductances wherever the maps are.

Cost: about 6 s with the session's reduced map in the cache (the fixture
``fe_maps_reduced``, about 5 s the first time), a few single runs and three
command-line calls."""

from __future__ import annotations

import numpy as np
import pytest

import spmsm
from spmsm.fe.parameters import FEParams
from spmsm.model.flux_map_files import read_flux_map
from spmsm.model.parameters import PAPER, ParameterError
from spmsm.studies import plant_maps

from conftest import REDUCED_MAP


def test_map_inputs_keep_only_what_the_map_depends_on():
    assert plant_maps.map_inputs(PAPER) == PAPER
    other = PAPER.updated({"n_ref": 300, "plant": "fe", "T_winding_C": 90})
    assert plant_maps.map_inputs(other) == PAPER
    hot = plant_maps.map_inputs(PAPER.updated({"T_magnet_C": 80, "Rs": 1.0}))
    assert hot.plant.T_magnet_C == 80 and hot.motor.Rs == 1.0


def test_the_maps_folder_holds_the_cached_map(fe_maps_reduced):
    fe = FEParams(**REDUCED_MAP)
    params = PAPER.updated({"plant": "fe"})
    resolved = plant_maps.with_fe_maps(params, fe)
    folder = resolved.plant.fe_maps
    assert folder is not None and plant_maps.with_fe_maps(params, fe) == resolved  # same folder
    fmap = read_flux_map(folder)
    np.testing.assert_allclose(fmap.psi_d_Wb, fe_maps_reduced.psi_d, rtol=1e-9, atol=0)  # %.10g
    # a folder set by the user, and the dq plant, are left alone
    assert plant_maps.with_fe_maps(resolved, fe) is resolved
    assert plant_maps.with_fe_maps(PAPER, fe) is PAPER


def test_public_simulate_solves_the_maps_it_is_not_given(fe_maps_reduced):
    fe = FEParams(**REDUCED_MAP)
    params = PAPER.updated({"plant": "fe"})
    g = spmsm.schemes(PAPER)["matched"]
    run = spmsm.simulate(params, g, fe=fe)
    with_folder = plant_maps.with_fe_maps(params, fe)
    same = spmsm.simulate(with_folder, g)
    # the folder's CSV keeps 10 digits
    np.testing.assert_allclose(same.trace["n_rpm"], run.trace["n_rpm"], rtol=0, atol=5e-8)  # 2.4e-8 r/min met
    batch = spmsm.simulate_batch(params, [g], fe=fe)
    assert batch["status"].iloc[0] == run.status
    assert batch["osc_speed_pp_rpm"].iloc[0] == pytest.approx(run.metrics["osc_speed_pp_rpm"],
                                                              rel=1e-12)


def test_cli_simulate_with_fe_names_in_the_file(fe_maps_reduced, cli, tmp_path):
    lines = ["plant: fe"] + [f"{k}: {v}" for k, v in REDUCED_MAP.items()]
    (tmp_path / "motor.yaml").write_text("\n".join(lines) + "\n")
    out = tmp_path / "run.csv"
    r = cli("simulate", "--scheme", "matched", "-f", tmp_path / "motor.yaml", "--out", out)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and '"status"' in r.stdout


def test_cli_plant_fe_with_a_motor_the_fe_cannot_build(cli, tmp_path):
    out = tmp_path / "run.csv"
    r = cli("simulate", "--scheme", "matched", "--set", "plant=fe", "--set", "p=3",
            "--out", out)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "slots" in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_fe_names_are_refused_on_the_dq_plant(cli, tmp_path):
    r = cli("simulate", "--scheme", "matched", "--set", "skew_deg=15", "--out",
            tmp_path / "run.csv")
    assert r.returncode == 2 and "skew_deg" in r.stderr and "plant=fe" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_simulation_layer_alone_still_asks_for_a_map():
    from spmsm.sim.run import simulate
    with pytest.raises(ParameterError, match="needs fe_maps"):
        simulate(PAPER.updated({"plant": "fe"}))


def test_the_book_injects_the_fe_models_maps_once(fe_maps_reduced, tmp_path):
    """``make book PARAMS=...`` with ``plant=fe`` and no ``fe_maps``: the
    parameter reading solves (here: loads) the maps once and gives every
    chapter the same folder."""
    from spmsm.report.book import read_parameters
    lines = ["plant: fe"] + [f"{k}: {v}" for k, v in REDUCED_MAP.items()]
    (tmp_path / "motor.yaml").write_text("\n".join(lines) + "\n")
    injected = read_parameters(tmp_path / "motor.yaml")
    expected = plant_maps.with_fe_maps(PAPER.updated({"plant": "fe"}), FEParams(**REDUCED_MAP))
    assert injected["fe_maps"] == expected.plant.fe_maps
    assert injected["plant"] == "fe" and injected["map_n_theta"] == REDUCED_MAP["map_n_theta"]


def test_fe_tuning_of_a_linear_map_is_its_inductance():
    """The incremental inductance of the constant-parameter map (psi_d =
    Ld i_d + psi_f, psi_q = Lq i_q) is Ld, Lq at any point: tuned from it,
    the controller is Table 1's (to rounding)."""
    from spmsm.model.flux_map import flux_map_from_constants
    params = PAPER.updated({"Ld": 7.0e-3, "Lq": 9.0e-3})
    fmap = flux_map_from_constants(params)
    Ld, Lq = plant_maps.fe_tuning_inductances(params, fmap)
    assert Ld == pytest.approx(7.0e-3, rel=1e-12) and Lq == pytest.approx(9.0e-3, rel=1e-12)
    tuned = plant_maps.with_fe_tuning(
        PAPER.updated({"plant": "fe", "tuning_inductance": "fe"}), fmap)
    assert tuned.plant.tuning_inductance == "control"
    assert (tuned.motor.Ld, tuned.motor.Lq) == pytest.approx((7.0e-3, 9.0e-3), rel=1e-12)
    assert plant_maps.with_fe_tuning(PAPER, fmap) is PAPER


def test_tuning_inductance_fe_tunes_from_the_maps(fe_maps_reduced):
    """``tuning_inductance=fe`` through the public simulate: the matched
    gains of Eq. 13 from the map's incremental Lq at the rated point (not
    Table 1's 8.2 mH), the run the one with those inductances set by hand;
    on the dq plant, and unresolved below the studies layer, one-line errors."""
    from spmsm.model.flux_map import inductances
    from spmsm.model.rated import rated_iq
    from spmsm.sim.run import simulate as sim_simulate

    fe = FEParams(**REDUCED_MAP)
    params = PAPER.updated({"plant": "fe", "tuning_inductance": "fe"})
    resolved = plant_maps.with_fe_maps(params, fe)
    fmap = plant_maps.fe_flux_map(params, fe)
    L = inductances(fmap, 0.0, rated_iq(PAPER.motor))
    assert resolved.motor.Lq == pytest.approx(L["Lq_inc"], rel=1e-9)   # folder CSV: 10 digits
    assert abs(resolved.motor.Lq / PAPER.motor.Lq - 1) > 0.05          # the FE is not Table 1
    g = spmsm.schemes(resolved)["matched"]
    assert g.Kpi == pytest.approx(spmsm.schemes(PAPER)["matched"].Kpi
                                  * resolved.motor.Lq / PAPER.motor.Lq, rel=1e-12)
    run = spmsm.simulate(params, fe=fe)
    by_hand = spmsm.simulate(PAPER.updated({"plant": "fe", "Ld": L["Ld_inc"], "Lq": L["Lq_inc"]}),
                             fe=fe)
    assert run.metrics["load_drop_rpm"] == pytest.approx(by_hand.metrics["load_drop_rpm"],
                                                         rel=1e-9)
    with pytest.raises(ParameterError, match="only with plant=fe"):
        PAPER.updated({"tuning_inductance": "fe"})
    with pytest.raises(ParameterError, match="tuning_inductance=fe is resolved"):
        sim_simulate(params.updated({"fe_maps": resolved.plant.fe_maps}))
    with pytest.raises(ParameterError, match="tuning_inductance=fe is resolved"):
        spmsm.schemes(params)


def test_cli_tuning_inductance_fe_with_a_maps_folder(fe_maps_reduced, cli, tmp_path):
    folder = plant_maps.with_fe_maps(PAPER.updated({"plant": "fe"}),
                                     FEParams(**REDUCED_MAP)).plant.fe_maps
    out = tmp_path / "run.csv"
    r = cli("simulate", "--scheme", "matched", "--set", "plant=fe", "--set",
            f"fe_maps={folder}", "--set", "tuning_inductance=fe", "--out", out)
    assert r.returncode == 0, r.stderr
    bad = cli("simulate", "--scheme", "matched", "--set", "tuning_inductance=fe", "--out",
              tmp_path / "x.csv")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "tuning_inductance" in bad.stderr and not (tmp_path / "x.csv").exists()


def test_the_book_injects_the_fe_tuning(fe_maps_reduced, tmp_path):
    """``make book PARAMS=...`` with ``tuning_inductance: fe``: the chapters
    receive the resolved inductances (and ``control``), never an unresolved
    ``fe`` they could not simulate."""
    from spmsm.report.book import read_parameters
    lines = ["plant: fe", "tuning_inductance: fe"] + [f"{k}: {v}" for k, v in REDUCED_MAP.items()]
    (tmp_path / "motor.yaml").write_text("\n".join(lines) + "\n")
    injected = read_parameters(tmp_path / "motor.yaml")
    expected = plant_maps.with_fe_maps(PAPER.updated({"plant": "fe", "tuning_inductance": "fe"}),
                                       FEParams(**REDUCED_MAP))
    assert injected["tuning_inductance"] == "control"
    assert (injected["Ld"], injected["Lq"]) == (expected.motor.Ld, expected.motor.Lq)
    assert injected["Lq"] != PAPER.motor.Lq
