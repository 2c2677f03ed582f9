"""The command line: ``dynsim COMMAND FILE [options]`` (also ``python -m dynsim``).

Commands: ``derive`` (the Lagrange derivation, step by step), ``equations``,
``state-space``, ``equilibria`` (at the inputs of the file's [operating_point], else its
[simulate] inputs at t0, else 0; the text says which), ``linearize`` (at the
[operating_point], trimmed where it leaves states out, else at the file's initial state
with those inputs), ``simulate`` (the file's [simulate] settings), ``check`` (reads and
derives the model, reporting every problem). ``--format`` is text, latex, json or csv
(FORMATS_OF: csv for simulate alone, latex not for it, text alone for check and report);
``--params k=2 m=1`` overrides parameter values, each name once; ``-o FILE`` writes the
result there (never onto the model file). Exit codes: 0 done, 1 the model or its analysis
failed, or the output could not be written (the message says why), 2 the command line
itself is wrong.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import sys
from pathlib import Path

import numpy as np

from ..core.errors import ModelError
from ..core.printing import text
from ..report import html as report_html
from ..run.simulate import SimulationError
from .modelfile import load

COMMANDS = ("derive", "equations", "state-space", "equilibria", "linearize", "simulate",
            "check", "report")
FORMATS = ("text", "latex", "json", "csv")
#: the formats each command gives (a command given another one refuses it by name)
FORMATS_OF = {"simulate": ("text", "json", "csv"), "check": ("text",), "report": ("text",),
              **{c: ("text", "latex", "json") for c in ("derive", "equations", "state-space",
                                                        "equilibria", "linearize")}}


class _Usage(Exception):
    """The command line itself is wrong (exit code 2); the message says how."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dynsim", description="Derive, analyse and simulate a model file (TOML).")
    p.add_argument("command", choices=COMMANDS, help="what to do with the model")
    p.add_argument("file", help="the model file (.toml)")
    p.add_argument("--format", choices=FORMATS, default="text", help="output format")
    p.add_argument("--params", nargs="*", default=[], metavar="NAME=VALUE",
                   help="parameter values overriding the file's")
    p.add_argument("-o", "--output", help="write the result to this file")
    p.add_argument("--t-end", type=float, help="simulate: the end time")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="simulate: no progress bar (one is shown on stderr once a run "
                        "takes 2 s)")
    return p


def _overrides(model, pairs: list[str]) -> dict:
    by_name = {p.name: p for p in model.parameters}
    known = {p.name: p for p in model.state_space().parameters}
    out = {}
    given: dict[str, str] = {}
    for pair in pairs:
        name, eq, value = pair.partition("=")
        if not eq:
            raise _Usage(f"--params takes NAME=VALUE, not {pair!r}")
        if name in given:
            raise _Usage(f"--params gives {name} twice ({name}={given[name]} and "
                         f"{name}={value}): give each parameter once")
        given[name] = value
        sym = by_name.get(name) or known.get(name)
        if sym is None:
            raise ModelError(f"--params gives {name!r}, which is not a parameter of the "
                             f"model; its parameters are {', '.join(sorted(known))}")
        try:
            out[sym] = float(value)
        except ValueError:
            raise _Usage(f"--params {name}={value}: the value must be a number") from None
    return out


def _result(args, model) -> str:
    """The command's result on the model, in the format asked for."""
    params = {**model.parameters, **_overrides(model, args.params)}
    fmt, cmd = args.format, args.command
    if cmd == "derive":
        return _derivation(args, model, fmt)
    if cmd == "equations":
        eom = model.equations()
        return _shown(fmt, eom, {"equations": [str(e) for e in eom.equations]})
    ss = model.state_space()
    if cmd == "check":
        return _checked(args, model, ss)
    if cmd == "state-space":
        return _shown(fmt, ss, {"states": ss.state_names,
                                "f": [str(e) for e in ss.f],
                                "inputs": [u.name for u in ss.inputs]})
    if cmd == "equilibria":
        return _equilibria(model, ss, params, fmt)
    if cmd == "linearize":
        return _linearized(model, ss, params, fmt)
    if cmd == "simulate":
        return _simulated(args, model, params, fmt)
    raise SystemExit(f"dynsim: unknown command {cmd!r}")  # pragma: no cover - argparse


def _derivation(args, model, fmt: str) -> str:
    """derive: the Lagrange derivation, step by step (a model of energies alone)."""
    d = model.description
    if not hasattr(d, "derivation"):
        instead = ("'state-space'" if model.kind in ("state_space", "hamiltonian")
                   else "'equations' or 'state-space'")
        raise ModelError(f"derive shows a Lagrange derivation; {args.file} is a "
                         f"{model.kind} model: try {instead}")
    der = d.derivation()
    return _shown(fmt, der, {"steps": [
        {"coordinate": str(st.coordinate), "equation": str(st.equation)} for st in der]})


def _checked(args, model, ss) -> str:
    """check: the whole derivation with its checks, and the units where they can be
    checked (a ModelError naming every problem)."""
    _ = ss.contract  # the whole derivation, with its checks
    lines = [f"{args.file}: {model.kind} model with states "
             f"{', '.join(ss.state_names)} and inputs "
             f"{', '.join(u.name for u in ss.inputs) or 'none'}: derived"]
    if model.kind == "network":
        lines.append("units: not checked for a netlist yet (its coordinates are "
                     "the parts' nodes and charges, which the file gives no units)")
    elif model.kind not in ("state_space", "hamiltonian") and any(
            model.units.values()) and not hasattr(model.equations(), "check_units"):
        lines.append("units: not checked for a nonholonomic model yet")
    elif model.kind not in ("state_space", "hamiltonian") and any(
            model.units.values()):
        report = model.check_units()
        lines.append(str(report))
        if not report:
            raise ModelError("\n".join(lines))
    return "\n".join(lines) + "\nok"


def _equilibria(model, ss, params, fmt: str) -> str:
    """equilibria: at the file's operating inputs (the text says which)."""
    u0, note = model.operating_inputs()
    eq = ss.equilibria(inputs=u0, params=params)
    return _shown(fmt, eq, {"equilibria": [{text(k): text(v) for k, v in e.items()}
                                           for e in eq], "reason": eq.reason,
                            "inputs": {u.name: v for u, v in u0.items()}}, note)


def _linearized(model, ss, params, fmt: str) -> str:
    """linearize: at the [operating_point] (trimmed), else at the [initial] state with the
    [simulate] inputs at t0, where a failure says how to give the point."""
    try:
        x0, u0, note = model.operating_point(params)
        lin = ss.linearize(x0=x0, u0=u0, params=params)
    except ModelError as exc:
        if model.operating is not None:
            raise
        raise ModelError(
            f"{exc}\n(linearized at the file's [initial] state with the inputs of "
            "[simulate] at t0: give the point in an [operating_point] table, e.g. "
            "inputs = { u = 1.0 } with the states left out, which are then trimmed)"
        ) from None
    return _shown(fmt, lin, {
        "states": list(lin.state_names), "inputs": list(lin.input_names),
        "outputs": list(lin.output_names),
        **{k: np.asarray(getattr(lin, k).evalf(), dtype=float).tolist() for k in "ABCD"},
        "stability": lin.stability(),
        "x0": {text(k): float(v) for k, v in x0.items()},
        "u0": {text(k): float(v) for k, v in u0.items()}}, note)


def _simulated(args, model, params, fmt: str) -> str:
    """simulate: the file's [simulate] settings (--t-end overrides the end time); the
    states and outputs by time (csv, json) or the result and its final state (text)."""
    over = {"params": params, "progress": False if args.quiet else None}
    if args.t_end is not None:
        over["t_end"] = args.t_end
    res = model.simulate(**over)
    cols = ["t", *res.state_names, *[n for n in res.output_names
                                     if n not in res.state_names]]
    data = np.column_stack([res.t, res.states] + [res[n][:, None] for n in cols[
        1 + len(res.state_names):]])
    if fmt == "csv":
        return ",".join(cols) + "\n" + "\n".join(
            ",".join(repr(float(v)) for v in row) for row in data)
    if fmt == "json":
        return json.dumps({"columns": cols, "data": data.tolist(),
                           "status": res.status, "stats": _plain(res.stats)})
    return f"{res!r}\nfinal state: " + ", ".join(
        f"{n} = {res[n][-1]:.6g}" for n in res.state_names)


def _plain(d: dict) -> dict:
    return {k: (v if isinstance(v, int | float | str) else str(v)) for k, v in d.items()}


def _shown(fmt: str, obj, data: dict, note: str = "") -> str:
    """The result in its format; ``note`` (where the operating point came from) heads the
    text."""
    if fmt == "latex":
        return obj._repr_latex_()
    if fmt == "json":
        return json.dumps(data, indent=2)
    return f"{note}\n{obj}" if note else str(obj)


def _check_command_line(args) -> None:
    """What can be refused before the model is read: a format the command does not give,
    and an output file that is the model file itself (it would be overwritten)."""
    given = FORMATS_OF.get(args.command, FORMATS)
    if args.format not in given:
        what = {"csv": "--format csv is for simulate (a table of times and states)"}.get(
            args.format, f"--format {args.format} is not for {args.command}")
        raise _Usage(f"{what}: {args.command} gives {' or '.join(given)}")
    target = args.output
    if args.command == "report" and target is None:
        target = Path(args.file).with_suffix(".html").name
    if target is not None and _same_file(target, args.file):
        raise _Usage(f"-o {target} is the model file itself, which it would overwrite: "
                     "give another output file")


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # (one of them does not exist: then they are not one file)
        return os.path.abspath(a) == os.path.abspath(b)


def _write_error(path, exc: OSError) -> str:
    """Why ``path`` could not be written, in a line."""
    folder = os.path.dirname(os.path.abspath(path))
    blocking = next((p for p in Path(folder, "_").parents if p.is_file()), Path(folder))
    why = {errno.ENOENT: f"there is no folder {folder}",
           errno.ENOTDIR: f"{blocking} is a file, not a folder",
           errno.EISDIR: "it is a folder",
           errno.ENOSPC: "no space left on the device",
           errno.EACCES: "permission denied",
           errno.EROFS: "the file system is read-only"}.get(exc.errno, exc.strerror or str(exc))
    return f"cannot write {path}: {why}"


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        _check_command_line(args)
        model = load(args.file)
        if args.command == "report":
            target = Path(args.output or Path(args.file).with_suffix(".html").name)
            try:
                path = report_html.write(model, target)
            except OSError as exc:
                raise ModelError(_write_error(target, exc)) from None
            print(f"dynsim report: wrote {path.resolve()}")
            return 0
        out = _result(args, model)
        if args.output:
            try:
                Path(args.output).write_text(out + "\n")
            except OSError as exc:
                raise ModelError(_write_error(args.output, exc)) from None
    except _Usage as exc:
        print(f"dynsim {args.command}: {exc}", file=sys.stderr)
        return 2
    except (ModelError, SimulationError) as exc:
        print(f"dynsim {args.command}: {exc}", file=sys.stderr)
        return 1
    if args.output:
        print(f"dynsim {args.command}: wrote {args.output}")
    else:
        print(out)
    return 0

