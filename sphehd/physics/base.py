"""The term contract: every hook a physics term may take part in, each with a no-op default.

The projection step (:func:`sphehd.timestepping.projection_step`) calls the hooks of every
term of the model in one fixed order, without asking which hooks a term has (DESIGN
principle 13):

1. ``geometry_stage(model, ctx)``   interface geometry into the step context
2. ``heat_stage(model, ctx)``       thermal stage (returns its solve's statistics or None)
3. ``potential_stage(model, ctx)``  potential solve (returns its statistics or None)
4. ``acceleration(model, ctx)``     force per unit mass, (n, dim), or None (no force)
5. ``implicit_step(model, ctx, v_star, dt)``  implicit part of a force: (v*, [infos])
6. PPE: ``uniform_acceleration(model)``, the uniform body acceleration, (dim,) or None,
   which the wall ghosts of the pressure and of the PPE source read
7. move: ``shift(model, ctx, dr)`` adds a displacement to the particle shift (``dr``,
   (n, dim), or None when there is none yet); ``carried_fields(model, ctx)`` names the
   fields the shift corrects (name -> extended array)
8. ``post_step(model, ctx)``        after the step is committed and the clock advanced

Besides the stages: ``check(model)`` raises configuration errors when the model is built
(before any JIT), ``max_dt(model)`` bounds the time step ((dt, name) or None), and
``state()`` / ``set_state(st)`` hold what the term carries from one step to the next (the
checkpoint is the union of every object's state, DESIGN principle 14).

A new term derives from :class:`Term`, overrides the hooks it needs and is passed to
:class:`sphehd.model.Model` in ``terms``; the step does not change. A term switched off
is absent from the list.
"""
from __future__ import annotations


class Term:
    """Base of every physics term: each hook is declared here and does nothing."""

    #: prefix of the term's keys in a checkpoint (``term_<name>_<key>``) and its name in
    #: time-step bounds; unique among the terms of a model
    name = "term"

    def check(self, model) -> None:
        """Raise :class:`sphehd.params.ConfigError` for a configuration the term cannot
        run (called once, when the model is built)."""

    # -- stages, in the order of the step ----------------------------------------------
    def geometry_stage(self, model, ctx) -> None:
        """Stage 1: interface geometry at the step's positions, into ``ctx``."""

    def heat_stage(self, model, ctx):
        """Stage 2: the thermal stage; returns its solve's statistics or None."""
        return None

    def potential_stage(self, model, ctx):
        """Stage 3: the potential solve; returns its solve's statistics or None."""
        return None

    def acceleration(self, model, ctx):
        """Stage 4: force per unit mass, shape (n, dim); None for none."""
        return None

    def implicit_step(self, model, ctx, v_star, dt):
        """Stage 5: the implicit part of the term applied to the predicted velocity
        ``v_star`` (n, dim); returns (v*, list of solve statistics)."""
        return v_star, []

    def uniform_acceleration(self, model):
        """Stage 6 (PPE): the uniform body acceleration of the term, shape (dim,), or
        None; the pressure ghosts at walls carry its hydrostatic jump."""
        return None

    def shift(self, model, ctx, dr):
        """Stage 7 (move): the particle shift ``dr`` ((n, dim) or None) with the term's
        displacement added; returns it."""
        return dr

    def carried_fields(self, model, ctx) -> dict:
        """Stage 7 (move): fields carried by the particles that the shift corrects, name ->
        array over fluid particles and ghosts (n_all,)."""
        return {}

    def post_step(self, model, ctx) -> None:
        """Stage 8: after the step is committed (``model.time`` is the new time)."""

    # -- time step and checkpoint ------------------------------------------------------
    def max_dt(self, model):
        """(dt, name) of the term's time-step bound, or None for none."""
        return None

    def state(self) -> dict:
        """What the term carries across steps (arrays and scalars by name)."""
        return {}

    def set_state(self, st: dict) -> None:
        """Restore :meth:`state` (``st`` holds the keys it returned)."""
