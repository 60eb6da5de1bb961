"""Stability of the rigid-body sets against the plant's torsional stiffness, damping and k_v.

Runs the chapter-6 sensor-offset experiment in the no-ROS closed loop (the same
models as the graph) for the rigid RLQ and the rigid H2/Hinf sets, over a grid of
torsional resonance w (k = I_t w^2), damping ratio and plant k_v (Table C.4 as the
controllers assume, or the theoretical 7.22e-4 on every magnet), and prints one
markdown row per case (docs/comparison.md).  About 3 minutes::

    source ./env.sh && python scripts/torsion_sweep.py
"""

import itertools

from maglev_bringup.closed_loop import ClosedLoop
from maglev_bringup.metrics import compute_metrics
from maglev_bringup.scenario import compile_scenario

TORSION_INERTIA = 5.9156   # I_t = I_xx, kg m^2
SCENARIOS = {'RLQ / rigid': 'config/scenarios/costa_sensor_offset_rigid.yaml',
             'H2/Hinf / rigid': 'config/scenarios/costa_sensor_offset_hinf.yaml'}
RESONANCES_RAD_S = (0.0, 10.0, 20.0, 30.0, 40.0)   # the prototype's resonances: 10 and 40 rad/s (sec. 2.5)
DAMPING_RATIOS = (0.02, 0.1)
PLANT_KV = {'Table C.4': None, 'theoretical 7.22e-4': [7.22e-4] * 4}


def outcome(path, stiffness, damping, kv):
    """``(stable, torsion RMS (rad), final true torsion (rad))`` of one case."""
    plan = compile_scenario(path)
    plant = plan.node('plant_node').parameters
    plant['stiffness'] = [0.0, 0.0, 0.0, stiffness]
    plant['damping'] = [0.0, 0.0, 0.0, damping]
    if kv is not None:
        plant['magnet_kv'] = kv
    arrays = ClosedLoop(plan).run().arrays()
    metrics = compute_metrics(arrays, plan)
    return metrics['stable'], metrics['signals']['torsion']['rms_deviation'], arrays['true_position'][-1, 3]


def main():
    print('| w [rad/s] | zeta | plant k_v | ' + ' | '.join(f'{label}: stable, xi RMS, final xi' for label in SCENARIOS)
          + ' |')
    print('|---|---|---|' + '---|' * len(SCENARIOS))
    for w, zeta, (kv_label, kv) in itertools.product(RESONANCES_RAD_S, DAMPING_RATIOS, PLANT_KV.items()):
        if w == 0.0 and zeta != DAMPING_RATIOS[0]:
            continue   # no stiffness: the damping ratio is undefined, run once undamped
        stiffness = TORSION_INERTIA * w * w
        damping = 2.0 * zeta * TORSION_INERTIA * w
        cells = []
        for path in SCENARIOS.values():
            stable, rms, final = outcome(path, stiffness, damping, kv)
            cells.append(f'{"yes" if stable else "no"}, {rms * 1e3:.2f} mrad, {final * 1e3:+.2f} mrad')
        print(f'| {w:g} | {zeta if w else 0:g} | {kv_label} | ' + ' | '.join(cells) + ' |', flush=True)


if __name__ == '__main__':
    main()
