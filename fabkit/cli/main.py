"""Entry point: ``fabkit``. Sub-command groups are imported lazily so ``--help`` stays instant."""

from __future__ import annotations

import importlib
import importlib.util
import logging
import os
import sys

import click

from fabkit import __version__

#: Exit status of a command whose stdout reader closed the pipe (128 + SIGPIPE, as the shell
#: reports a tool killed by it).
SIGPIPE_EXIT = 141

# command name -> "module:attribute" of a click command or group
_COMMANDS: dict[str, str] = {
    "actuator": "fabkit.cli.actuator_cmd:actuator",
    "arm": "fabkit.cli.arm_cmd:arm",
    "analyze": "fabkit.cli.analyze_cmd:analyze",
    "build": "fabkit.cli.build_cmd:build",
    "fish": "fabkit.cli.fish_cmd:fish",
    "hw": "fabkit.cli.hw_cmd:hw",
    "materials": "fabkit.cli.materials_cmd:materials",
    "modem": "fabkit.cli.modem_cmd:modem",
    "mold": "fabkit.cli.mold_cmd:mold",
    "reproduce": "fabkit.cli.reproduce_cmd:reproduce",
    "sim": "fabkit.cli.sim_cmd:sim",
    "sweep": "fabkit.cli.sweep_cmd:sweep",
}


def _available(target: str) -> bool:
    return importlib.util.find_spec(target.split(":")[0]) is not None


def _load(target: str | None) -> click.Command | None:
    """Import ``module:attribute``; None when unknown or not (yet) part of this install."""
    if target is None or not _available(target):
        return None
    module_name, attr = target.split(":")
    return getattr(importlib.import_module(module_name), attr)


class LazyGroup(click.Group):
    """A group whose sub-commands (``name -> "module:attribute"``) load on first use."""

    def __init__(self, *args, commands_map: dict[str, str] | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.commands_map = dict(commands_map or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(n for n, t in self.commands_map.items() if _available(t))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        return _load(self.commands_map.get(cmd_name))


class FabkitGroup(click.Group):
    """Root group: lazy sub-commands, and fabkit errors as one line with exit code 2."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(name for name, target in _COMMANDS.items() if _available(target))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        return _load(_COMMANDS.get(cmd_name))

    def invoke(self, ctx: click.Context):  # type: ignore[override]
        from fabkit.errors import FabkitError

        # the sub-command's words: a usage error comes before --json's callback has run
        wants_json = "--json" in [*getattr(ctx, "_protected_args", ()), *ctx.args]
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            if wants_json:
                click.echo(_usage_json(exc))
            raise  # click prints the usage and the message on stderr, exit code 2
        except FabkitError as exc:
            _traceback_if_debugging(ctx)
            if (ctx.obj or {}).get("json"):
                click.echo(_error_json(exc))
            click.echo(f"error: {exc}", err=True)
            if exc.hint:
                click.echo(f"hint: {exc.hint}", err=True)
            ctx.exit(2)
        except BrokenPipeError:
            # the reader went away (``fabkit ... | head``): stop quietly, as a unix tool killed
            # by SIGPIPE does, with nothing more written to the closed pipe at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            ctx.exit(SIGPIPE_EXIT)
        except OSError as exc:
            _traceback_if_debugging(ctx)
            if (ctx.obj or {}).get("json") or wants_json:
                click.echo(_error_json(exc))
            click.echo(f"error: {exc}", err=True)
            ctx.exit(2)


def _traceback_if_debugging(ctx: click.Context) -> None:
    """``--debug``: the traceback on stderr; the error is then reported as without it (the
    JSON object, the one line, exit code 2), so --debug adds and changes nothing else."""
    if (ctx.obj or {}).get("debug"):
        import traceback

        traceback.print_exc(file=sys.stderr)


def _usage_json(exc: click.UsageError) -> str:
    """A command-line usage error (a bad option value, a missing option) as ``_error_json``
    gives a fabkit error: the parameter is the option's name as typed."""
    import json

    param = getattr(exc, "param", None)
    name = None if param is None else (param.opts or [param.name])[0]
    body = {"type": type(exc).__name__, "message": exc.format_message(), "hint": None}
    body["parameter"] = name
    body["value"] = None  # every error object has the same five keys (README)
    return json.dumps({"error": body})


def _error_json(exc) -> str:
    """The error as one JSON object on stdout, for a ``--json`` caller: its kind, message,
    hint, the parameter and value it names, and a failed mold check's whole report. An
    ``OSError`` gives the file it could not use as its value."""
    import json

    body = {"type": type(exc).__name__, "message": str(exc), "hint": getattr(exc, "hint", None)}
    # the same five keys on every error object (README), null where the error names none
    body.update(parameter=None, value=None)
    if isinstance(exc, OSError) and exc.filename is not None:
        body["value"] = str(exc.filename)
    for key in ("parameter", "value"):
        if hasattr(exc, key):
            value = getattr(exc, key)
            body[key] = value if isinstance(value, str | int | float | bool | None) else repr(value)
    report = getattr(exc, "report", None)
    if report is not None:
        body["report"] = report.to_dict()
    body.update(getattr(exc, "details", None) or {})
    return json.dumps({"error": body}, default=str)


@click.group(cls=FabkitGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="fabkit")
@click.option("--debug", is_flag=True, help="Show full tracebacks and debug logging.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """fabkit: soft fluidic elastomer robots from parameters to molds, analysis and control."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    _log_like_the_cli(logging.DEBUG if debug else logging.WARNING)


#: A library warning repeated in one run (the same message template) is shown this often, then
#: once more to say that the rest are left out.
LOG_REPEATS = 3


class _CliLogFormat(logging.Formatter):
    """``warning [mocap_frames]: ...``: the CLI's own style, the module as the code (under
    ``--debug`` the whole logger name and the time as well)."""

    def __init__(self, debug: bool = False) -> None:
        super().__init__()
        self.debug = debug

    def format(self, record: logging.LogRecord) -> str:
        if self.debug:
            return f"{self.formatTime(record)} {record.levelname} {record.name}: " + (
                record.getMessage()
            )
        code = record.name.rsplit(".", 1)[-1]
        return f"{record.levelname.lower()} [{code}]: {record.getMessage()}"


class _Repeats(logging.Filter):
    """Lets each message template through :data:`LOG_REPEATS` times, then says the rest of it
    are left out (a lost mocap stream warns every period)."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: dict[tuple[str, str], int] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.name, str(record.msg))
        count = self.seen[key] = self.seen.get(key, 0) + 1
        if count == LOG_REPEATS + 1:
            record.msg = f"{record.msg} (repeated; further ones not shown)"
        return count <= LOG_REPEATS + 1


class _StderrHandler(logging.StreamHandler):
    """Writes to the ``sys.stderr`` of the moment (a test runner swaps it per invocation)."""

    fabkit_cli = True

    def emit(self, record: logging.LogRecord) -> None:
        self.stream = sys.stderr  # not setStream: it flushes the old one, maybe closed
        super().emit(record)


def _log_like_the_cli(level: int) -> None:
    """The library's log on stderr from ``level`` up: warnings in the CLI's style with repeats
    held back, or (``--debug``, DEBUG) everything, each record with its logger and time."""
    root = logging.getLogger()
    for handler in list(root.handlers):
        if getattr(handler, "fabkit_cli", False):
            root.removeHandler(handler)
    handler = _StderrHandler()
    debug = level <= logging.DEBUG
    handler.setFormatter(_CliLogFormat(debug))
    if not debug:
        handler.addFilter(_Repeats())
    root.addHandler(handler)
    root.setLevel(level)


def debug_first(args: list[str]) -> list[str]:
    """``--debug`` is the root group's option; anywhere before a ``--`` it is moved to the
    front, so ``fabkit actuator show foo --debug`` works as ``fabkit --debug actuator ...``."""
    end = args.index("--") if "--" in args else len(args)
    if "--debug" not in args[:end]:
        return args
    rest = [a for i, a in enumerate(args) if not (i < end and a == "--debug")]
    return ["--debug", *rest]


def main() -> None:
    """Console-script entry point."""
    cli(args=debug_first(sys.argv[1:]), prog_name="fabkit")


if __name__ == "__main__":  # pragma: no cover
    main()
