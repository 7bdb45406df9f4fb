"""SoFi: the acoustic link's receiver throughput as a multiple of real time at 250 kHz (float and
fixed-point modes) and the transmitter's, and the swimming model's real-time factor, on one
core, in one run.

Run: ``python benchmarks/bench_fish.py``. The thesis' microcontroller processed a 125-sample
buffer in 120 us: 4.2x real time. Targets: receiver at least 50x on one core; the MuJoCo
swimming model (straight swimming at thrust 3, 1.15 Hz) at least 20x.
"""

from __future__ import annotations

import time

from fabkit.control.fish.channel import Channel, ChannelParams
from fabkit.control.fish.commands import Command, encode_word
from fabkit.control.fish.modem_rx import SAMPLE_RATE_HZ, decode_signal
from fabkit.control.fish.modem_tx import transmit

SECONDS = 20
THESIS_REALTIME = (125 / 250e3) / 120e-6  # a 0.5 ms buffer in 0.12 ms: 4.2x
TARGET = 50.0
SWIM_SECONDS = 20.0
SWIM_TARGET = 20.0


def main() -> None:
    words = [
        encode_word(
            Command(thrust=i % 4, frequency=1 + i % 3, pitch=i % 7 - 3, yaw=(2 * i) % 7 - 3)
        )
        for i in range(SECONDS)
    ]
    start = time.perf_counter()
    tx = transmit(words, SAMPLE_RATE_HZ)
    t_tx = time.perf_counter() - start
    rx_in = Channel(
        ChannelParams(preset="pool", distance_m=10.0, motor_on=True, seed=1), SAMPLE_RATE_HZ
    ).process(tx)
    duration = len(rx_in) / SAMPLE_RATE_HZ
    print(f"signal: {len(words)} words, {duration:.0f} s at {SAMPLE_RATE_HZ / 1e3:.0f} kHz")
    print(f"{'stage':<36}{'x real time':>12}{'thesis':>9}{'target':>9}{'ratio':>8}")
    print(f"{'transmitter':<36}{duration / t_tx:>12.0f}{'-':>9}{'-':>9}{'-':>8}")
    for fixed in (False, True):
        start = time.perf_counter()
        result = decode_signal(rx_in, SAMPLE_RATE_HZ, fixed_point=fixed)
        rt = duration / (time.perf_counter() - start)
        ok = sum(1 for w in result.words if w.status in ("ok", "corrected"))
        label = f"receiver ({'fixed point' if fixed else 'float'}, {ok}/{len(words)} words)"
        print(f"{label:<36}{rt:>12.0f}{THESIS_REALTIME:>9.1f}{TARGET:>9.0f}{rt / TARGET:>8.2f}")
    swim_realtime()


def swim_realtime() -> None:
    """Real-time factor of the swimming model (model built outside the timing)."""
    from fabkit.control.fish.model import build_model
    from fabkit.control.fish.swim import Command, swim

    fm = build_model()
    trace = swim(Command(3, "medium"), SWIM_SECONDS, fish_model=fm)
    rt = SWIM_SECONDS / trace.wall_time_s
    label = f"swimming model ({SWIM_SECONDS:.0f} s, {trace.speed_m_s():.3f} m/s)"
    print(f"{label:<36}{rt:>12.0f}{'-':>9}{SWIM_TARGET:>9.0f}{rt / SWIM_TARGET:>8.2f}")


if __name__ == "__main__":
    main()
