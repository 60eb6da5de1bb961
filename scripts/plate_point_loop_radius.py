"""Linear prediction for the stability map of seed 003's point leads (docs/rigs.md).

For the grid of the sweeps ``config/sweeps/dasilva_plate_{one_point,three_leads}_map.yaml``
(lead gains K in A/m, driver time constants), prints the largest spectral radius of
the sampled point loop (:func:`maglev_controllers.lead.sampled_point_loop`) over the
masses each case sees: the pivot mass for one point alone, the plate's modal masses
for three points together.  The nonlinear outcomes beside it come from the sweeps::

    source ./env.sh && python scripts/plate_point_loop_radius.py
"""

import itertools
import math

import control

from maglev_bringup.compile.scenario import compile_scenario
from maglev_controllers.lead import sampled_point_loop
from maglev_plant.plate import lamina_inertia, modal_masses, point_geometry, point_mass_matrix

GAINS_A_PER_M = (-370.0, -800.0, -1200.0, -1500.0)
DRIVER_TIME_CONSTANTS_S = (0.0, 1e-3, 2e-3, 3e-3)
THREE_POINTS = 'config/scenarios/dasilva_plate_three_leads.yaml'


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
    plan = compile_scenario(THREE_POINTS)
    print('| K [A/m] | driver tau [ms] | one point: linear radius | three points: linear radius |')
    print('|---|---|---|---|')
    for gain, tau in itertools.product(GAINS_A_PER_M, DRIVER_TIME_CONSTANTS_S):
        radius = predicted_radius(plan, gain, tau)
        print(f'| {gain:g} | {"ideal" if tau == 0.0 else f"{tau * 1e3:g}"} | {radius["one point"]:.4f} | '
              f'{radius["three points"]:.4f} |', flush=True)


if __name__ == '__main__':
    main()
