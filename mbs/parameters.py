"""Named parameters of a system file: ``[parameters]`` and the references to them.

Details: docs/mbs.md, section "The module `mbs/parameters.py`".
"""

from __future__ import annotations

import ast
import difflib
import math
import operator
import tomllib

from flexsid.errors import InputError, UsageError
from flexsid.schema import did_you_mean, show

_FUNCS = {name: getattr(math, name) for name in ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sqrt", "exp",
                                                 "log", "radians", "degrees")}
_FUNCS["abs"] = abs
_CONSTS = {"pi": math.pi}
MAX_EXPRESSION_CHARS = 1000  # longest "${...}" expression [characters]
MAX_EXPRESSION_NODES = 400  # most syntax nodes (numbers, names, operators, calls) of one expression
MAX_EXPRESSION_DEPTH = 50  # deepest nesting of operators and calls
MAX_OVERRIDE_DEPTH = 32  # deepest nesting of lists and tables in a --param value


def short(v, width: int = 60) -> str:
    """A value for a one-line message (:func:`flexsid.schema.show`, 60 characters wide)."""
    return show(v, width)


def is_finite_number(v) -> bool:
    """True for an int or float (not bool) whose float value is finite."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond the float range
        return False


def _pow(a, b):
    """a ** b in floating point: an integer power like 9**9**9 would run for ever; a float one
    overflows at once (OverflowError, reported as an input error)."""
    r = float(a) ** float(b)
    if isinstance(r, complex):
        raise ValueError("negative base to a fractional power")
    return r


_BIN = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: _pow, ast.Mod: operator.mod}


def _shape(tree) -> tuple[int, int]:
    """(node count, depth) of a syntax tree, without recursion."""
    count, deepest, stack = 0, 0, [(tree, 1)]
    while stack:
        node, d = stack.pop()
        count += 1
        deepest = max(deepest, d)
        if count > MAX_EXPRESSION_NODES or deepest > MAX_EXPRESSION_DEPTH:
            break
        stack.extend((c, d + 1) for c in ast.iter_child_nodes(node))
    return count, deepest


def evaluate_expression(text: str, params: dict, *, file: str, field: str):
    """The value of an arithmetic expression with parameter names (no other Python): a finite
    int or float."""
    shown = short(text)
    if len(text) > MAX_EXPRESSION_CHARS:
        raise InputError(f"has an expression of {len(text)} characters, more than the {MAX_EXPRESSION_CHARS} "
                         f"allowed: {shown}", file=file, field=field)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise InputError(f"has an expression that cannot be read: {shown}", file=file, field=field) from None
    count, depth = _shape(tree)
    if count > MAX_EXPRESSION_NODES or depth > MAX_EXPRESSION_DEPTH:
        raise InputError(f"has an expression too complex to evaluate (more than {MAX_EXPRESSION_NODES} terms or "
                         f"{MAX_EXPRESSION_DEPTH} levels of nesting): {shown}", file=file, field=field)

    def fail(why):
        return InputError(f"expression {shown} cannot be evaluated: {why}", file=file, field=field)

    def finite(v):
        if not is_finite_number(v):
            raise fail("the result is not a finite number" + (f" ({short(v, 30)})" if isinstance(v, float) else ""))
        return v

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return finite(node.value)
        if isinstance(node, ast.Name):
            if node.id in params:
                v = params[node.id]
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise InputError(f"uses parameter {node.id!r} in an expression, but it is not a number "
                                     f"({short(v)})", file=file, field=field)
                if not is_finite_number(v):
                    raise fail(f"parameter {node.id!r} is not finite ({short(v, 30)})")
                return v
            if node.id in _CONSTS:
                return _CONSTS[node.id]
            raise InputError(f"refers to unknown parameter {short(node.id, 40)} in {shown}", file=file, field=field)
        if isinstance(node, ast.BinOp) and type(node.op) in _BIN:
            a, b = ev(node.left), ev(node.right)
            try:
                return finite(_BIN[type(node.op)](a, b))
            except (ZeroDivisionError, OverflowError, ValueError, TypeError) as exc:
                raise fail(str(exc) or type(exc).__name__) from None
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS and not node.keywords:
            args = [ev(a) for a in node.args]
            try:
                return finite(_FUNCS[node.func.id](*args))
            except (TypeError, ValueError, OverflowError, ZeroDivisionError) as exc:
                raise fail(str(exc) or type(exc).__name__) from None
        raise InputError(f"has an expression with something other than numbers, parameters and the functions "
                         f"{', '.join(sorted(_FUNCS))}: {shown}", file=file, field=field)

    return ev(tree)


def _nesting(v) -> int:
    deepest, stack = 0, [(v, 0)]
    while stack:
        o, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > MAX_OVERRIDE_DEPTH:
            break
        if isinstance(o, dict):
            stack.extend((a, d + 1) for a in o.values())
        elif isinstance(o, list):
            stack.extend((a, d + 1) for a in o)
    return deepest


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
        except RecursionError:
            raise UsageError(f"--param {name}: the value nests lists or tables too deeply") from None
        except ValueError as exc:  # e.g. an integer of more digits than Python converts
            raise UsageError(f"--param {name}: the value cannot be read ({str(exc).split(':')[0]})") from None
        if _nesting(out[name]) > MAX_OVERRIDE_DEPTH:
            raise UsageError(f"--param {name}: the value nests lists or tables more than {MAX_OVERRIDE_DEPTH} deep")
    return out


def resolve_parameters(raw: dict, overrides: dict, *, file: str) -> dict:
    """The parameter values: file values (expressions evaluated in order), then ``overrides``."""
    params: dict = {}
    table = raw.get("parameters", {})
    if not isinstance(table, dict):
        raise InputError("must be a table", file=file, field="parameters")
    unknown = [k for k in overrides if k not in table]
    if unknown:
        hint = did_you_mean(unknown[0], list(table))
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
            close = difflib.get_close_matches(name, list(params), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise InputError(f"refers to unknown parameter {name!r}{hint}", file=file, field=field)
        return params[name]
    return value
