"""The acoustic modem's transmitter: pulse-based binary FSK and WAV files (Appendix A.2.5).

Each bit is a 5 ms tone pulse (30 kHz for 1, 36 kHz for 0) followed by a 45 ms guard interval
that lets multipath reflections decay; a 16-bit word (most significant bit first) is followed
by a 200 ms inter-word guard, so one word takes 1.0 s (20 bit/s, one word per second).
"""

from __future__ import annotations

import io
import logging
import wave
from collections.abc import Iterable, Sequence
from os import PathLike

import numpy as np

from fabkit.errors import ValidationError

log = logging.getLogger(__name__)

__all__ = [
    "BIT_PERIOD_S",
    "FREQ_ONE_HZ",
    "FREQ_ZERO_HZ",
    "GUARD_S",
    "PULSE_S",
    "WORD_GAP_S",
    "WORD_PERIOD_S",
    "read_wav",
    "transmit",
    "transmit_bits",
    "wav_bytes",
    "word_bits",
    "write_wav",
]

FREQ_ONE_HZ = 30_000.0  # Appendix A.2.4: 30 kHz for a logical 1
FREQ_ZERO_HZ = 36_000.0  # Appendix A.2.4: 36 kHz for a logical 0
PULSE_S = 0.005  # Appendix A.2.5: 5 ms pulse
GUARD_S = 0.045  # Appendix A.2.5: 45 ms guard interval
BIT_PERIOD_S = PULSE_S + GUARD_S  # 50 ms: 20 bit/s
WORD_GAP_S = 0.200  # Appendix A.2.5: 200 ms between words
WORD_BITS = 16
WORD_PERIOD_S = WORD_BITS * BIT_PERIOD_S + WORD_GAP_S  # 1.0 s: one word per second
_MIN_RATE_HZ = 2.0 * FREQ_ZERO_HZ  # Nyquist for the higher tone
#: A one-second word at this rate is 20 MB of 16-bit samples; the receiver samples far slower
#: (Appendix A), so a higher rate is a typo, not a need.
_MAX_RATE_HZ = 10_000_000


def _check_rate(sample_rate: float) -> int:
    rate = int(sample_rate)
    if rate != sample_rate or not _MIN_RATE_HZ < rate <= _MAX_RATE_HZ:
        raise ValidationError(
            f"sample_rate = {sample_rate!r}: must be an integer above {_MIN_RATE_HZ:.0f} Hz "
            f"(twice the 36 kHz tone) and at most {_MAX_RATE_HZ:.0f} Hz",
            parameter="sample_rate",
            value=sample_rate,
        )
    return rate


def word_bits(word: int) -> list[int]:
    """The 16 bits of ``word`` in transmission order (bit 15 first)."""
    if isinstance(word, bool) or not isinstance(word, int | np.integer) or not 0 <= word < 65536:
        raise ValidationError(
            f"word = {word!r}: must be an integer in 0..65535", parameter="word", value=word
        )
    return [(int(word) >> (WORD_BITS - 1 - i)) & 1 for i in range(WORD_BITS)]


def _pulse(bit: int, rate: int, amplitude: float) -> np.ndarray:
    n = round(PULSE_S * rate)
    freq = FREQ_ONE_HZ if bit else FREQ_ZERO_HZ
    return amplitude * np.sin(2.0 * np.pi * freq * np.arange(n) / rate)


def transmit_bits(bits: Iterable[int], sample_rate: float, *, amplitude: float = 1.0) -> np.ndarray:
    """A raw bit stream at 20 bit/s (pulse + guard per bit), as in the range tests of A.3.2."""
    rate = _check_rate(sample_rate)
    period = round(BIT_PERIOD_S * rate)
    bit_list = [int(b) for b in bits]
    if any(b not in (0, 1) for b in bit_list):
        raise ValidationError("bits must be 0 or 1", parameter="bits")
    out = np.zeros(period * len(bit_list))
    pulses = {b: _pulse(b, rate, amplitude) for b in (0, 1)}
    for i, b in enumerate(bit_list):
        out[i * period : i * period + pulses[b].size] = pulses[b]
    return out


def transmit(words: Sequence[int], sample_rate: float, *, amplitude: float = 1.0) -> np.ndarray:
    """The FSK signal of ``words``: one word per 1.0 s slot, each slot starting with its first bit.

    Returns ``len(words) * 1.0 s`` of samples in [-amplitude, amplitude].
    """
    rate = _check_rate(sample_rate)
    slot = round(WORD_PERIOD_S * rate)
    out = np.zeros(slot * len(words))
    for i, word in enumerate(words):
        burst = transmit_bits(word_bits(word), rate, amplitude=amplitude)
        out[i * slot : i * slot + burst.size] = burst
    return out


def wav_bytes(signal: np.ndarray, sample_rate: float) -> bytes:
    """Mono 16-bit PCM WAV bytes; samples are clipped to [-1, 1] (1.0 = full scale)."""
    rate = int(sample_rate)
    pcm = np.round(np.clip(np.asarray(signal, dtype=float), -1.0, 1.0) * 32767.0).astype("<i2")
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as handle:
        handle.setnchannels(1)
        handle.setsampwidth(2)
        handle.setframerate(rate)
        handle.writeframes(pcm.tobytes())
    return buffer.getvalue()


def write_wav(
    path: str | PathLike[str], signal: np.ndarray, sample_rate: float, *, force: bool = False
) -> None:
    """Write ``signal`` as a 16-bit PCM WAV file atomically (refuses to overwrite unless force)."""
    from fabkit.meshio import write_atomic

    write_atomic(path, wav_bytes(signal, sample_rate), force=force)


def read_wav(path: str | PathLike[str]) -> tuple[np.ndarray, int]:
    """``(samples in [-1, 1], sample_rate)`` of a 16-bit PCM WAV file (first channel if several).

    Raises ValidationError naming the file when it is missing, corrupt or another format.
    """
    try:
        with wave.open(str(path), "rb") as handle:
            width = handle.getsampwidth()
            channels = handle.getnchannels()
            rate = handle.getframerate()
            declared = handle.getnframes()
            frames = handle.readframes(declared)
    except FileNotFoundError as exc:
        raise ValidationError(f"{path}: no such file", parameter="FILE", value=str(path)) from exc
    except (wave.Error, EOFError, OSError) as exc:
        raise ValidationError(
            f"{path}: not a readable PCM WAV file ({str(exc) or type(exc).__name__})",
            parameter="FILE",
            value=str(path),
            hint="expected a mono 16-bit PCM WAV such as 'fabkit modem encode' writes",
        ) from exc
    if width != 2:
        raise ValidationError(
            f"{path}: {8 * width}-bit samples; only 16-bit PCM is supported",
            parameter="FILE",
            value=str(path),
        )
    if len(frames) < declared * width * channels:
        log.warning(
            "%s is truncated: its header declares %d frames, it holds %d",
            path,
            declared,
            len(frames) // (width * channels),
        )
    usable = len(frames) // (2 * channels) * (2 * channels)
    pcm = np.frombuffer(frames[:usable], dtype="<i2").reshape(-1, channels)[:, 0]
    return pcm.astype(float) / 32767.0, int(rate)
