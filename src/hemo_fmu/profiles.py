"""How a vessel parameter varies along the vessel: small data objects, not closures.

A profile is evaluated at the fractional position x = z / L in [0, 1] and gives an
array of SI values.  Profiles keep what the scenario said (the radius, the wall's E and h,
the wall viscosity phi), so a Model is plain data: it round-trips through
``to_dict``/``profile_from_dict`` (JSON-safe), and a study's change is a new profile
(``Scaled``) rather than a function wrapped around a function.

    Linear(proximal, distal)        a value varying linearly (constant when equal)
    RadiusArea(radius)              A0 = pi r^2 for a linearly varying radius r
    WallStiffness(E, h, A0, nu)     beta = sqrt(pi) h E / (A0 (1 - nu^2))
    WallViscosity(phi, h)           Gamma = (2/3) sqrt(pi) phi h
    OpenBFWallThickness(radius)     openBF's default h0(R0)
    OpenBFWallViscosity(radius)     openBF's Gamma(R0) = b1 / (2 R0) + b0
    Scaled(of, factor)              factor times another profile
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from . import physics

# openBF's wall thickness rule h0(R0) (its vessel definition, after Avolio 1980) [-, 1/m, -, 1/m]
OPENBF_H0 = (0.2802, -5.053e2, 0.1324, -0.1114e2)
# openBF's Kelvin-Voigt wall: Gamma = b1 / (2 R0) + b0 [Pa s m, Pa s m^2]
OPENBF_B0, OPENBF_B1 = 0.6, 0.00150


class Profile(ABC):
    """Base of the profiles: ``at(x)``, ``is_uniform()``, ``to_dict()``."""
    kind = ""

    @abstractmethod
    def at(self, x):
        """The values [SI] at the fractional positions x in [0, 1]."""

    def is_uniform(self) -> bool:
        return all(p.is_uniform() for p in self._parts())

    def to_dict(self) -> dict:
        out = {"kind": self.kind}
        for name, value in vars(self).items():
            out[name] = value.to_dict() if isinstance(value, Profile) else value
        return out

    def _parts(self):
        return [v for v in vars(self).values() if isinstance(v, Profile)]

    def scaled(self, factor: float) -> "Profile":
        return Scaled(self, float(factor))


@dataclass(eq=False)
class Linear(Profile):
    proximal: float
    distal: float
    kind = "linear"

    @classmethod
    def uniform(cls, value: float) -> "Linear":
        return cls(float(value), float(value))

    def at(self, x):
        x = np.asarray(x, dtype=float)
        if self.proximal == self.distal:
            return np.full(x.shape, self.proximal, dtype=float)
        return self.proximal + (self.distal - self.proximal) * x

    def is_uniform(self) -> bool:
        return self.proximal == self.distal


@dataclass(eq=False)
class RadiusArea(Profile):
    radius: Linear
    kind = "radius_area"

    def at(self, x):
        return math.pi * self.radius.at(x) ** 2


@dataclass(eq=False)
class WallStiffness(Profile):
    E: Profile
    h: Profile
    A0: Profile
    nu: float = 0.5
    kind = "wall_stiffness"

    def at(self, x):
        return physics.beta_from_wall(self.E.at(x), self.h.at(x), self.A0.at(x), self.nu)


@dataclass(eq=False)
class WallViscosity(Profile):
    phi: Profile
    h: Profile
    kind = "wall_viscosity"

    def at(self, x):
        return physics.gamma_from_wall_viscosity(self.phi.at(x), self.h.at(x))


@dataclass(eq=False)
class OpenBFWallThickness(Profile):
    radius: Linear
    kind = "openbf_wall_thickness"

    def at(self, x):
        return openbf_wall_thickness(self.radius.at(x))


@dataclass(eq=False)
class OpenBFWallViscosity(Profile):
    radius: Linear
    kind = "openbf_wall_viscosity"

    def at(self, x):
        return openbf_wall_viscosity(self.radius.at(x))


@dataclass(eq=False)
class Scaled(Profile):
    of: Profile
    factor: float
    kind = "scaled"

    def at(self, x):
        return self.factor * self.of.at(x)


def openbf_wall_thickness(R0):
    """openBF's default wall thickness h0 [m] for a lumen radius R0 [m]."""
    a, b, c, d = OPENBF_H0
    R0 = np.asarray(R0, dtype=float)
    return R0 * (a * np.exp(b * R0) + c * np.exp(d * R0))


def openbf_wall_viscosity(R0):
    """openBF's Kelvin-Voigt coefficient Gamma(R0) = b1 / (2 R0) + b0 [Pa s m], R0 in m."""
    return OPENBF_B1 * 0.5 / np.asarray(R0, dtype=float) + OPENBF_B0


_KINDS = {cls.kind: cls for cls in (Linear, RadiusArea, WallStiffness, WallViscosity,
                                    OpenBFWallThickness, OpenBFWallViscosity, Scaled)}


def profile_from_dict(d: dict) -> Profile:
    """The profile ``Profile.to_dict`` wrote (KeyError/TypeError on anything else)."""
    cls = _KINDS[d["kind"]]
    args = {k: (profile_from_dict(v) if isinstance(v, dict) else v) for k, v in d.items() if k != "kind"}
    return cls(**args)
