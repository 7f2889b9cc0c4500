"""Physical terms, one per module (DESIGN principle 1).

Every term derives from :class:`sphehd.physics.base.Term`, which declares each hook of
the projection step with a no-op default; the stages themselves, in their fixed order,
live in :mod:`sphehd.timestepping`.
"""
from .base import Term
from .gravity import Gravity
from .viscosity import Viscosity

__all__ = ["Term", "Gravity", "Viscosity"]
