"""The operating envelope of ``import spmsm``: :func:`spmsm.model.envelope.envelope`
with the FE model's own flux map when ``plant=fe`` leaves ``fe_maps`` unset
(as :func:`spmsm.studies.plant_maps.simulate` takes it)."""

from __future__ import annotations

from typing import Sequence

from spmsm.fe.parameters import FEParams
from spmsm.model import envelope as model_envelope
from spmsm.model.envelope import Envelope
from spmsm.model.flux_map import FluxMap
from spmsm.model.parameters import PAPER, Parameters
from spmsm.sim.plant_map import resolve_flux_map
from spmsm.studies.plant_maps import fe_flux_map


def envelope(params: Parameters = PAPER, flux_map: FluxMap | None = None,
             speeds_rpm: Sequence[float] | None = None, method: str | None = None,
             fe: FEParams | None = None) -> Envelope:
    """The steady-state operating envelope of ``params``' plant: the largest
    torque (N m) the voltage limit Vdc/sqrt(3) and the current limit
    ``iq_max`` allow at each speed (r/min), the currents, the voltage and
    the region (``constant_torque``, ``field_weakening``, ``mtpv``), the
    base and maximum speeds (:class:`spmsm.model.envelope.Envelope`).

    With ``plant=dq``: the SPMSM closed form (Ld = Lq) or the numerical
    maximisation (Ld != Lq, or ``method="numerical"``); ``method="textbook"``
    neglects Rs.  With ``plant=fe`` (or a ``flux_map``): the numerical
    envelope of the map's position-mean flux linkages and torque, the map
    being ``flux_map``, the ``fe_maps`` folder (checked as a run checks it:
    its magnet temperature, its grid), or the FE model's own for this motor
    (``fe``: its inputs; solved once and cached)."""
    if flux_map is None and params.plant.fe:
        flux_map = (fe_flux_map(params, fe) if params.plant.fe_maps is None
                    else resolve_flux_map(params))   # read, magnet temperature and grid checked
    return model_envelope.envelope(params, flux_map, speeds_rpm, method)


envelope.__doc__ = (envelope.__doc__ or "") + "\n\n" + (model_envelope.envelope.__doc__ or "")

__all__ = ["envelope", "Envelope"]
