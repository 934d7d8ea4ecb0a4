"""Equations of state in (density, specific entropy) (docs/physics.md §4).

Importing this package allocates nothing; objects allocate their tables in ``__init__``.

>>> eos = make_eos({"name": "stiffened_gas", "density": 1.2, "pressure": 1e5,
...                 "sound_speed": 343.0, "gamma": 1.4, "heat_capacity_v": 718.0})
"""

from rbcsph.fluids.eos.base import EquationOfState
from rbcsph.fluids.eos.isobaric import IsobaricEOS, IsobarLaw, LinearLaw
from rbcsph.fluids.eos.polynomial import PolynomialFit, QuadraticFit
from rbcsph.fluids.eos.stiffened_gas import StiffenedGas
from rbcsph.fluids.eos.table_law import TableLaw

__all__ = [
    "EquationOfState", "StiffenedGas", "PolynomialFit", "QuadraticFit", "IsobaricEOS",
    "IsobarLaw", "LinearLaw", "TableLaw", "EOS_REGISTRY", "make_eos",
]


def _quadratic_fit(**params) -> QuadraticFit:
    """Thesis Table 3.2 preset, or ``QuadraticFit(**params)`` when parameters are given
    (e0, a, b, c, d, e_ss, reference_density, reference_entropy[, ranges])."""
    return QuadraticFit(**params) if params else QuadraticFit.thesis_helium()


def _isobaric_linear(*, pressure, sound_speed, **law) -> IsobaricEOS:
    """law: density, expansion, heat_capacity, reference_temperature (LinearLaw)."""
    return IsobaricEOS(LinearLaw(**law), pressure=pressure, sound_speed=sound_speed)


def _isobaric_table(*, pressure, sound_speed, **isobar) -> IsobaricEOS:
    """isobar: temperature, density, heat_capacity_p[, entropy, n_nodes] (TableLaw.from_isobar)."""
    return IsobaricEOS(TableLaw.from_isobar(**isobar), pressure=pressure, sound_speed=sound_speed)


# name -> constructor taking the remaining spec entries as keyword arguments
EOS_REGISTRY = {
    "stiffened_gas": StiffenedGas,
    "quadratic_fit": _quadratic_fit,
    "isobaric_linear": _isobaric_linear,
    "isobaric_table": _isobaric_table,
}


def make_eos(spec: dict) -> EquationOfState:
    """Build an EOS from ``{"name": <registry name>, **parameters}`` (SI units).

    Raises
    ------
    ValueError
        For an unknown name (listing the valid ones) or missing/unknown parameters.
    """
    params = dict(spec)
    name = params.pop("name", None)
    if name not in EOS_REGISTRY:
        raise ValueError(f"unknown equation of state {name!r}; valid names: {sorted(EOS_REGISTRY)}")
    try:
        return EOS_REGISTRY[name](**params)
    except TypeError as error:  # missing or unexpected keyword
        raise ValueError(f"equation of state {name!r}: {error}") from error
