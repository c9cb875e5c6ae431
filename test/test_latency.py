"""nodes/latency.py: what the nodes report as the latency of the other side's messages."""
from ul_inverse.loop.latency import LatencyStats, MessageLatency


def test_one_way_latency_is_handling_wall_time_minus_the_source_stamp():
    lat = MessageLatency()
    sent = 1_700_000_000_000_000_000
    for i in range(100):
        info = {'source_timestamp': sent + i * 5_000_000,
                'received_timestamp': sent + i * 5_000_000 + 20_000_000}
        ms = lat.add_info(info, now_wall_ns=sent + i * 5_000_000 + 21_000_000 + i * 10_000)
        assert abs(ms - (21.0 + i * 0.01)) < 1e-9
    s = lat.summary('control')
    assert s['control_latency_n'] == 100
    assert abs(s['control_latency_ms_mean'] - (21.0 + 0.495)) < 1e-9
    assert s['control_latency_ms_max'] == 21.99 and s['control_latency_ms_last'] == 21.99
    assert abs(s['control_latency_ms_p50'] - 21.495) < 1e-9
    assert abs(s['control_transport_ms_mean'] - 20.0) < 1e-9


def test_no_stamps_no_figure():
    lat = MessageLatency()
    assert lat.add_info(None) is None and lat.add_info({'source_timestamp': 0}) is None
    assert lat.summary('plan') == {'plan_latency_n': 0}


def test_the_percentiles_are_over_the_recent_window():
    st = LatencyStats(window=10)
    for ms in [1000.0] * 5 + [1.0] * 10:
        st.add_ms(ms)
    s = st.summary('x')
    assert s['x_n'] == 15 and s['x_ms_max'] == 1.0 and s['x_ms_p95'] == 1.0
