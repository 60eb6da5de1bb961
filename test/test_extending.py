"""A rig kind from outside the built-in registry (one module + a rig file) runs in every mode.

``test/toy_rigs/laser_ball.py`` is what docs/extending.md describes: seed 002's
ball read by a laser gap sensor whose node class is not in any installed
package.  The scenario compiler, the no-ROS loop, the one-process-per-node
graph (the laser node in a container of its own) and the composed graph take
everything from its ``RIG_KIND``.
"""

import os
import re
import sys

import numpy as np
import pytest
import yaml
from modes import importable_by_the_nodes, run_in_every_mode

from maglev_common.validation import ConfigError

HERE = os.path.dirname(os.path.abspath(__file__))

RIG = {
    'name': 'laser_ball',
    'kind': 'toy_rigs.laser_ball',
    'description': 'seed 002 ball, laser triangulation sensor',
    'plant': {'mass': 0.04, 'force_constant': 1.0e-4, 'coil_resistance': 1.2, 'coil_inductance': 0.01,
              'initial_position': [0.012], 'rest_gap': 0.02, 'min_gap': 0.002},
    'laser': {'channel_ids': ['gap_1'], 'volts_per_m': 300.0, 'offset_volts': 0.5},
}
SCENARIO = {
    'name': 'laser_ball_step', 'rig': 'laser_ball', 'controllers': 'mota_ball_redesign',
    'duration_s': 3.0, 'control_rate_hz': 100.0, 'initial': {'heave': 0.012},
    'references': {'heave': [{'time_s': 1.0, 'value': 0.013}]},
    'metrics': {'reference_step': {'signal': 'heave', 'time_s': 1.0}},
}


@pytest.fixture
def toy_scenario(private_config, tmp_path, monkeypatch):
    """The toy rig in a private config/, its package importable here and in the node processes."""
    monkeypatch.syspath_prepend(HERE)
    importable_by_the_nodes(monkeypatch, HERE)
    (private_config / 'rigs' / 'laser_ball.yaml').write_text(yaml.safe_dump(RIG))
    path = tmp_path / 'laser_ball_step.yaml'
    path.write_text(yaml.safe_dump(SCENARIO))
    return str(path)


@pytest.mark.graph
def test_a_rig_kind_of_ones_own_runs_in_every_mode_with_the_same_result(toy_scenario, tmp_path):
    metrics = run_in_every_mode(toy_scenario, tmp_path, samples=301)
    step = metrics['no-ros']['signals']['heave']['reference_step']
    assert 0.0 < step['overshoot_pct'] < 40.0 and step['settling_time_s'] < 1.5, step   # docs/rigs.md: 17 %, 1.07 s
    # The graph runs the same models on the same samples: the same numbers, in every mode.
    for mode in ('graph', 'composed'):
        assert metrics[mode]['signals'] == metrics['no-ros']['signals'], mode


def test_the_toy_rig_compiles_to_its_own_nodes_and_models(toy_scenario):
    from maglev_bringup.compile.plan import Role
    from maglev_bringup.compile.scenario import compile_scenario
    from maglev_bringup.simulate.closed_loop import ClosedLoop
    plan = compile_scenario(toy_scenario)
    assert plan.kind == 'toy_rigs.laser_ball'
    sensor = plan.role(Role.SENSOR)[0]
    assert (sensor.plugin, sensor.executable) == ('toy_rigs.laser_ball:LaserGapSensorNode', None)
    assert plan.sensor_topics == ['position_sensors/volts']
    # The measurement inverts the laser's line: the measured gap is the true gap.
    record = ClosedLoop(plan).run().arrays()
    assert np.allclose(record['measured_gaps'], record['true_sensor_gaps'], atol=1e-12)


def test_an_unknown_or_broken_rig_kind_is_a_named_error(private_config, tmp_path, monkeypatch):
    from maglev_bringup.compile.scenario import compile_scenario
    monkeypatch.syspath_prepend(HERE)
    for kind, message in (('laser_bal', "'laser_bal' is not a registered rig kind (entry points maglev.rig_kinds: "
                                        "ems_vehicle, levitated_ball, pivoted_beam, triangular_plate)"),
                          ('toy_rigs.nowhere', "cannot import the rig kind module 'toy_rigs.nowhere'"),
                          ('maglev_bringup.compile.plan', "module 'maglev_bringup.compile.plan' defines no RIG_KIND")):
        (private_config / 'rigs' / 'laser_ball.yaml').write_text(yaml.safe_dump(dict(RIG, kind=kind)))
        path = tmp_path / 'scenario.yaml'
        path.write_text(yaml.safe_dump(SCENARIO))
        with pytest.raises(ConfigError, match=r'rig\.kind: ' + re.escape(message)):
            compile_scenario(str(path))
    assert 'toy_rigs.nowhere' not in sys.modules
