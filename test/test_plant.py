"""The nonlinear body: equilibrium, free fall, stops, and the seed's moment equations."""

import numpy as np
import pytest

from maglev_common.validation import ConfigError
from maglev_plant.coil import CoilParameters, current_rates, settled_currents
from maglev_plant.config import PLANT_PARAMETERS, build_plant
from maglev_common.parameters import resolve


def _plant(**values):
    return build_plant(resolve(PLANT_PARAMETERS, values, 'plant_node'))


def test_equilibrium_volts_hold_the_body_still():
    plant = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0])
    volts = plant.body.equilibrium_volts()
    # F0 = M g / 4 = 239.3 N per magnet at 5 mm: v = z sqrt(F/kv) ~ 2.87 V for kv = 7.22e-4 (docs/seeds/001_costa_vehicle.md sec. 5).
    assert volts[0] == pytest.approx(5e-3 * np.sqrt(97.6 * 9.807 / 4 / 6.0e-4))
    for _ in range(100):
        plant.advance(volts)
    np.testing.assert_allclose(plant.body.position, [5e-3, 0, 0, 0], atol=1e-9)


def test_coils_off_the_body_falls_at_g_onto_the_rest_stop():
    plant = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0], actuation='on_arrival')
    assert plant.sample(0).sensor_accelerations[0] == pytest.approx(0.0, abs=1e-9)
    plant.advance([0.0] * 4)
    assert plant.sample(1).sensor_accelerations[0] == pytest.approx(9.807)
    for _ in range(300):
        plant.advance([0.0] * 4)
    sample = plant.sample(301)
    assert all(sample.at_stop)
    np.testing.assert_allclose(sample.magnet_gaps, 7.5e-3, atol=2e-5)   # resting on the pads


def test_next_tick_actuation_applies_the_command_of_sample_k_from_tick_k_plus_1():
    """The command of sample 0 (coils off) takes effect at tick 1: over the first period the body is held
    on its initial (equilibrium) command, then it falls at g; on_arrival it falls from tick 0."""
    delayed = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0], actuation='next_tick')
    prompt = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0], actuation='on_arrival')
    delayed.sample(0), prompt.sample(0)
    delayed.advance([0.0] * 4)
    assert delayed.sample(1).sensor_accelerations[0] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(delayed.body.position, [5e-3, 0, 0, 0], atol=1e-12)
    delayed.advance([0.0] * 4)
    prompt.advance([0.0] * 4)
    assert delayed.sample(2).sensor_accelerations[0] == pytest.approx(9.807)
    # one period behind (the equilibrium held over the first period drifts by ~1e-20 m in rounding)
    np.testing.assert_allclose(delayed.body.position, prompt.body.position, rtol=0, atol=1e-15)


def test_an_unknown_actuation_is_refused_naming_the_choices():
    with pytest.raises(ConfigError, match="plant_node.actuation: 'asap' is not one of next_tick, on_arrival"):
        _plant(actuation='asap')


def test_corner_forces_give_the_moments_of_eqs_3_36_to_3_38():
    plant = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0])
    body = plant.body
    volts = [2.6, 2.9, 3.1, 2.7]
    body.coil_volts = volts
    f = body.sample().magnet_forces
    qdd = body.accelerations(body.position, body.velocity, volts)
    B, L = 0.1575, 0.2565
    assert qdd[1] * 5.9156 == pytest.approx((f[0] + f[1] - f[2] - f[3]) * B)
    assert qdd[2] * 7.9287 == pytest.approx((-f[0] + f[1] + f[2] - f[3]) * L)
    assert qdd[3] * 5.9156 == pytest.approx((f[0] - f[1] + f[2] - f[3]) * B)
    assert qdd[0] * 97.6 == pytest.approx(97.6 * 9.807 - sum(f))


def test_added_mass_step_takes_effect_at_its_instant():
    plant = _plant(**{'initial_position': [5e-3, 0.0, 0.0, 0.0], 'control_rate_hz': 1000.0,
                      'added_mass.times_s': [0.002], 'added_mass.values_kg': [10.0]})
    volts = plant.body.equilibrium_volts()
    plant.sample(1)
    assert plant.body.added_mass == 0.0
    plant.sample(2)
    assert plant.body.added_mass == 10.0
    plant.body.coil_volts = volts
    assert plant.body.sample().sensor_accelerations[0] == pytest.approx(10 * 9.807 / 107.6)


def test_initial_gap_outside_the_stops_is_rejected():
    with pytest.raises(ValueError, match=r'plant_node.initial_position: puts magnet 1 at a gap of 9.000 mm'):
        _plant(initial_position=[9e-3, 0.0, 0.0, 0.0])


class _Coils:
    """One R-L coil through the compiled equations, on lists."""

    def __init__(self, **kwargs):
        self.model, self.constants, self.kf = CoilParameters(magnet_kv=(7.22e-4,), **kwargs).kernel()

    def settled_currents(self, volts):
        return settled_currents(np.array(volts, dtype=float), self.constants).tolist()

    def current_rates(self, currents, volts, gaps, gap_rates, floor):
        arrays = [np.array(x, dtype=float) for x in (currents, volts, gaps, gap_rates)]
        return current_rates(self.model, self.constants, self.kf, *arrays, floor).tolist()


def _coils(**kwargs):
    return _Coils(**kwargs)


def test_coil_settles_at_the_seeds_static_gain_and_lags_with_its_current_loop():
    coils, k_pot, r, k_a = _coils(), 1.68, 10.0, 400.0
    gap = 5e-3
    inductance = 2.0 * 7.22e-4 * k_pot ** 2 / gap
    assert inductance == pytest.approx(0.816, abs=0.001)        # docs/seeds/001_costa_vehicle.md sec. 5: L(5 mm) ~ 0.816 H
    settled = coils.settled_currents([2.87])[0]
    assert coils.current_rates([settled], [2.87], [gap], [0.0], 1e-5) == [pytest.approx(0.0, abs=1e-12)]
    # 10 mA below the reference: first-order return at (R + K_a) / L.
    rate = coils.current_rates([settled - 0.01], [2.87], [gap], [0.0], 1e-5)[0]
    assert rate == pytest.approx(0.01 * (r + k_a) / inductance, rel=1e-9)
    # A large step saturates the stage at the 55 V supply.
    rate = coils.current_rates([settled], [5.0], [gap], [0.0], 1e-5)[0]
    assert rate == pytest.approx((55.0 - r * settled) / inductance, rel=1e-9)
    # The current does not reverse; a closing gap raises L and induces a current (motional EMF).
    assert coils.current_rates([0.0], [0.0], [gap], [0.0], 1e-5) == [0.0]
    rate = coils.current_rates([settled], [2.87], [gap], [-0.01], 1e-5)[0]
    assert rate == pytest.approx(-2.0 * 7.22e-4 * k_pot ** 2 * settled * 0.01 / gap ** 2 / inductance, rel=1e-9)


def test_coil_parameters_are_checked():
    with pytest.raises(ConfigError, match='plant.coil_resistance'):
        CoilParameters(magnet_kv=(7.22e-4,), resistance=0.0)


@pytest.mark.parametrize('rate', [125.0, 250.0, 1000.0, 5000.0])
def test_full_voltage_pulls_the_magnets_onto_the_rail_and_not_through_it(rate):
    """The iron-core force saturates, so the rail stop holds a magnet at full command at every step
    size the lockstep and the emulated device use: no gap below zero, the magnets resting at the rail."""
    plant = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0], control_rate_hz=rate)
    lowest = np.inf
    for _ in range(round(0.3 * rate)):
        plant.advance([5.0, 5.0, 5.0, 5.0])
        lowest = min(lowest, min(plant.sample(0).magnet_gaps))
    sample = plant.sample(0)
    assert all(sample.at_stop)
    assert 0.1e-3 < lowest and max(sample.magnet_gaps) < 0.5e-3        # on the rail stop (0.5 mm), not past it
    np.testing.assert_allclose(sample.magnet_forces, 1.5 ** 2 * 1.92e-3 / (4e-7 * np.pi), rtol=1e-3)  # B_s^2 A / mu_0


def test_without_saturation_the_integration_leaves_the_physical_range_and_says_so():
    """The 1/z^2 law alone pulls a magnet through the rail's penalty contact: the plant refuses the state."""
    from maglev_plant.plant import UnphysicalState
    plant = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0], control_rate_hz=250.0, pole_face_area=0.0)
    with pytest.raises(UnphysicalState, match=r'magnet \d gap -?[\d.]+ mm is outside the physical range '
                                              r'\[0, 14.5\] mm \(through the rail\)'):
        for _ in range(100):
            plant.advance([5.0, 5.0, 5.0, 5.0])


def test_the_force_law_is_the_seeds_below_the_knee_and_saturates_above():
    from maglev_plant.body import MU_0, saturated_force
    area, b_sat = 1.92e-3, 1.5
    knee = (0.8 * b_sat) ** 2 * area / MU_0
    assert saturated_force(720.0, knee, b_sat, area) == 720.0          # 5 V at 5 mm, k_v 7.2e-4: unchanged
    above = [saturated_force(f, knee, b_sat, area) for f in (knee * 1.0001, 2 * knee, 10 * knee, 1e9)]
    assert above[0] == pytest.approx(knee * 1.0001, rel=1e-6)             # continuous, slope 1 at the knee
    assert above == sorted(above) and above[-1] == pytest.approx(b_sat ** 2 * area / MU_0, rel=1e-9)
    plant = _plant(initial_position=[5e-3, 0.0, 0.0, 0.0])
    assert plant.body.forces([5e-3, 0, 0, 0], [0] * 4, [5.0] * 4)[0].tolist() == \
        pytest.approx([kv * (5.0 / 5e-3) ** 2 for kv in (6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4)], rel=1e-15)
