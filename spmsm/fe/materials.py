"""Iron and magnet materials: the B-H table as a reluctivity nu(B^2), its
derivative, and the stored-energy density, all from one monotone
interpolation of H(B).

Shapes: every function takes an array ``b2`` of B^2 values (T^2), one per
element, and returns an array of the same shape.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np

from spmsm.fe.parameters import MU0
from spmsm.model.parameters import ParameterError


def read_bh(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The tabulated B-H curve ``spmsm/fe/data/<name>.csv``: (H in A/m, B in T).

    The table must start at (0, 0) and increase strictly in both H and B.
    """
    text = resources.files("spmsm.fe").joinpath("data", f"{name}.csv").read_text("utf-8")
    rows = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    data = np.array([[float(x) for x in ln.split(",")] for ln in rows[1:]])
    return data[:, 0], data[:, 1]


def check_bh(H: np.ndarray, B: np.ndarray, name: str = "steel") -> None:
    """One-line :class:`ParameterError` unless the table increases strictly."""
    if len(H) < 3 or H[0] != 0 or B[0] != 0:
        raise ParameterError(f"parameter '{name}': B-H table must start at (0, 0) "
                             f"with at least 3 points")
    if not (np.all(np.diff(H) > 0) and np.all(np.diff(B) > 0)):
        raise ParameterError(f"parameter '{name}': B-H table must increase strictly in B and H")


B_LOW = 0.01
"""Below this |B| (T; half the table's first point if that is lower) H(B) is
the odd cubic a B + c B^3, so that nu(B^2) = a + c B^2 is smooth at B = 0."""
W_HIGH = 0.1
"""Width (T) over which the slope of H(B) beyond the table's last point
goes from the table's last slope to 1/mu0."""


@dataclass(frozen=True)
class Iron:
    """Isotropic soft iron, nonlinear from a table or linear.

    ``H(B)`` is a monotone cubic (PCHIP) through the table, made C1 and
    smooth in B^2 at both ends: below B0 = :data:`B_LOW` the odd cubic
    H = a B + c B^3 with H and H' of the PCHIP at B0; beyond the last point
    (B_l, H_l) with slope s_l, for x = B - B_l,

        H = H_l + x / mu0 + (s_l - 1/mu0) w (1 - exp(-x / w)),  w = :data:`W_HIGH`,

    whose slope goes from s_l to 1/mu0.  Reluctivity nu = H(B)/B.
    """

    H_tab: np.ndarray
    B_tab: np.ndarray
    mu_r: float | None = None

    @classmethod
    def from_params(cls, steel: str, mu_iron: float | None) -> "Iron":
        H, B = read_bh(steel)
        check_bh(H, B, "steel")
        return cls(H, B, mu_iron)

    @property
    def _pchip(self):
        from scipy.interpolate import PchipInterpolator
        cached = self.__dict__.get("_pp")
        if cached is None:
            cached = PchipInterpolator(self.B_tab, self.H_tab, extrapolate=False)
            dpp, ipp = cached.derivative(), cached.antiderivative()
            B0 = min(B_LOW, 0.5 * self.B_tab[1])
            H0, d0 = float(cached(B0)), float(dpp(B0))
            c = (d0 * B0 - H0) / (2 * B0 ** 3)
            a = H0 / B0 - c * B0 ** 2
            Bl = float(self.B_tab[-1])
            ends = dict(B0=B0, a=a, c=c, w0=0.5 * a * B0 ** 2 + 0.25 * c * B0 ** 4 - float(ipp(B0)),
                        Bl=Bl, Hl=float(self.H_tab[-1]), ds=float(dpp(Bl)) - 1.0 / MU0,
                        wl=0.5 * a * B0 ** 2 + 0.25 * c * B0 ** 4 + float(ipp(Bl) - ipp(B0)))
            for name, value in (("_pp", cached), ("_dpp", dpp), ("_ipp", ipp), ("_ends", ends)):
                object.__setattr__(self, name, value)
        return cached

    def _pieces(self, B: np.ndarray):
        """(constants, low, high, B clipped to the table's PCHIP part)."""
        self._pchip
        e = self.__dict__["_ends"]
        return e, B < e["B0"], B > e["Bl"], np.clip(B, e["B0"], e["Bl"])

    def H(self, B: np.ndarray) -> np.ndarray:
        """|H| (A/m) for |B| (T)."""
        B = np.asarray(B, float)
        if self.mu_r is not None:
            return B / (MU0 * self.mu_r)
        e, low, high, Bi = self._pieces(B)
        x = np.maximum(B - e["Bl"], 0.0)
        out = self._pp(Bi)
        out = np.where(low, (e["a"] + e["c"] * B ** 2) * B, out)
        return np.where(high, e["Hl"] + x / MU0 + e["ds"] * W_HIGH * -np.expm1(-x / W_HIGH), out)

    def dHdB(self, B: np.ndarray) -> np.ndarray:
        """dH/dB (A/(m T)) for |B| (T)."""
        B = np.asarray(B, float)
        if self.mu_r is not None:
            return np.full_like(B, 1.0 / (MU0 * self.mu_r))
        e, low, high, Bi = self._pieces(B)
        x = np.maximum(B - e["Bl"], 0.0)
        out = self._dpp(Bi)
        out = np.where(low, e["a"] + 3 * e["c"] * B ** 2, out)
        return np.where(high, 1.0 / MU0 + e["ds"] * np.exp(-x / W_HIGH), out)

    def nu(self, b2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reluctivity nu(B^2) (m/H) and d nu / d(B^2), per element."""
        b2 = np.asarray(b2, float)
        if self.mu_r is not None:
            return np.full_like(b2, 1.0 / (MU0 * self.mu_r)), np.zeros_like(b2)
        self._pchip
        e = self.__dict__["_ends"]
        low = b2 < e["B0"] ** 2
        B = np.sqrt(np.maximum(b2, e["B0"] ** 2))
        H, dH = self.H(B), self.dHdB(B)
        # d(H/B)/d(B^2) = (B H' - H) / (2 B^3); below B0 nu = a + c B^2
        nu = np.where(low, e["a"] + e["c"] * b2, H / B)
        dnu = np.where(low, e["c"], (B * dH - H) / (2 * B ** 3))
        return nu, dnu

    def energy(self, b2: np.ndarray) -> np.ndarray:
        """Stored energy density w(B) = integral_0^B H db, J/m^3."""
        b2 = np.asarray(b2, float)
        if self.mu_r is not None:
            return 0.5 * b2 / (MU0 * self.mu_r)
        B = np.sqrt(np.maximum(b2, 0.0))
        e, low, high, Bi = self._pieces(B)
        x = np.maximum(B - e["Bl"], 0.0)
        w = self._ipp(Bi) + e["w0"]
        w = np.where(low, 0.5 * e["a"] * b2 + 0.25 * e["c"] * b2 ** 2, w)
        ext = (e["Hl"] * x + 0.5 * x ** 2 / MU0
               + e["ds"] * W_HIGH * (x + W_HIGH * np.expm1(-x / W_HIGH)))
        return np.where(high, e["wl"] + ext, w)
