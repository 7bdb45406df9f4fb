"""``fabkit modem encode|decode|simulate``: SoFi's acoustic command link (thesis 4.7, App. A)."""

from __future__ import annotations

import click

from fabkit.cli.common import FiniteFloat, json_option, options_named
from fabkit.cli.output import emit_json, emit_table


@click.group()
def modem() -> None:
    """Encode, decode and simulate SoFi's acoustic command words."""


@modem.command()
@click.option("--thrust", type=click.IntRange(0, 3), default=0, show_default=True)
@click.option("--frequency", default="off", show_default=True, help="off|low|medium|high or 0..3.")
@click.option("--pitch", type=click.IntRange(-3, 3), default=0, show_default=True)
@click.option("--yaw", type=click.IntRange(-3, 3), default=0, show_default=True)
@click.option("--video", is_flag=True, help="Request video recording.")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False), help="WAV file.")
@click.option(
    "--rate",
    type=FiniteFloat(lo=1.0, unit="hz"),
    default=250_000,
    show_default=True,
    help="Sample rate, Hz (units allowed: 250kHz).",
)
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
@json_option
def encode(thrust, frequency, pitch, yaw, video, out, rate, force, as_json) -> None:
    """Write one command word as an FSK WAV (1.0 s, full scale)."""
    from fabkit.control.fish.commands import Command, encode_word
    from fabkit.control.fish.modem_tx import transmit, write_wav
    from fabkit.errors import ValidationError

    freq = int(frequency) if frequency.isdigit() else frequency
    command = Command(thrust=thrust, frequency=freq, pitch=pitch, yaw=yaw, video=video)
    word = encode_word(command)
    if not float(rate).is_integer():
        raise ValidationError(
            f"--rate = {rate:g} Hz: a sample rate is a whole number of Hz",
            parameter="--rate",
            value=rate,
        )
    rate = int(rate)
    with options_named({"sample_rate": "--rate"}):
        write_wav(out, transmit([word], rate), rate, force=force)
    data = {"word": word, "word_hex": f"0x{word:04x}", "command": command.to_dict(), "out": out}
    if as_json:
        emit_json(data)
    else:
        emit_table([("word", f"0x{word:04x}"), ("wrote", out)], title="modem encode")


@modem.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--fixed-point", is_flag=True, help="Use the microcontroller's integer arithmetic.")
@json_option
def decode(file, fixed_point, as_json) -> None:
    """Decode the command words in a WAV recording (1.0 = 1 V at the receiver's VGA input)."""
    from fabkit.control.fish.modem_rx import decode_signal
    from fabkit.control.fish.modem_tx import read_wav

    samples, rate = read_wav(file)
    result = decode_signal(samples, rate, fixed_point=fixed_point)
    if as_json:
        emit_json(result.to_dict())
        return
    click.echo(f"{file}: {len(result.words)} word(s), {len(result.rejected)} rejected by timing")
    for w in result.words:
        cmd = (
            "invalid"
            if w.command is None
            else " ".join(f"{k}={v}" for k, v in w.command.to_dict().items())
        )
        click.echo(f"  t={w.t:7.3f} s  0x{w.raw:04x}  {w.status:9s}  {cmd}")


@modem.command()
@click.option(
    "--preset",
    type=click.Choice(["tank", "pool", "large-pool", "sea"]),
    default="pool",
    show_default=True,
)
@click.option(
    "--distance",
    type=FiniteFloat(lo=0.1, unit="m"),
    default=10.0,
    show_default=True,
    help="Range, m (units allowed: 10m, 500cm).",
)
@click.option("--words", "count", type=click.IntRange(1, 100_000), default=250, show_default=True)
@click.option(
    "--snr",
    type=FiniteFloat(unit="db"),
    default=None,
    help="In-band SNR, dB (replaces ambient noise; 10 or 10dB).",
)
@click.option("--motor", is_flag=True, help="Add the fish motor's broadband noise.")
@click.option(
    "--doppler",
    type=FiniteFloat(lo=-100.0, hi=100.0, unit="m/s"),
    default=0.0,
    show_default=True,
    help="Closing speed, m/s (units allowed: 1m/s, 50cm/s).",
)
@click.option("--fixed-point", is_flag=True, help="Use the microcontroller's integer arithmetic.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@json_option
def simulate(preset, distance, count, snr, motor, doppler, fixed_point, seed, as_json) -> None:
    """Send random command words through a simulated channel; report word and bit error rates."""
    import numpy as np

    from fabkit.control.fish.channel import ChannelParams
    from fabkit.control.fish.modem import random_words, simulate_link

    params = ChannelParams(
        preset=preset,
        distance_m=distance,
        motor_on=motor,
        snr_db=snr,
        doppler_m_s=doppler,
        seed=seed,
    )
    words = random_words(count, np.random.default_rng(seed))
    result = simulate_link(words, params, fixed_point=fixed_point)
    if as_json:
        emit_json(result.to_dict())
        return
    emit_table(
        [
            ("words sent", str(result.words_sent)),
            ("words correct", str(result.words_correct)),
            ("word error rate", f"{result.word_error_rate:.4f}"),
            (
                "bit error rate",
                f"{result.bit_error_rate:.5f}"
                + (
                    f" ({result.bits_missed} of {result.bits_sent} bits not received, counted "
                    "as wrong)"
                    if result.bits_missed
                    else ""
                ),
            ),
            ("undetected errors", str(result.words_undetected_errors)),
            ("rejected by timing", str(result.words_rejected_timing)),
        ],
        title=f"modem simulate: {preset}, {distance:g} m",
    )


@modem.command("range", short_help="Fig. A-3: percent of bits correct against range.")
@click.option(
    "--preset",
    type=click.Choice(["tank", "pool", "large-pool", "sea"]),
    default="pool",
    show_default=True,
)
@click.option(
    "--distances",
    default="1,10,30,100,300",
    show_default=True,
    help="Comma-separated ranges in metres (units allowed).",
)
@click.option("--bits", type=click.IntRange(1, 10_000), default=200, show_default=True)
@click.option("--motor", is_flag=True, help="Add the pump motor's broadband noise.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@json_option
def range_cmd(preset, distances, bits, motor, seed, as_json) -> None:
    """Fig. A-3: alternating bits at 20 bit/s per distance; percent correct, longest run."""
    from fabkit.control.fish.modem import bit_range_test
    from fabkit.units import parse_quantity

    ranges = [parse_quantity(d, "m", parameter="--distances") for d in distances.split(",")]
    with options_named({"channel.distance_m": "--distances"}):
        points = bit_range_test(ranges, bits=bits, preset=preset, motor_on=motor, seed=seed)
    rows = [
        {
            "distance_m": p.distance_m,
            "percent_correct": p.percent_correct,
            "percent_missed": p.percent_missed,
            "longest_error_free": p.longest_error_free,
            "bits": p.bits_sent,
        }
        for p in points
    ]
    if as_json:
        emit_json({"preset": preset, "points": rows})
        return
    click.echo(f"{'distance [m]':>13}{'correct [%]':>13}{'missed [%]':>13}{'longest run':>13}")
    for r in rows:
        click.echo(
            f"{r['distance_m']:>13g}{r['percent_correct']:>13.1f}{r['percent_missed']:>13.1f}"
            f"{r['longest_error_free']:>13d}"
        )
