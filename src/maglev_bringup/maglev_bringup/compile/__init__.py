"""The compiler: scenario, rig and controller files into a validated :class:`~maglev_bringup.compile.plan.GraphPlan`.

No ROS and no runner: a plan is data (the nodes in data-flow order with their parameter values), checked
whole before anything starts. Rig kinds (:mod:`maglev_bringup.compile.rigs`) say what a rig is made of."""
