"""Named parameters of a system file: ``[parameters]`` and the references to them.

A value anywhere in the file (outside ``[parameters]``) that is a string

- ``"$name"`` is replaced by the parameter's value (any TOML type: number, list, string, bool);
- ``"${expression}"`` is replaced by the value of an arithmetic expression of numbers and
  parameters: + - * / ** and parentheses, unary minus, and sin cos tan asin acos atan atan2 sqrt
  exp log abs radians degrees, pi (e.g. ``"${mass * length**2 / 3}"``).

Parameters may themselves be expressions of parameters defined before them. ``--param NAME=VALUE``
overrides a parameter before anything refers to it (VALUE is read as TOML: ``k=300``,
``flag=true``, ``axis=[0,0,1]``, ``name="x"``; anything else is taken as a string). Unknown names
are errors that name the file and the field.
"""

from __future__ import annotations

import ast
import math
import operator
import tomllib

from flexsid.errors import InputError, UsageError

_FUNCS = {name: getattr(math, name) for name in ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sqrt", "exp",
                                                 "log", "radians", "degrees")}
_FUNCS["abs"] = abs
_CONSTS = {"pi": math.pi}
def _pow(a, b):
    """a ** b in floating point: an integer power like 9**9**9 would run for ever; a float one
    overflows at once (OverflowError, reported as an input error)."""
    r = float(a) ** float(b)
    if isinstance(r, complex):
        raise ValueError("negative base to a fractional power")
    return r


_BIN = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: _pow, ast.Mod: operator.mod}


def evaluate_expression(text: str, params: dict, *, file: str, field: str):
    """The value of an arithmetic expression with parameter names (no other Python)."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise InputError(f"has an expression that cannot be read: {text!r}", file=file, field=field) from None

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return node.value
        if isinstance(node, ast.Name):
            if node.id in params:
                v = params[node.id]
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise InputError(f"uses parameter {node.id!r} in an expression, but it is not a number ({v!r})",
                                     file=file, field=field)
                return v
            if node.id in _CONSTS:
                return _CONSTS[node.id]
            raise InputError(f"refers to unknown parameter {node.id!r} in {text!r}", file=file, field=field)
        if isinstance(node, ast.BinOp) and type(node.op) in _BIN:
            try:
                return _BIN[type(node.op)](ev(node.left), ev(node.right))
            except (ZeroDivisionError, OverflowError, ValueError) as exc:
                raise InputError(f"expression {text!r} cannot be evaluated: {exc}", file=file, field=field) from None
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS and not node.keywords:
            try:
                return _FUNCS[node.func.id](*[ev(a) for a in node.args])
            except (TypeError, ValueError) as exc:
                raise InputError(f"expression {text!r} cannot be evaluated: {exc}", file=file, field=field) from None
        raise InputError(f"has an expression with something other than numbers, parameters and the functions "
                         f"{', '.join(sorted(_FUNCS))}: {text!r}", file=file, field=field)

    return ev(tree)


def parse_overrides(items: list[str] | None) -> dict:
    """``["k=300", "name=abc"]`` -> {"k": 300, "name": "abc"}; values read as TOML where they parse."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"--param needs NAME=VALUE, got {item!r}")
        name, text = item.split("=", 1)
        name = name.strip()
        if not name.isidentifier():
            raise UsageError(f"--param name must be an identifier, got {name!r}")
        try:
            out[name] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            out[name] = text
    return out


def resolve_parameters(raw: dict, overrides: dict, *, file: str) -> dict:
    """The parameter values: file values (expressions evaluated in order), then ``overrides``."""
    params: dict = {}
    table = raw.get("parameters", {})
    if not isinstance(table, dict):
        raise InputError("must be a table", file=file, field="parameters")
    unknown = [k for k in overrides if k not in table]
    if unknown:
        import difflib

        close = difflib.get_close_matches(unknown[0], list(table), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise InputError(f"--param {unknown[0]} is not a parameter of this file{hint}", file=file, field="parameters")
    for name, v in table.items():
        if name in overrides:
            params[name] = overrides[name]
            continue
        params[name] = substitute(v, params, file=file, field=f"parameters.{name}")
    return params


def substitute(value, params: dict, *, file: str, field: str):
    """Replace every "$name" / "${expr}" in ``value`` (recursively through tables and lists)."""
    if isinstance(value, dict):
        return {k: substitute(v, params, file=file, field=f"{field}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [substitute(v, params, file=file, field=f"{field}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, str) and value.startswith("$"):
        if value.startswith("${") and value.endswith("}"):
            return evaluate_expression(value[2:-1], params, file=file, field=field)
        name = value[1:]
        if name not in params:
            import difflib

            close = difflib.get_close_matches(name, list(params), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise InputError(f"refers to unknown parameter {name!r}{hint}", file=file, field=field)
        return params[name]
    return value
