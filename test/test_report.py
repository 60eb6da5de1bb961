"""Report helpers that need no ROS graph."""

from maglev_bringup.analysis.report import metrics_match


def test_metrics_comparison_treats_unsettled_as_null_and_checks_every_value():
    recomputed = {'heave': {'final': 0.005, 'disturbance': {'settling_time_s': float('nan')}}}
    saved = {'heave': {'final': 0.005, 'disturbance': {'settling_time_s': None}}}
    assert metrics_match(recomputed, saved, 1e-9)
    saved['heave']['final'] = 0.0050001
    assert not metrics_match(recomputed, saved, 1e-9)
    assert not metrics_match(recomputed, {'heave': {'final': 0.005}}, 1e-9)   # a metric missing
