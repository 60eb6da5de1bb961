"""Stability map of seed 003's point leads: one point alone vs three together, over gain and driver lag.

Runs the one-point and three-point scenarios of the triangular plate in the
no-ROS closed loop (the same models as the graph, sensor models on) for lead
gains K (A/m) and driver time constants, and prints one markdown row per case
next to the linear prediction (the spectral radius of the sampled point loop
on the mass each case sees: the pivot mass for one point, the tilt modes for
three; docs/rigs.md).  About 2 minutes::

    source ./env.sh && python scripts/plate_sweep.py
"""

import itertools
import math

import control

from maglev_bringup.closed_loop import ClosedLoop
from maglev_bringup.metrics import compute_metrics
from maglev_bringup.scenario import compile_scenario
from maglev_controllers.lead import sampled_point_loop
from maglev_plant.plate import lamina_inertia, modal_masses, point_geometry, point_mass_matrix

GAINS_A_PER_M = (-370.0, -800.0, -1200.0, -1500.0)
DRIVER_TIME_CONSTANTS_S = (0.0, 1e-3, 2e-3, 3e-3)
DRIVER_GAIN_A_PER_V = 0.4
SCENARIOS = {'one point': 'config/scenarios/dasilva_plate_one_point.yaml',
             'three points': 'config/scenarios/dasilva_plate_three_leads.yaml'}


def outcome(path, gain, tau):
    """``stable`` of one nonlinear run with lead gain ``gain`` (A/m) and driver lag ``tau`` (s, 0: ideal)."""
    plan = compile_scenario(path)
    plant = plan.node('plant_node').parameters
    plant.update(driver_model='ideal') if tau == 0.0 else plant.update(driver_time_constant_s=tau)
    for node in plan.controller_nodes():
        node.parameters['gain'] = gain / DRIVER_GAIN_A_PER_V
    metrics = compute_metrics(ClosedLoop(plan).run().arrays(), plan)
    return metrics['stable']


def predicted_radius(plan, gain, tau):
    """Largest spectral radius of the sampled point loop over the masses a case sees."""
    p = plan.node('plant_node').parameters
    geometry = point_geometry(p['magnet_radius'], p['magnet_angles_deg'])
    inertias = lamina_inertia(p['mass'], p['plate_side'])
    x0 = 0.0185
    weight = p['mass'] * p['gravity'] / 3.0
    k_x, k_i = 2.0 * weight / x0, 2.0 * weight / (x0 * math.sqrt(weight / p['force_constant']))
    masses = {'one point': [point_mass_matrix(geometry, p['mass'], inertias)[0, 0]],
              'three points': list(modal_masses(geometry, p['mass'], inertias))}
    return {case: max(max(abs(control.poles(sampled_point_loop(m, k_x, k_i, gain, 1000.0, tau)))) for m in ms)
            for case, ms in masses.items()}


def main():
    plan = compile_scenario(SCENARIOS['three points'])
    print('| K [A/m] | driver tau [ms] | ' + ' | '.join(f'{c}: stable (linear radius)' for c in SCENARIOS) + ' |')
    print('|---|---|' + '---|' * len(SCENARIOS))
    for gain, tau in itertools.product(GAINS_A_PER_M, DRIVER_TIME_CONSTANTS_S):
        radius = predicted_radius(plan, gain, tau)
        cells = [f'{"yes" if outcome(path, gain, tau) else "no"} ({radius[case]:.4f})'
                 for case, path in SCENARIOS.items()]
        print(f'| {gain:g} | {"ideal" if tau == 0.0 else f"{tau * 1e3:g}"} | ' + ' | '.join(cells) + ' |', flush=True)


if __name__ == '__main__':
    main()
