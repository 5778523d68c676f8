"""The electromagnetic torque of the dq model (Eq. 7), on its own: the
finite-element check compares its torque with it without reaching the
plant's integrator."""

from __future__ import annotations

from spmsm.base.jit import compiled


@compiled(inline=True)
def torque(i_d, i_q, psi, Ld, Lq, p):
    """Electromagnetic torque of Eq. 7, N m (currents in A, flux linkage in
    Wb, inductances in H, ``p`` pole pairs)."""
    return 1.5 * p * (psi * i_q + (Ld - Lq) * i_d * i_q)
