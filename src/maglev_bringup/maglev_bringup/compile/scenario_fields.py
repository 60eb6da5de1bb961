"""The scenario language's recurring fields, read and checked with errors that name them.

Used by the scenario compiler and by every rig kind: a mapping section, a list
of timed steps, and the plant values every lockstep plant takes from the run
(rate, duration, time-outs, added-mass and force/torque steps).
"""

from maglev_common.validation import ConfigError, choice, finite, known_keys, non_negative

#: The sections every rig file may have, whatever its kind.
RIG_HEADER = ('name', 'description', 'extends', 'kind')
#: The defaults of ``metrics.rms``: seed 001's Table 6.1, 500 points 8.2 ms apart (eq. 6.1).
RMS_PERIOD_S = 8.2e-3
RMS_POINTS = 500


def section(field_name, mapping, key):
    """``mapping[key]`` as a dict ({} if absent or null), or a named error."""
    value = mapping.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f'{field_name}.{key}' if field_name else key,
                          f'must be a mapping, got {type(value).__name__}')
    return dict(value)


def steps(field_name, entries, value_key, ramps=False, check=finite):
    """``(times, values[, ramps])`` from a list of ``{time_s, <value_key>[, ramp_s]}`` steps."""
    if not isinstance(entries, list):
        raise ConfigError(field_name, 'must be a list of {time_s, %s} steps' % value_key)
    times, values, ramp_times = [], [], []
    for i, entry in enumerate(entries):
        where = f'{field_name}[{i}]'
        known_keys(where, entry, ('time_s', value_key) + (('ramp_s',) if ramps else ()))
        for key in ('time_s', value_key):
            if key not in entry:
                raise ConfigError(f'{where}.{key}', 'is required')
        t = non_negative(f'{where}.time_s', entry['time_s'], 's')
        if times and t <= times[-1]:
            raise ConfigError(f'{where}.time_s', 'steps must be in strictly increasing time order')
        times.append(t)
        values.append(check(f'{where}.{value_key}', entry[value_key]))
        ramp_times.append(non_negative(f'{where}.ramp_s', entry.get('ramp_s', 0.0), 's'))
        if i and times[-2] + ramp_times[-2] > t:
            raise ConfigError(f'{field_name}[{i - 1}].ramp_s', 'the ramp must end before the next step starts')
    return (times, values, ramp_times) if ramps else (times, values)


def fault_kind(field_name, value):
    """A sensor fault's ``kind``: ok, stuck or dropout."""
    return choice(field_name, value, ('ok', 'stuck', 'dropout'))


def rig_sections(rig, kind_sections):
    """Check that the rig file has only the common sections and those of its kind."""
    known_keys('rig', rig, RIG_HEADER + tuple(kind_sections))


def refuse(spec, keys, kind):
    """A scenario key the rig kind has no use for is an error, not silently ignored."""
    for key in keys:
        if key in spec:
            raise ConfigError(key, f'is not available on the {kind} rig')


def plant_run_values(plant, settings):
    """The lockstep plant's run values (rate, duration, actuation, time-outs) into ``plant``."""
    plant.update(control_rate_hz=settings.rate_hz, duration_s=settings.duration_s, actuation=settings.actuation)
    if 'startup_s' in settings.timeouts:
        plant['startup_timeout_s'] = settings.timeouts['startup_s']
    if 'command_s' in settings.timeouts:
        plant['command_timeout_s'] = settings.timeouts['command_s']


def plant_disturbances(plant, disturbances, dofs):
    """The added-mass steps and the torque steps per coordinate of ``dofs`` into the plant's values."""
    if 'added_mass' in disturbances:
        times, values = steps('disturbances.added_mass', disturbances['added_mass'], 'value_kg')
        plant.update({'added_mass.times_s': times, 'added_mass.values_kg': values})
    torques = known_keys('disturbances.torque', disturbances.get('torque', {}), dofs)
    for dof, entries in torques.items():
        times, values = steps(f'disturbances.torque.{dof}', entries, 'value')
        plant.update({f'torque.{dof}.times_s': times, f'torque.{dof}.values': values})
