"""End-to-end simulation of the acoustic command link (thesis 4.9, Appendix A.3.2).

``simulate_link`` sends words through :class:`~fabkit.control.fish.channel.Channel` into the
streaming :class:`~fabkit.control.fish.modem_rx.Receiver`, one 1-s word slot at a time, and
scores the result: word error rate (a word counts as received when a valid word decoded in its
slot carries the sent command), undetected errors, and bit error rate over slot-aligned bits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fabkit.control.fish.channel import Channel, ChannelParams
from fabkit.control.fish.commands import decode_word
from fabkit.control.fish.modem_rx import SAMPLE_RATE_HZ, Receiver, ReceiverResult
from fabkit.control.fish.modem_tx import (
    BIT_PERIOD_S,
    WORD_PERIOD_S,
    transmit,
    transmit_bits,
    word_bits,
)
from fabkit.errors import ValidationError

__all__ = ["LinkResult", "RangePoint", "bit_range_test", "random_words", "simulate_link"]

MATCH_WINDOW_S = 0.5 * BIT_PERIOD_S  # a detected bit belongs to the nearest slot within 25 ms
DETECTION_DELAY_S = 0.005  # the Goertzel peak sits at most a pulse length after the slot start


@dataclass(frozen=True)
class LinkResult:
    """Scores of one simulated run (counts and rates; see the module docstring)."""

    channel: ChannelParams
    fixed_point: bool
    words_sent: int
    words_correct: int
    words_corrected: int
    words_detected: int
    words_undetected_errors: int
    words_rejected_timing: int
    bits_sent: int
    bit_errors: int
    word_error_rate: float
    bit_error_rate: float
    gains: tuple[tuple[float, int], ...]
    #: bit slots in which no bit was received at all; ``bit_errors`` counts them as wrong (so
    #: the rate can pass the 0.5 of random bits when whole words are missed)
    bits_missed: int = 0

    def to_dict(self) -> dict[str, object]:
        return {
            "preset": self.channel.preset,
            "distance_m": self.channel.distance_m,
            "motor_on": self.channel.motor_on,
            "snr_db": self.channel.snr_db,
            "doppler_m_s": self.channel.doppler_m_s,
            "seed": self.channel.seed,
            "fixed_point": self.fixed_point,
            "words_sent": self.words_sent,
            "words_correct": self.words_correct,
            "words_corrected": self.words_corrected,
            "words_detected": self.words_detected,
            "words_undetected_errors": self.words_undetected_errors,
            "words_rejected_timing": self.words_rejected_timing,
            "bits_sent": self.bits_sent,
            "bit_errors": self.bit_errors,
            "bits_missed": self.bits_missed,
            "word_error_rate": self.word_error_rate,
            "bit_error_rate": self.bit_error_rate,
            "gains": [{"t": t, "gain": g} for t, g in self.gains],
        }


def random_words(count: int, rng: np.random.Generator) -> list[int]:
    """``count`` random valid command words (reserved field codes excluded)."""
    from fabkit.control.fish.commands import Command, encode_word

    return [
        encode_word(
            Command(
                thrust=int(rng.integers(4)),
                frequency=int(rng.integers(4)),
                pitch=int(rng.integers(-3, 4)),
                yaw=int(rng.integers(-3, 4)),
                video=bool(rng.integers(2)),
            )
        )
        for _ in range(count)
    ]


def received_bits(slot_times_s: np.ndarray, events, delay_s: float) -> np.ndarray:
    """The bit received in each sent slot (``slot_times_s``, ascending), ``-1`` where none
    was: each decoded bit goes to the slot nearest its time less ``delay_s`` when within
    :data:`MATCH_WINDOW_S` of it, the first one to arrive when several do."""
    slots = np.asarray(slot_times_s, float)
    got = np.full(slots.size, -1)
    if not events or slots.size == 0:
        return got
    t = np.array([ev.t for ev in events], float) - delay_s
    bit = np.array([ev.bit for ev in events])
    last = slots.size - 1
    right = np.clip(np.searchsorted(slots, t), 0, last)
    left = np.maximum(right - 1, 0)
    k = np.where(np.abs(slots[left] - t) <= np.abs(slots[right] - t), left, right)
    near = np.abs(slots[k] - t) <= MATCH_WINDOW_S
    order = np.argsort(t[near], kind="stable")
    first_slots, first = np.unique(k[near][order], return_index=True)
    got[first_slots] = bit[near][order][first]
    return got


def _bit_errors(words: Sequence[int], result: ReceiverResult, delay_s: float) -> tuple[int, int]:
    """``(errors, missed)`` over every bit slot sent: a slot with no bit received is an
    error, and is also counted as missed."""
    sent_t = np.array(
        [i * WORD_PERIOD_S + j * BIT_PERIOD_S for i in range(len(words)) for j in range(16)]
    )
    sent_b = np.array([b for w in words for b in word_bits(w)])
    got = received_bits(sent_t, result.bits, delay_s)
    return int(np.count_nonzero(got != sent_b)), int(np.count_nonzero(got < 0))


def simulate_link(
    words: Sequence[int],
    channel: ChannelParams,
    *,
    fixed_point: bool = False,
    agc: bool = True,
    initial_gain: int = 1,
) -> LinkResult:
    """Send ``words`` (one per second) through ``channel`` into the receiver and score them."""
    if len(words) == 0:
        raise ValidationError("words: send at least one word", parameter="words", value=0)
    ch = Channel(channel, SAMPLE_RATE_HZ)
    rx = Receiver(fixed_point=fixed_point, agc=agc, initial_gain=initial_gain)
    for w in words:
        rx.process(ch.process(transmit([int(w)], SAMPLE_RATE_HZ)))
    result = rx.finish()
    correct = corrected = detected = undetected = 0
    seen: set[int] = set()
    for ev in result.words:
        slot = int(np.floor(ev.t / WORD_PERIOD_S + 0.1))
        if ev.command is None:
            detected += 1
            continue
        if not 0 <= slot < len(words) or slot in seen:
            undetected += 1
            continue
        sent_cmd, _ = decode_word(int(words[slot]))
        if ev.command == sent_cmd:
            seen.add(slot)
            correct += 1
            corrected += ev.status == "corrected"
        else:
            undetected += 1
    bits_sent = 16 * len(words)
    bit_errors, bits_missed = _bit_errors(words, result, DETECTION_DELAY_S)
    return LinkResult(
        channel=channel,
        fixed_point=fixed_point,
        words_sent=len(words),
        words_correct=correct,
        words_corrected=corrected,
        words_detected=detected,
        words_undetected_errors=undetected,
        words_rejected_timing=len(result.rejected),
        bits_sent=bits_sent,
        bit_errors=bit_errors,
        word_error_rate=1.0 - correct / len(words),
        bit_error_rate=bit_errors / bits_sent,
        gains=result.gains,
        bits_missed=bits_missed,
    )


@dataclass(frozen=True)
class RangePoint:
    """One distance of the Fig. A-3 range test."""

    distance_m: float
    bits_sent: int
    bits_correct: int
    longest_error_free: int
    #: bit slots in which no bit was received (not correct either: below the 50 % of a coin)
    bits_missed: int = 0

    @property
    def percent_correct(self) -> float:
        return 100.0 * self.bits_correct / self.bits_sent

    @property
    def percent_missed(self) -> float:
        return 100.0 * self.bits_missed / self.bits_sent


def bit_range_test(
    distances_m: Sequence[float],
    *,
    bits: int = 200,
    preset: str = "pool",
    motor_on: bool = False,
    fixed_point: bool = False,
    seed: int = 0,
) -> list[RangePoint]:
    """Appendix A.3.2 / Fig. A-3: ``bits`` alternating bits at 20 bit/s sent at each distance;
    the share of bit slots decoded correctly and the longest error-free run of slots."""
    if bits < 1:
        raise ValidationError(f"bits = {bits}: send at least one", parameter="bits", value=bits)
    sent = np.arange(bits) % 2
    tx = transmit_bits(sent, SAMPLE_RATE_HZ)
    out = []
    for k, distance in enumerate(distances_m):
        channel = Channel(
            ChannelParams(
                preset=preset, distance_m=float(distance), motor_on=motor_on, seed=seed + k
            ),
            SAMPLE_RATE_HZ,
        )
        rx = Receiver(fixed_point=fixed_point)
        rx.process(channel.process(tx))
        result = rx.finish()
        got = received_bits(np.arange(bits) * BIT_PERIOD_S, result.bits, DETECTION_DELAY_S)
        correct = got == sent
        longest = run = 0
        for ok in correct:
            run = run + 1 if ok else 0
            longest = max(longest, run)
        missed = int(np.count_nonzero(got < 0))
        out.append(RangePoint(float(distance), bits, int(correct.sum()), longest, missed))
    return out
