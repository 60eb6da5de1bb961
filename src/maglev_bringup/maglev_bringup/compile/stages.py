"""A plan's stages as plain objects, built by the same factories from the same values as the nodes.

:func:`build_stages` is what the compiler runs once on every plan (so that the cross-field checks a
node makes at start-up fail before any process starts) and what the no-ROS loop
(:mod:`maglev_bringup.simulate.closed_loop`) and the emulated device step.
"""

from typing import NamedTuple

from maglev_controllers.config import build_allocation, build_controller

from .rigs import rig_kind


class Stages(NamedTuple):
    """The built stages of a :class:`~maglev_bringup.compile.plan.GraphPlan`."""

    models: object        # the rig kind's RigModels: plant, sensors, measurement
    controllers: list     # [(dof, controller)] in the plan's order
    allocation: object    # the allocation model


def rig_models(plan):
    """The :class:`~maglev_bringup.compile.plan.RigModels` of a plan, from its rig kind."""
    return rig_kind(plan.kind).models(plan)


def build_stages(plan):
    """Every stage of ``plan`` built (raises :class:`~maglev_common.validation.ConfigError` naming the
    field a stage refuses)."""
    return Stages(models=rig_models(plan),
                  controllers=[(n.dof, build_controller(n.plugin, n.parameters)) for n in plan.controller_nodes()],
                  allocation=build_allocation(plan.allocation().parameters))
