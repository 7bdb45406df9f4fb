"""An underwater acoustic channel and the receiver's analog front end (Appendix A.2.2, A.3.1).

Signal chain, transmitter drive (unit amplitude = the 137.3 dB re 1 uPa source level of A.2.1)
to the voltage at the receiver's variable-gain amplifier input:

1. optional Doppler (time scaling by ``1 + v / c``);
2. multipath: the direct path plus sparse reflections with random delays and signs whose
   envelope decays exponentially, ``decay_s`` being the time at which reflections have fallen
   by 20 dB (Fig. A-1: about 20 ms in the fish tank, 3 ms in the pool);
3. spherical spreading ``20 log10(r)`` and Thorp absorption at the band centre;
4. ambient noise (white, spectral level per preset) and, with the motor on, the motor's
   broadband noise, strongest 5-20 kHz and falling slowly towards 70 kHz (Fig. A-2);
5. hydrophone (-207 dB re 1 V/uPa), JFET preamplifier (17 dB) and the 20-40 kHz Bessel
   band-pass with 40 dB gain (A.2.2, A.2.3).

Streaming: :meth:`Channel.process` takes consecutive blocks and carries the reflection tail
and filter state between them; all randomness comes from one seeded ``numpy.random.Generator``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

from fabkit.errors import ValidationError

__all__ = ["PRESETS", "Channel", "ChannelParams", "ChannelPreset", "thorp_db_per_km"]

SOUND_SPEED_M_S = 1500.0  # nominal speed of sound in water
SOURCE_LEVEL_DB = 137.3  # A.2.1: transmit SPL, dB re 1 uPa at 1 m
RECEIVE_SENSITIVITY_DB = -207.0  # A.2.2: AS-1 hydrophone, dB re 1 V/uPa
FRONT_END_GAIN_DB = 17.0 + 40.0  # A.2.2: JFET stage 17 dB + Sallen-Key band-pass 40 dB
PASSBAND_HZ = (20_000.0, 40_000.0)  # A.2.3: 20 kHz to 40 kHz band-pass
BESSEL_ORDER = 2  # per edge (4th-order band-pass); the thesis states a Bessel response only
REFLECTION_DECAY_DB = 20.0  # decay_s = time for reflections to fall 20 dB (reading of Fig. A-1)
TAIL_DECAYS = 2.0  # reflections generated up to 2 x decay_s (-40 dB)
MOTOR_BAND_HZ = (5_000.0, 20_000.0)  # A.3.1 / Fig. A-2: strongest band of the motor noise
MOTOR_EDGE_HZ = 70_000.0  # Fig. A-2: noise attenuates slowly towards 70 kHz
MOTOR_FALL_DB = 20.0  # assumed drop from 20 kHz to 70 kHz ("slowly"); not stated numerically
# assumed 5-20 kHz spectral level at the hydrophone, dB re 1 uPa^2/Hz: Fig. A-2 has no absolute
# scale; 72 dB puts the noise in the 30/36 kHz bins about 15 dB under a 10 m pulse, so the motor
# "interferes substantially" yet words still decode, as Fig. A-4 shows in tank and pool
MOTOR_LEVEL_DB = 72.0


def thorp_db_per_km(freq_hz: float) -> float:
    """Thorp's sea-water absorption (dB/km) at ``freq_hz`` (Stojanovic and Preisig 2009)."""
    f = freq_hz / 1000.0
    f2 = f * f
    return 0.11 * f2 / (1 + f2) + 44 * f2 / (4100 + f2) + 2.75e-4 * f2 + 0.003


@dataclass(frozen=True)
class ChannelPreset:
    """A multipath environment.

    ``decay_s``: reflections 20 dB down; ``first_reflection_s``: earliest reflection delay
    (shortest extra path / c); ``reflection_gain``: amplitude of the strongest reflection
    relative to the direct path; ``reflections``: how many; ``ambient_db``: ambient noise
    spectral level, dB re 1 uPa^2/Hz.
    """

    name: str
    decay_s: float
    first_reflection_s: float
    reflection_gain: float
    reflections: int
    ambient_db: float
    doc: str = ""


PRESETS: dict[str, ChannelPreset] = {
    p.name: p
    for p in (
        ChannelPreset(
            "tank",
            0.020,
            0.0002,
            0.8,
            60,
            40.0,
            "1.2 x 0.3 x 0.45 m glass tank; 20 ms decay from Fig. A-1",
        ),
        ChannelPreset(
            "pool",
            0.003,
            0.0008,
            0.6,
            25,
            40.0,
            "small pool 12.5 x 5.5 x 1.2 m; 3 ms decay from Fig. A-1",
        ),
        ChannelPreset(
            "large-pool",
            0.005,
            0.002,
            0.5,
            25,
            40.0,
            "23 x 12.5 x 3 m; decay assumed (not measured in the thesis)",
        ),
        ChannelPreset(
            "sea",
            0.002,
            0.004,
            0.3,
            6,
            45.0,
            "open sea: surface and bottom bounces only; ambient ~ sea state 2 at 30 kHz (Wenz)",
        ),
    )
}


#: The in-band SNRs a channel accepts, dB: 300 dB puts the noise at 1e-15 of the pulse (a
#: double's round-off); -100 dB is noise 1e5 times the pulse, far past any decoding.
SNR_RANGE_DB = (-100.0, 300.0)


@dataclass(frozen=True)
class ChannelParams:
    """What the channel simulator needs: environment, range, noise, motion and seed.

    ``snr_db``: when given, the ambient noise is white with this ratio of direct-path pulse
    power to noise power inside the 20-40 kHz receiver passband (the motor noise, if on, adds
    to it). ``doppler_m_s``: closing speed (positive compresses time).
    """

    preset: str = "pool"
    distance_m: float = 10.0
    motor_on: bool = False
    snr_db: float | None = None
    doppler_m_s: float = 0.0
    source_level_db: float = SOURCE_LEVEL_DB
    seed: int | None = 0

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ValidationError(
                f"channel.preset = {self.preset!r}: must be one of {', '.join(PRESETS)}",
                parameter="channel.preset",
                value=self.preset,
            )
        if not (np.isfinite(self.distance_m) and self.distance_m >= 0.1):
            raise ValidationError(
                f"channel.distance_m = {self.distance_m!r}: must be at least 0.1 m",
                parameter="channel.distance_m",
                value=self.distance_m,
            )
        if self.snr_db is not None and not SNR_RANGE_DB[0] <= self.snr_db <= SNR_RANGE_DB[1]:
            raise ValidationError(
                f"channel.snr_db = {self.snr_db!r} (--snr): must be from {SNR_RANGE_DB[0]:g} to "
                f"{SNR_RANGE_DB[1]:g} dB (beyond 300 dB the noise is under the signal's "
                "round-off)",
                parameter="channel.snr_db",
                value=self.snr_db,
            )
        if abs(self.doppler_m_s) >= 0.1 * SOUND_SPEED_M_S:
            raise ValidationError(
                f"channel.doppler_m_s = {self.doppler_m_s!r}: must be below 150 m/s",
                parameter="channel.doppler_m_s",
                value=self.doppler_m_s,
            )

    @property
    def preset_info(self) -> ChannelPreset:
        return PRESETS[self.preset]


def _db(x: float) -> float:
    return 10.0 ** (x / 20.0)


class Channel:
    """A stateful channel: feed consecutive transmitter blocks to :meth:`process`."""

    def __init__(self, params: ChannelParams, sample_rate: float) -> None:
        self.params = params
        self.rate = float(sample_rate)
        self.rng = np.random.default_rng(params.seed)
        preset = params.preset_info
        r = params.distance_m
        centre = 0.5 * (PASSBAND_HZ[0] + PASSBAND_HZ[1])
        loss_db = 20.0 * np.log10(r) + thorp_db_per_km(centre) * r / 1000.0
        # peak pressure (uPa) of the direct path at the receiver -> volts after the front end
        to_volts = _db(RECEIVE_SENSITIVITY_DB + FRONT_END_GAIN_DB)
        self.signal_scale = np.sqrt(2.0) * _db(params.source_level_db - loss_db) * to_volts
        self._to_volts = to_volts
        # sparse multipath impulse response (delays in samples, amplitudes)
        tau = preset.decay_s / np.log(10.0 ** (REFLECTION_DECAY_DB / 20.0))
        lo, hi = (
            preset.first_reflection_s,
            max(TAIL_DECAYS * preset.decay_s, 1.5 * preset.first_reflection_s),
        )
        delays = np.sort(self.rng.uniform(lo, hi, preset.reflections))
        amps = preset.reflection_gain * np.exp(-(delays - lo) / tau)
        amps *= self.rng.choice([-1.0, 1.0], preset.reflections)
        self.delays = np.round(delays * self.rate).astype(int)
        self.gains = amps
        self._history = np.zeros(int(self.delays.max(initial=0)))
        # band-pass front end
        self._sos = sps.bessel(
            BESSEL_ORDER, PASSBAND_HZ, btype="bandpass", fs=self.rate, output="sos", norm="mag"
        )
        self._zi = np.zeros((self._sos.shape[0], 2))
        # ambient noise std in volts after the front-end gain (white over 0..fs/2)
        nyquist = 0.5 * self.rate
        if params.snr_db is None:
            var_upa = 10.0 ** (preset.ambient_db / 10.0) * nyquist
            self.ambient_std = np.sqrt(var_upa) * to_volts
        else:
            pulse_power = 0.5 * self.signal_scale**2
            band_fraction = (PASSBAND_HZ[1] - PASSBAND_HZ[0]) / nyquist
            self.ambient_std = np.sqrt(pulse_power / 10.0 ** (params.snr_db / 10.0) / band_fraction)

    def _motor_noise(self, n: int) -> np.ndarray:
        """Broadband motor noise (volts) with the spectral shape of Fig. A-2."""
        freqs = np.fft.rfftfreq(n, 1.0 / self.rate)
        lo, hi = MOTOR_BAND_HZ
        level = np.full(freqs.shape, MOTOR_LEVEL_DB)
        below = freqs < lo
        level[below] -= 12.0 * np.log2(lo / np.maximum(freqs[below], 1.0))  # roll-off below
        above = freqs > hi
        slope = MOTOR_FALL_DB / np.log2(MOTOR_EDGE_HZ / hi)  # dB per octave above 20 kHz
        level[above] -= slope * np.log2(freqs[above] / hi)
        level[freqs > MOTOR_EDGE_HZ] -= 40.0  # beyond 70 kHz: negligible
        amp = np.sqrt(10.0 ** (level / 10.0) * self.rate / 2.0)  # per-bin scale, uPa
        spectrum = amp * (
            self.rng.standard_normal(freqs.size) + 1j * self.rng.standard_normal(freqs.size)
        )
        # a complex Gaussian bin of std amp per part gives variance amp^2 * 2 / n after irfft
        return np.fft.irfft(spectrum, n) * np.sqrt(n / 2.0) * self._to_volts

    def process(self, tx: np.ndarray) -> np.ndarray:
        """The front-end output (volts at the VGA input) for the next transmitter block."""
        x = np.asarray(tx, dtype=float)
        if self.params.doppler_m_s != 0.0 and x.size > 1:
            factor = 1.0 + self.params.doppler_m_s / SOUND_SPEED_M_S
            t_out = np.arange(round(x.size / factor)) * factor
            x = np.interp(t_out, np.arange(x.size), x)
        n = x.size
        ext = np.concatenate([self._history, x])
        h = self._history.size
        y = x.copy()
        for d, g in zip(self.delays, self.gains, strict=True):
            y += g * ext[h - d : h - d + n]
        if h:
            self._history = ext[-h:]
        y *= self.signal_scale
        y += self.ambient_std * self.rng.standard_normal(n)
        if self.params.motor_on:
            y += self._motor_noise(n)
        y, self._zi = sps.sosfilt(self._sos, y, zi=self._zi)
        return y
