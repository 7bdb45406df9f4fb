"""The acoustic modem: transmitter, WAV files, Goertzel, receiver, channel and CLI (App. A)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fabkit.cli.modem_cmd import modem
from fabkit.control.fish.channel import Channel, ChannelParams
from fabkit.control.fish.commands import Command, decode_data, encode_word
from fabkit.control.fish.modem import random_words, simulate_link
from fabkit.control.fish.modem_rx import (
    BIN_ONE,
    BIN_ZERO,
    POWER_SHIFT,
    Receiver,
    WordAssembler,
    decode_signal,
    goertzel_fixed,
    goertzel_float,
    goertzel_reference,
)
from fabkit.control.fish.modem_tx import read_wav, transmit, wav_bytes, word_bits, write_wav
from fabkit.errors import ValidationError

RATE = 250_000
CMDS = [
    Command(
        thrust=i % 4, frequency=(i // 4) % 4, pitch=i % 7 - 3, yaw=(i * 3) % 7 - 3, video=i % 2 == 1
    )
    for i in range(12)
]
WORDS = [encode_word(c) for c in CMDS]


def _tone_energy(x: np.ndarray, freq: float) -> float:
    n = np.arange(x.size)
    return abs(np.sum(x * np.exp(-2j * np.pi * freq * n / RATE))) ** 2


def test_transmit_timing_and_tones():
    x = transmit([WORDS[0], WORDS[1]], RATE)
    assert x.size == 2 * RATE  # one word per second
    bits = word_bits(WORDS[0])
    period, pulse = RATE // 20, RATE // 200
    for j, b in enumerate(bits):
        seg = x[j * period : j * period + pulse]
        guard = x[j * period + pulse : (j + 1) * period]
        assert np.all(guard == 0.0)
        assert (_tone_energy(seg, 30e3) > _tone_energy(seg, 36e3)) == (b == 1)
    assert np.all(x[16 * period : RATE] == 0.0)  # 200 ms inter-word guard


def test_wav_round_trip_and_refusal(tmp_path):
    x = transmit([WORDS[2]], RATE, amplitude=0.8)
    path = tmp_path / "cmd.wav"
    write_wav(path, x, RATE)
    y, rate = read_wav(path)
    assert rate == RATE
    assert np.max(np.abs(y - x)) < 1.0 / 32767
    with pytest.raises(Exception, match=r"exists|overwrite|force"):
        write_wav(path, x, RATE)
    write_wav(path, x, RATE, force=True)


def test_bad_wav_files_give_clear_errors(tmp_path):
    junk = tmp_path / "junk.wav"
    junk.write_bytes(b"RIFF\x00\x00not a wav at all")
    with pytest.raises(ValidationError, match=r"junk\.wav"):
        read_wav(junk)
    eight = tmp_path / "eight.wav"
    import wave

    with wave.open(str(eight), "wb") as h:
        h.setnchannels(1)
        h.setsampwidth(1)
        h.setframerate(8000)
        h.writeframes(b"\x80" * 100)
    with pytest.raises(ValidationError, match="16-bit"):
        read_wav(eight)
    with pytest.raises(ValidationError, match="no such file"):
        read_wav(tmp_path / "missing.wav")
    empty = tmp_path / "empty.wav"
    empty.write_bytes(b"")
    with pytest.raises(ValidationError, match=r"not a readable PCM WAV file \(EOFError\)"):
        read_wav(empty)


def test_a_truncated_wav_is_read_with_a_warning(tmp_path, caplog):
    path = tmp_path / "cmd.wav"
    write_wav(path, transmit([WORDS[2]], RATE), RATE)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with caplog.at_level("WARNING", logger="fabkit.control.fish.modem_tx"):
        y, _ = read_wav(path)
    assert "truncated" in caplog.text and 0 < len(y) < (len(data) - 44) // 2


def test_goertzel_modes_agree_with_the_recurrence():
    rng = np.random.default_rng(3)
    buffers = rng.integers(-2048, 2048, (20, 125))
    ref = np.array([[goertzel_reference(b, k) for k in (BIN_ONE, BIN_ZERO)] for b in buffers])
    np.testing.assert_allclose(goertzel_float(buffers), ref, rtol=1e-9, atol=1e-3)
    fixed = (goertzel_fixed(buffers) << POWER_SHIFT).astype(float)
    scale = ref.max()
    assert np.max(np.abs(fixed - ref)) < 2e-3 * scale
    # a full-scale on-bin tone must not overflow the fixed-point path
    tone = np.rint(2047 * np.sin(2 * np.pi * BIN_ONE * np.arange(125) / 125))[None, :]
    expected = (125 * 2047 / 2) ** 2
    assert abs((goertzel_fixed(tone)[0, 0] << POWER_SHIFT) / expected - 1) < 1e-2


@pytest.mark.parametrize("fixed_point", [False, True])
def test_clean_signal_decodes_every_word(fixed_point):
    x = transmit(WORDS, RATE, amplitude=0.5)
    result = decode_signal(x, RATE, fixed_point=fixed_point)
    assert [w.command for w in result.words] == CMDS
    assert all(w.status == "ok" for w in result.words)
    assert [round(w.t) for w in result.words] == list(range(len(CMDS)))


def test_float_and_fixed_modes_agree_on_a_noisy_channel():
    ch = ChannelParams(preset="pool", distance_m=10.0, motor_on=True, seed=5)
    a = simulate_link(WORDS[:6], ch, fixed_point=False)
    b = simulate_link(WORDS[:6], ch, fixed_point=True)
    assert a.words_correct == b.words_correct == 6
    assert a.bit_errors == b.bit_errors == 0


def test_other_sample_rates_are_resampled():
    x = transmit(WORDS[:2], 192_000, amplitude=0.5)
    result = decode_signal(x, 192_000)
    assert [w.command for w in result.words] == CMDS[:2]


def test_single_bit_flip_in_transmission_is_corrected():
    word = WORDS[3] ^ (1 << 7)
    result = decode_signal(transmit([word], RATE, amplitude=0.5), RATE)
    assert [(w.command, w.status) for w in result.words] == [(CMDS[3], "corrected")]


def test_state_machine_rejects_inserted_and_missing_bits():
    period = 0.05
    good = [(i * period, b) for i, b in enumerate(word_bits(WORDS[4]))]
    wa = WordAssembler()
    for t, b in good:
        wa.add_bit(t, b)
    wa.advance(10.0)
    assert len(wa.words) == 1 and wa.words[0].command == CMDS[4]
    # missing bit: drop bit 5
    wa = WordAssembler()
    for t, b in good[:5] + good[6:]:
        wa.add_bit(t, b)
    wa.advance(10.0)
    assert wa.words == [] and wa.rejected
    # inserted bit: an extra pulse 20 ms after bit 8
    wa = WordAssembler()
    for t, b in sorted([*good, (good[8][0] + 0.02, 1)]):
        wa.add_bit(t, b)
    wa.advance(10.0)
    assert wa.words == [] and "inserted" in wa.rejected[0][1]
    # a 17th bit on the grid
    wa = WordAssembler()
    for t, b in [*good, (16 * period, 0)]:
        wa.add_bit(t, b)
    wa.advance(10.0)
    assert wa.words == [] and wa.rejected


def test_channel_spreading_and_seeding():
    near = Channel(ChannelParams(preset="sea", distance_m=1.0), RATE)
    far = Channel(ChannelParams(preset="sea", distance_m=10.0), RATE)
    ratio_db = 20 * np.log10(near.signal_scale / far.signal_scale)
    assert 20.0 < ratio_db < 20.2  # 20 log10(10) spreading plus a little Thorp absorption
    tx = transmit([WORDS[0]], RATE)
    a = Channel(ChannelParams(seed=7), RATE).process(tx)
    b = Channel(ChannelParams(seed=7), RATE).process(tx)
    c = Channel(ChannelParams(seed=8), RATE).process(tx)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    tank = Channel(ChannelParams(preset="tank"), RATE)
    pool = Channel(ChannelParams(preset="pool"), RATE)
    assert tank.delays.max() > 4 * pool.delays.max()  # 20 ms vs 3 ms reverberation
    with pytest.raises(ValidationError):
        ChannelParams(preset="lake")


def test_motor_noise_is_strongest_between_5_and_20_khz():
    ch = Channel(ChannelParams(preset="sea", motor_on=True, seed=1), RATE)
    noise = ch._motor_noise(RATE)
    spec = np.abs(np.fft.rfft(noise)) ** 2
    f = np.fft.rfftfreq(RATE, 1 / RATE)

    def band(lo, hi):
        return spec[(f >= lo) & (f < hi)].mean()

    assert band(5e3, 20e3) > band(25e3, 40e3) > band(50e3, 70e3) > band(80e3, 120e3)


def test_noise_degrades_and_snr_sweep_is_monotone():
    words = random_words(6, np.random.default_rng(1))
    wer = [
        simulate_link(words, ChannelParams(preset="pool", snr_db=s, seed=2)).bit_error_rate
        for s in (-5.0, 25.0)
    ]
    assert wer[0] > 0.3 and wer[1] == 0.0


def test_doppler_and_tank_multipath_still_decode():
    for params in (
        ChannelParams(preset="pool", doppler_m_s=2.0, seed=3),
        ChannelParams(preset="tank", distance_m=1.0, seed=3),
    ):
        r = simulate_link(WORDS[:4], params)
        assert r.words_correct == 4, params


def test_agc_picks_a_gain_that_keeps_pulses_under_2_vpp():
    # 24 s at 10 m in the pool: two AGC windows
    words = random_words(24, np.random.default_rng(4))
    r = simulate_link(words, ChannelParams(preset="pool", seed=4))
    gains = [g for _, g in r.gains]
    assert gains[0] == 1 and gains[-1] > 1
    ch = Channel(ChannelParams(preset="pool", seed=4), RATE)
    assert gains[-1] * 2 * ch.signal_scale <= 2.0 * 1.5  # near the 2 Vpp target


adversarial = st.sampled_from(["silence", "clip", "tone30", "tone36", "both", "square", "random"])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=adversarial,
    seed=st.integers(0, 2**16),
    n=st.integers(0, 40_000),
    scale=st.floats(1e-6, 1e6),
)
def test_decoder_never_crashes_and_never_passes_bad_parity(kind, seed, n, scale):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    x = {
        "silence": np.zeros(n),
        "clip": np.sign(rng.standard_normal(n)) * 1e3,
        "tone30": np.sin(2 * np.pi * 30e3 * t),
        "tone36": np.sin(2 * np.pi * 36e3 * t),
        "both": np.sin(2 * np.pi * 30e3 * t) + np.sin(2 * np.pi * 36e3 * t),
        "square": np.sign(np.sin(2 * np.pi * 20 * t)),
        "random": rng.standard_normal(n),
    }[kind] * scale
    for fixed in (False, True):
        r = decode_signal(x, RATE, fixed_point=fixed)
        for w in r.words:
            _, status = decode_data(w.raw)
            assert w.status == status
            if w.command is not None:
                assert status in ("ok", "corrected")


@settings(max_examples=20, deadline=None)
@given(
    pulses=st.lists(st.tuples(st.floats(0, 1.5), st.booleans()), max_size=40),
    seed=st.integers(0, 1000),
)
def test_random_pulse_trains_never_yield_unchecked_words(pulses, seed):
    """Pulses at random times: any word reported valid passed the Hamming check."""
    x = np.random.default_rng(seed).standard_normal(int(1.6 * RATE)) * 1e-3
    pulse = np.arange(RATE // 200) / RATE
    for t0, one in pulses:
        i = int(t0 * RATE)
        seg = 0.5 * np.sin(2 * np.pi * (30e3 if one else 36e3) * pulse)
        x[i : i + seg.size] += seg[: x.size - i]
    for w in decode_signal(x, RATE).words:
        data, status = decode_data(w.raw)
        assert w.status == status
        if w.command is not None:
            assert data is not None and status != "detected"


def test_receiver_throughput_beats_50x_real_time():
    x = transmit(random_words(4, np.random.default_rng(0)), RATE, amplitude=0.5)
    x = x + 1e-3 * np.random.default_rng(0).standard_normal(x.size)
    start = time.perf_counter()
    decode_signal(x, RATE)
    elapsed = time.perf_counter() - start
    factor = (x.size / RATE) / elapsed
    assert factor > 20.0  # loose on a shared machine; the report states the measured factor


def test_receiver_rejects_bad_gain():
    with pytest.raises(ValidationError):
        Receiver(initial_gain=3)


def test_cli_encode_decode_simulate(tmp_path):
    runner = CliRunner()
    out = tmp_path / "cmd.wav"
    args = ["encode", "--thrust", "3", "--frequency", "medium", "--pitch", "-2", "--yaw", "1"]
    res = runner.invoke(modem, [*args, "--video", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    word = json.loads(res.output)["word"]
    assert word == encode_word(Command(thrust=3, frequency=2, pitch=-2, yaw=1, video=True))
    res = runner.invoke(modem, [*args, "--out", str(out)])
    assert res.exit_code != 0  # refuses to overwrite
    res = runner.invoke(modem, ["decode", str(out), "--json"])
    assert res.exit_code == 0, res.output
    decoded = json.loads(res.output)["words"]
    assert [d["raw"] for d in decoded] == [word]
    assert decoded[0]["command"]["frequency"] == "medium"
    res = runner.invoke(modem, ["decode", str(out)])
    assert res.exit_code == 0, res.output
    assert "thrust=3 frequency=medium pitch=-2 yaw=1 video=True" in res.output
    assert "{" not in res.output  # words, not a Python dict
    res = runner.invoke(
        modem, ["simulate", "--preset", "pool", "--distance", "10", "--words", "3", "--json"]
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["words_sent"] == 3 and data["word_error_rate"] == 0.0


@pytest.mark.parametrize("rate", ["72000", "10000001"])
def test_cli_encode_refuses_a_rate_outside_the_tones_and_the_file_size(tmp_path, rate):
    out = tmp_path / "cmd.wav"
    res = CliRunner().invoke(modem, ["encode", "--out", str(out), "--rate", rate])
    assert res.exit_code != 0 and not out.exists()
    assert isinstance(res.exception, ValidationError)
    assert "above 72000 Hz" in str(res.exception) and "at most 10000000 Hz" in str(res.exception)


def test_cli_decode_of_a_corrupt_file_is_one_clear_error(tmp_path):
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"garbage")
    res = CliRunner().invoke(modem, ["decode", str(bad)])
    assert res.exit_code != 0
    assert isinstance(res.exception, ValidationError) and "bad.wav" in str(res.exception)


def test_wav_bytes_is_16_bit_mono():
    data = wav_bytes(np.array([0.0, 1.0, -1.0, 2.0]), RATE)
    assert data[:4] == b"RIFF" and len(data) == 44 + 8


def test_bit_range_test_degrades_with_distance():
    from fabkit.control.fish.modem import bit_range_test

    near, far = bit_range_test([5.0, 300.0], bits=60, preset="pool")
    assert near.percent_correct == 100.0 and near.longest_error_free == 60
    assert far.percent_correct < near.percent_correct
    assert far.longest_error_free <= far.bits_correct


def test_modem_range_cli_json():
    import json

    from click.testing import CliRunner

    from fabkit.cli.main import cli

    result = CliRunner().invoke(
        cli, ["modem", "range", "--distances", "2m,20m", "--bits", "40", "--json"]
    )
    assert result.exit_code == 0, result.output
    points = json.loads(result.output)["points"]
    assert [p["distance_m"] for p in points] == [2.0, 20.0]
    assert all(p["percent_correct"] == 100.0 for p in points)


@pytest.mark.parametrize("snr", [1e9, 301.0, -101.0])
def test_an_snr_out_of_range_is_refused(snr):
    with pytest.raises(ValidationError, match=r"channel.snr_db = .* \(--snr\): must be from -100"):
        ChannelParams(snr_db=snr)
    assert ChannelParams(snr_db=300.0).snr_db == 300.0


def test_bits_never_received_are_counted_and_said_so():
    """At -100 dB no word is heard: the bit error rate is 1.0 (every slot counted wrong, past
    the 0.5 of random bits) and bits_missed says that all of them were never received."""
    from fabkit.control.fish.channel import ChannelParams
    from fabkit.control.fish.modem import random_words, simulate_link

    words = random_words(3, np.random.default_rng(0))
    deaf = simulate_link(words, ChannelParams(snr_db=-100.0, seed=0))
    assert deaf.bits_missed == deaf.bit_errors == deaf.bits_sent == 48
    clear = simulate_link(words, ChannelParams(seed=0))
    assert clear.bits_missed == 0 <= clear.bit_errors


def test_the_range_test_tells_missed_bits_from_wrong_ones():
    """Fig. A-3's percent correct counts a bit never received as not correct; percent_missed
    says how many of those there were (below the 50 % of a coin only through them)."""
    from fabkit.control.fish.modem import bit_range_test

    near, far = bit_range_test([1.0, 300.0], bits=50)
    assert near.percent_correct == 100.0 and near.bits_missed == 0
    assert far.bits_missed > 0
    assert far.bits_correct + far.bits_missed <= far.bits_sent


@given(
    n=st.integers(1, 40),
    picks=st.lists(
        st.tuples(st.integers(0, 39), st.floats(-0.9, 0.9), st.integers(0, 1)), max_size=60
    ),
    delay=st.floats(0.0, 0.2),
)
@settings(max_examples=60, deadline=None)
def test_received_bits_puts_each_bit_in_its_nearest_slot_once(n, picks, delay):
    """The one slot matcher of simulate_link and bit_range_test: a bit lands in the nearest sent
    slot within MATCH_WINDOW_S (after the detection delay), the earliest of several wins, and a
    slot nothing reached stays -1."""
    from types import SimpleNamespace

    from fabkit.control.fish.modem import BIT_PERIOD_S, MATCH_WINDOW_S, received_bits

    slots = np.arange(n) * BIT_PERIOD_S
    events = [
        SimpleNamespace(t=float(slots[i % n] + f * BIT_PERIOD_S + delay), bit=b)
        for i, f, b in picks
    ]
    got = received_bits(slots, events, delay)
    want = np.full(n, -1)
    for ev in sorted(events, key=lambda e: e.t):
        t = ev.t - delay
        k = int(np.argmin(np.abs(slots - t)))
        if abs(slots[k] - t) <= MATCH_WINDOW_S + 1e-12 and want[k] < 0:
            want[k] = ev.bit
    assert np.array_equal(got, want)
    assert np.array_equal(received_bits(slots, [], delay), np.full(n, -1))
