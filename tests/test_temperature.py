"""The hot motor: T_winding_C moves the plant's Rs by
copper's law, T_magnet_C the magnets' remanence (psi_f on the dq plant, the
re-solved maps on the FE plant), the controller keeps Table 1's values.

Cost: about 12 s (two reduced linear-iron FE maps, about 4 s each; the rest
are single runs of the compiled kernel)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from spmsm.model import temperature as temp
from spmsm.model.parameters import PAPER, ParameterError
from spmsm.sim import layout
from spmsm.sim.run import TABLE5_METRICS, scenario_row, simulate
from spmsm.studies.schemes import scheme

from conftest import REDUCED_MAP


def test_copper_and_magnet_laws():
    """The two linear laws at the stated temperatures, and Table 6's cases
    as temperatures: Rs +20 % is a 50.9 K rise of copper; psi_f -10 % is
    250 K of SmCo5 (beyond its 250 deg C service limit), 100 K of NdFeB."""
    assert temp.resistance_factor(120.0) == pytest.approx(1.393, abs=1e-12)
    assert temp.remanence_factor(100.0) == pytest.approx(1 - 0.0004 * 80, abs=1e-12)
    assert temp.winding_temperature_for(1.2) == pytest.approx(20 + 0.2 / 0.00393, abs=1e-9)
    assert temp.magnet_temperature_for(0.9) == pytest.approx(270.0, abs=1e-9)
    assert temp.magnet_temperature_for(0.9, alpha_Br=-0.001) == pytest.approx(120.0, abs=1e-9)
    # each law inverts the other
    for T in (-40.0, 75.0, 180.0):
        assert temp.winding_temperature_for(temp.resistance_factor(T)) == pytest.approx(T)
        assert temp.magnet_temperature_for(temp.remanence_factor(T)) == pytest.approx(T)


def test_default_temperature_leaves_every_row_bit_for_bit():
    g = scheme("matched", PAPER)
    cold = PAPER.updated({"T_winding_C": 20, "T_magnet_C": 20})
    assert np.array_equal(scenario_row(PAPER, g), scenario_row(cold, g))


def test_hot_plant_only_the_controller_keeps_table_1():
    g = scheme("matched", PAPER)
    row = dict(zip(layout.ROW, scenario_row(PAPER.updated(
        {"T_winding_C": 120, "T_magnet_C": 100}), g)))
    assert row["Rs"] == pytest.approx(2.85 * 1.393, rel=1e-15)
    assert row["psi_f"] == pytest.approx(0.32 * 0.968, rel=1e-15)
    assert (row["Rs_c"], row["psi_c"], row["Ld_c"]) == (2.85, 0.32, 8.2e-3)


def test_hot_dq_plant_is_the_scaled_plant():
    """A hot run is the run with Rs and psi_f perturbed by the two factors:
    the same kernel input, so the same metrics to the last bit."""
    g = scheme("matched", PAPER)
    hot = simulate(PAPER.updated({"T_winding_C": 120, "T_magnet_C": 100}), g)
    scaled = simulate(PAPER, g, perturb={"Rs": 1.393, "psi_f": 0.968})
    for m in TABLE5_METRICS:
        assert hot.metrics[m] == scaled.metrics[m], m
    # and the hot motor is not the cold one: the weaker magnets need more i_q
    cold = simulate(PAPER, g)
    assert hot.metrics["load_drop_rpm"] > cold.metrics["load_drop_rpm"]


@pytest.mark.parametrize("name,value", [("T_winding_C", 260), ("T_magnet_C", -60),
                                        ("alpha_Br", -0.01), ("T_magnet_C", "hot")])
def test_bad_temperature_is_one_line(name, value):
    with pytest.raises(ParameterError) as err:
        PAPER.updated({name: value})
    assert name in str(err.value) and "\n" not in str(err.value)


LINEAR_TINY = {**REDUCED_MAP, "mu_iron": 4000.0, "map_n_id": 4, "map_n_iq": 3, "map_n_theta": 4}
"""A linear-iron map small enough for two solves in a test: superposition is
exact there, so the magnets' share of the flux scales with Br exactly."""


@pytest.fixture(scope="module")
def cold_and_hot_linear_maps():
    from spmsm.fe.maps import flux_maps
    from spmsm.fe.parameters import FEParams
    fe = FEParams(**LINEAR_TINY)
    hot = PAPER.updated({"T_magnet_C": 100})
    return flux_maps(PAPER, fe, workers=1), flux_maps(hot, fe, workers=1), hot


def test_hot_maps_scale_the_magnet_flux_on_linear_iron(cold_and_hot_linear_maps):
    """psi(i, theta) = psi_magnet(theta) Br/Br_20 + L i on linear iron: at zero
    current the hot map is the cold one times 0.968, and the current's part
    psi(i) - psi(0) is unchanged; the turns are the cold motor's."""
    cold, hot, params = cold_and_hot_linear_maps
    k = params.plant.Br_factor
    assert hot.turns_per_phase == cold.turns_per_phase
    i0 = int(np.argmin(np.abs(cold.grid.i_d)))
    j0 = int(np.argmin(np.abs(cold.grid.i_q)))
    assert cold.grid.i_d[i0] == 0 and cold.grid.i_q[j0] == 0
    for attr in ("psi_d", "psi_q"):
        c, h = getattr(cold, attr), getattr(hot, attr)
        scale = np.max(np.abs(c))
        assert np.max(np.abs(h[i0, j0] - k * c[i0, j0])) < 1e-12 * scale
        dc = c - c[i0:i0 + 1, j0:j0 + 1]
        dh = h - h[i0:i0 + 1, j0:j0 + 1]
        assert np.max(np.abs(dh - dc)) < 1e-12 * scale
    # no-load psi_d is the hot psi_f
    assert np.mean(hot.psi_d[i0, j0]) == pytest.approx(0.32 * k, rel=5e-4)
    meta = hot.metadata()
    assert meta["inputs"]["T_magnet_C"] == 100 and meta["inputs"]["Br_at_T_magnet"] == \
        pytest.approx(0.96 * k, rel=1e-12)


def test_a_maps_folder_must_record_the_magnet_temperature(cold_and_hot_linear_maps, tmp_path):
    from spmsm.fe.maps import write_maps
    from spmsm.sim.plant_map import resolve_flux_map
    cold, hot, params = cold_and_hot_linear_maps
    write_maps(cold, tmp_path / "cold")
    write_maps(hot, tmp_path / "hot")
    fe_hot = params.updated({"plant": "fe", "fe_maps": str(tmp_path / "hot")})
    fe_cold_map = params.updated({"plant": "fe", "fe_maps": str(tmp_path / "cold")})
    assert resolve_flux_map(fe_hot) is not None
    with pytest.raises(ParameterError, match="solved with magnets at 20 deg C, not 100"):
        resolve_flux_map(fe_cold_map)
    # a map from elsewhere (no fe_maps.json): at 20 deg C only
    shutil.copytree(tmp_path / "cold", tmp_path / "bare")
    (tmp_path / "bare" / "fe_maps.json").unlink()
    assert resolve_flux_map(PAPER.updated({"plant": "fe", "fe_maps": str(tmp_path / "bare")}))
    with pytest.raises(ParameterError, match="records no magnet temperature"):
        resolve_flux_map(params.updated({"plant": "fe", "fe_maps": str(tmp_path / "bare")}))
    # a map written before magnet temperatures were recorded counts as 20 deg C
    info = json.loads((tmp_path / "cold" / "fe_maps.json").read_text())
    del info["inputs"]["T_magnet_C"]
    (tmp_path / "cold" / "fe_maps.json").write_text(json.dumps(info))
    assert resolve_flux_map(PAPER.updated({"plant": "fe", "fe_maps": str(tmp_path / "cold")}))
