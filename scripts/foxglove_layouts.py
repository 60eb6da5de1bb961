"""Write the Foxglove layouts of config/foxglove/ (one per rig) from the rigs' scenarios.

Usage: python scripts/foxglove_layouts.py   (from the repository root, the workspace sourced)
"""

import json
import os

from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.live_view import foxglove_layout
from maglev_common.topics import NAMESPACE

#: The scenario each rig's layout is drawn from (its controller set decides the plotted coordinates).
LAYOUT_SCENARIOS = {'costa_vehicle': 'costa_sensor_offset', 'mota_ball': 'mota_ball_redesign',
                    'rabelo_beam': 'rabelo_beam_small_step', 'dasilva_plate': 'dasilva_plate_decoupled'}


def layout_text(scenario):
    """The layout of ``scenario``'s rig as the file holds it."""
    plan = compile_scenario(os.path.join('config', 'scenarios', f'{scenario}.yaml'))
    return json.dumps(json.loads(foxglove_layout(plan, NAMESPACE).to_json()), indent=2) + '\n'


def main():
    for rig, scenario in LAYOUT_SCENARIOS.items():
        path = os.path.join('config', 'foxglove', f'{rig}.json')
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(layout_text(scenario))
        print(f'wrote {path} (from {scenario})')


if __name__ == '__main__':
    main()
