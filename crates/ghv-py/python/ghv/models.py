"""The models behind the solver, for checking numbers: US76 and the GHAME vehicle.

Both functions take scalars or numpy arrays (broadcast together) and return a dict of floats
for scalar input, of float64 arrays of the broadcast shape otherwise. Inputs outside a model's
envelope raise ``ghv.ModelError`` (a ``ValueError``).
"""

from __future__ import annotations

from typing import Dict, Union

import numpy as np
from numpy.typing import ArrayLike

from ghv import _ghv

__all__ = ["us76", "ghame"]


def _pack(names, shape, cols):
    if shape == ():
        return {n: float(c[0]) for n, c in zip(names, cols)}
    return {n: c.reshape(shape) for n, c in zip(names, cols)}


def us76(altitude_ft: ArrayLike) -> Dict[str, Union[float, np.ndarray]]:
    """US Standard Atmosphere 1976 at geometric altitude (ft).

    Returns ``density_slug_ft3``, ``pressure_psf``, ``temperature_R`` and
    ``speed_of_sound_ft_s``. Valid from -5 km to 1000 km; above 86 km the model is a smooth
    extrapolation (see the README's Models section).
    """
    h = np.asarray(altitude_ft, dtype=np.float64)
    cols = _ghv.us76_arrays(np.ascontiguousarray(h.ravel()))
    names = ("density_slug_ft3", "pressure_psf", "temperature_R", "speed_of_sound_ft_s")
    return _pack(names, h.shape, cols)


def ghame(
    mach: ArrayLike,
    alpha_deg: ArrayLike,
    throttle: ArrayLike = 2.0,
    source: str = "fit",
) -> Dict[str, Union[float, np.ndarray]]:
    """GHAME aerodynamic and engine coefficients (dissertation Appendix A).

    Returns ``CL``, ``CD``, ``CA``, ``CN`` (aerodynamics at Mach and alpha), ``CT`` (capture-area
    coefficient at Mach and alpha) and ``Isp`` (s, at Mach and throttle). ``source`` is
    ``"fit"`` (the curve fits, default) or ``"table"`` (bilinear interpolation of the tables).
    Envelope: Mach 0.4-24, alpha -3..21 deg, throttle 0..2.
    """
    m, a, p = np.broadcast_arrays(
        np.asarray(mach, dtype=np.float64),
        np.asarray(alpha_deg, dtype=np.float64),
        np.asarray(throttle, dtype=np.float64),
    )
    flat = [np.ascontiguousarray(x.ravel()) for x in (m, a, p)]
    cols = _ghv.ghame_arrays(*flat, source)
    return _pack(("CL", "CD", "CA", "CN", "CT", "Isp"), m.shape, cols)
