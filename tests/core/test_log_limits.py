"""RateLimitedLog: a burst per key, then a bounded rate, and the count of what was held back."""

from wam_cell_description.log_limits import RateLimitedLog


def test_a_flood_logs_a_burst_then_the_rate_and_counts_the_rest():
    now = [0.0]
    lines: list[str] = []
    limited = RateLimitedLog(burst=3, rate=2.0, clock=lambda: now[0])
    # A thousand rejections in one second on the left arm: the burst, then two a second (one by 0.5 s).
    for i in range(1000):
        now[0] = i / 1000.0
        (line := limited('left', f'left: rejected {i}')) is None or lines.append(line)
    assert lines[:3] == ['left: rejected 0', 'left: rejected 1', 'left: rejected 2']
    assert len(lines) == 3 + 1
    assert lines[3].endswith('more like it not logged)')
    held = int(lines[3].split('(')[1].split()[0])
    assert lines[3].startswith(f'left: rejected {3 + held}')
    # Another key has a bucket of its own; a quiet spell refills the first.
    assert limited('right', 'right: rejected') == 'right: rejected'
    now[0] = 10.0
    again = limited('left', 'left: again')
    assert again.startswith('left: again (') and again.endswith('more like it not logged)')
    assert limited('left', 'left: and again') == 'left: and again'


def test_normal_use_is_never_limited():
    now = [0.0]
    lines: list[str] = []
    limited = RateLimitedLog(clock=lambda: now[0])  # the defaults: a burst of 20, then 5 lines a second
    for i in range(100):  # a command every 0.3 s: each one logged as it is
        now[0] = 0.3 * i
        lines.append(limited('left', f'tracking {i}'))
    assert lines == [f'tracking {i}' for i in range(100)]
