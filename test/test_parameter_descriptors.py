"""Parameter descriptors as ROS tools show them: numeric ranges as FloatingPointRange / IntegerRange."""

import math
import sys

import pytest
from rcl_interfaces.msg import ParameterType

from maglev_common.node import INT64, parameter_descriptor
from maglev_common.parameters import ParameterSpec
from maglev_common.validation import ConfigError
from maglev_controllers.config import RLQ_PARAMETERS


def _spec(name):
    return next(s for s in RLQ_PARAMETERS if s.name == name)


def test_a_float_parameter_carries_its_range_and_its_text():
    descriptor = parameter_descriptor(_spec('reference'))
    assert descriptor.type == ParameterType.PARAMETER_DOUBLE and not descriptor.read_only
    (fp_range,) = descriptor.floating_point_range
    assert (fp_range.from_value, fp_range.to_value, fp_range.step) == (-1.0, 1.0, 0.0)
    assert descriptor.additional_constraints == '[-1, 1] m or rad'
    assert not descriptor.integer_range


def test_an_integer_range_is_rounded_inward_and_infinite_bounds_become_the_largest_values():
    (int_range,) = parameter_descriptor(ParameterSpec('bits', 12, 'A/D bits', '', 0.5, 24.9)).integer_range
    assert (int_range.from_value, int_range.to_value, int_range.step) == (1, 24, 0)
    (unbounded,) = parameter_descriptor(ParameterSpec('seed', 1, 'noise seed', '', 0)).integer_range
    assert (unbounded.from_value, unbounded.to_value) == (0, INT64[1])
    (above,) = parameter_descriptor(ParameterSpec('gain', 1.0, 'a gain', '', high=5.0)).floating_point_range
    assert (above.from_value, above.to_value) == (-sys.float_info.max, 5.0)
    assert math.isfinite(above.from_value)


@pytest.mark.parametrize('spec', [ParameterSpec('gains', [1.0, 2.0], 'gains', 'N/m', 0.0, 10.0),
                                  ParameterSpec('method', 'lqr', 'design', choices=('lqr', 'explicit')),
                                  ParameterSpec('ideal', False, 'exact readings')])
def test_lists_strings_and_flags_have_no_ros_range(spec):
    descriptor = parameter_descriptor(spec)
    assert not descriptor.floating_point_range and not descriptor.integer_range
    assert descriptor.additional_constraints == spec.range_text()


def test_a_descriptor_without_its_range_keeps_the_text():
    descriptor = parameter_descriptor(_spec('inverse_rho'), ranged=False)
    assert not descriptor.floating_point_range and descriptor.additional_constraints == '[1e-12, 1e+15]'


def test_a_value_just_past_a_bound_is_shown_with_the_digits_that_put_it_outside():
    with pytest.raises(ConfigError, match=r'^r: 1.0000001 is outside the allowed range \[-1, 1\] m or rad$'):
        _spec('reference').check(1.0000001, 'r')
    with pytest.raises(ConfigError, match=r'^r: 2 is outside the allowed range \[-1, 1\] m or rad$'):
        _spec('reference').check(2.0, 'r')
