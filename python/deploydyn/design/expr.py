"""The small expression language of design files, parsed and evaluated without ``eval``.

    minimize = { expr = "max_omega_rad_s + 1e-4 * bodies.antenna.law.duration_s" }

Grammar (blanks ignored)::

    expr    = term *( ("+" / "-") term )
    term    = unary *( ("*" / "/") unary )
    unary   = ("+" / "-") unary / power
    power   = atom [ "**" unary ]                 (right-associative: 2 ** -1, a ** b ** c)
    atom    = number / call / name / "(" expr ")"
    call    = ("abs" / "min" / "max" / "sqrt" / "log") "(" expr *( "," expr ) ")"
    name    = word *( "[" integer "]" ) *( "." word *( "[" integer "]" ) )
    word    = ( letter / "_" ) *( letter / digit / "_" )

A name is a metric (a numeric field of ``summary.json`` by its dotted path, e.g.
``final.krylov_deg[1]``) or a scenario key (``deployment.duration_s``); which one is decided when
the design file is checked (:meth:`Expr.names`). ``log`` is the natural logarithm; ``min`` and
``max`` take one or more arguments, ``abs``, ``sqrt`` and ``log`` exactly one. Errors are
:class:`ConfigError` with the key of the expression, the position and what is allowed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError

__all__ = ["FUNCTIONS", "MAX_EXPR_CHARS", "MAX_EXPR_DEPTH", "Expr", "parse_expr"]

FUNCTIONS: dict[str, tuple[Callable[..., float], int | None]] = {
    "abs": (abs, 1),
    "sqrt": (math.sqrt, 1),
    "log": (math.log, 1),
    "min": (min, None),
    "max": (max, None),
}

_ALLOWED = (
    "numbers, + - * / **, parentheses, abs, min, max, sqrt, log, and names of metrics or scenario keys"
)

#: Longest expression accepted (characters) and deepest nesting of its operations (parentheses,
#: operators, signs and calls inside one another; a sum of n terms nests n - 1 deep): parsing
#: and evaluating recurse once per level, so both are bounded well below Python's recursion limit.
MAX_EXPR_CHARS = 10_000
MAX_EXPR_DEPTH = 100

# ASCII only (re.ASCII): digits are 0-9 (not "١"), names are A-Z, a-z, 0-9 and "_"
_TOKEN = re.compile(
    r"\s*(?:"
    r"(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
    r"|(?P<name>[A-Za-z_]\w*(?:\[\s*\d+\s*\])*(?:\.[A-Za-z_]\w*(?:\[\s*\d+\s*\])*)*)"
    r"|(?P<op>\*\*|[-+*/(),])"
    r")",
    re.ASCII,
)


@dataclass(frozen=True)
class _Tok:
    kind: str  # "num" | "name" | "op" | "end"
    text: str
    pos: int


def _tokens(text: str, key: str) -> list[_Tok]:
    out: list[_Tok] = []
    i = 0
    n = len(text)
    while True:
        while i < n and text[i].isspace():
            i += 1
        if i >= n:
            out.append(_Tok("end", "", i))
            return out
        m = _TOKEN.match(text, i)
        if m is None or m.end() == i:
            raise ConfigError(
                key, message=f"{key}: {text!r}: unexpected {text[i]!r} at character {i + 1}; allowed: {_ALLOWED}"
            )
        kind = m.lastgroup or "op"
        tok = m.group(kind)
        out.append(_Tok(kind, re.sub(r"\s+", "", tok) if kind == "name" else tok, m.start(kind)))
        i = m.end()


# AST nodes: ("num", value) | ("name", text) | ("neg", node) | ("bin", op, a, b) | ("call", f, [args])
_Node = tuple


class _Parser:
    def __init__(self, text: str, key: str) -> None:
        self.text = text
        self.key = key
        self.toks = _tokens(text, key)
        self.i = 0
        self.level = 0  # constructs open inside one another (parentheses, calls, signs, powers)

    def deeper(self) -> None:
        self.level += 1
        if self.level > MAX_EXPR_DEPTH:
            raise _too_deep(self.text, self.key)

    def fail(self, tok: _Tok, what: str) -> ConfigError:
        at = "the end" if tok.kind == "end" else f"{tok.text!r} at character {tok.pos + 1}"
        return ConfigError(self.key, message=f"{self.key}: {self.text!r}: {what}, found {at}; allowed: {_ALLOWED}")

    def peek(self) -> _Tok:
        return self.toks[self.i]

    def take(self) -> _Tok:
        t = self.toks[self.i]
        self.i += 1
        return t

    def expect(self, op: str) -> None:
        t = self.take()
        if t.kind != "op" or t.text != op:
            raise self.fail(t, f"expected {op!r}")

    def parse(self) -> _Node:
        node = self.expr()
        t = self.peek()
        if t.kind != "end":
            raise self.fail(t, "expected an operator or the end")
        return node

    def expr(self) -> _Node:
        node = self.term()
        while self.peek().kind == "op" and self.peek().text in ("+", "-"):
            op = self.take().text
            node = ("bin", op, node, self.term())
        return node

    def term(self) -> _Node:
        node = self.unary()
        while self.peek().kind == "op" and self.peek().text in ("*", "/"):
            op = self.take().text
            node = ("bin", op, node, self.unary())
        return node

    def unary(self) -> _Node:
        t = self.peek()
        if t.kind == "op" and t.text in ("+", "-"):
            self.take()
            self.deeper()
            inner = self.unary()
            self.level -= 1
            return ("neg", inner) if t.text == "-" else inner
        return self.power()

    def power(self) -> _Node:
        node = self.atom()
        t = self.peek()
        if t.kind == "op" and t.text == "**":
            self.take()
            self.deeper()
            node = ("bin", "**", node, self.unary())
            self.level -= 1
        return node

    def atom(self) -> _Node:
        t = self.take()
        if t.kind == "num":
            return ("num", float(t.text))
        if t.kind == "name":
            nxt = self.peek()
            if nxt.kind == "op" and nxt.text == "(":
                if t.text not in FUNCTIONS:
                    raise self.fail(t, f"{t.text!r} is not a function (abs, min, max, sqrt, log)")
                self.take()
                self.deeper()
                args = [self.expr()]
                while self.peek().kind == "op" and self.peek().text == ",":
                    self.take()
                    args.append(self.expr())
                self.expect(")")
                self.level -= 1
                arity = FUNCTIONS[t.text][1]
                if arity is not None and len(args) != arity:
                    raise ConfigError(
                        self.key,
                        message=f"{self.key}: {self.text!r}: {t.text}() takes {arity} argument, "
                        f"given {len(args)}; allowed: {_ALLOWED}",
                    )
                return ("call", t.text, args)
            if t.text in FUNCTIONS:
                raise self.fail(nxt, f"{t.text} is a function: expected '('")
            return ("name", t.text)
        if t.kind == "op" and t.text == "(":
            self.deeper()
            node = self.expr()
            self.expect(")")
            self.level -= 1
            return node
        raise self.fail(t, "expected a number, a name, a function or '('")


def _too_deep(text: str, key: str) -> ConfigError:
    return ConfigError(
        key,
        message=f"{key}: {text[:60]!r}{'...' if len(text) > 60 else ''}: nests operations deeper than "
        f"{MAX_EXPR_DEPTH} levels (parentheses, operators, signs or calls inside one another; a sum of n "
        f"terms nests n - 1 deep); allowed: at most {MAX_EXPR_DEPTH} levels",
    )


def _depth(tree: _Node) -> int:
    """Depth of an AST (a leaf is 1), without recursion."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(tree, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        kind = node[0]
        if kind == "neg":
            stack.append((node[1], d + 1))
        elif kind == "bin":
            stack.extend(((node[2], d + 1), (node[3], d + 1)))
        elif kind == "call":
            stack.extend((a, d + 1) for a in node[2])
    return deepest


def _names(node: _Node, acc: list[str]) -> None:
    kind = node[0]
    if kind == "name":
        if node[1] not in acc:
            acc.append(node[1])
    elif kind == "neg":
        _names(node[1], acc)
    elif kind == "bin":
        _names(node[2], acc)
        _names(node[3], acc)
    elif kind == "call":
        for a in node[2]:
            _names(a, acc)


def _eval(node: _Node, env: Mapping[str, float]) -> float:
    kind = node[0]
    if kind == "num":
        return node[1]
    if kind == "name":
        return float(env[node[1]])
    if kind == "neg":
        return -_eval(node[1], env)
    if kind == "bin":
        a = _eval(node[2], env)
        b = _eval(node[3], env)
        op = node[1]
        try:
            if op == "+":
                return a + b
            if op == "-":
                return a - b
            if op == "*":
                return a * b
            if op == "/":
                return a / b if b != 0.0 else math.copysign(math.inf, a) if a != 0.0 else math.nan
            r = a**b
            return float(r) if not isinstance(r, complex) else math.nan
        except OverflowError:
            return math.inf
        except ZeroDivisionError:  # 0 ** negative: IEEE pow gives inf (-inf for -0 and an odd power)
            odd = b == math.floor(b) and math.fmod(b, 2.0) != 0.0
            return math.copysign(math.inf, a) if odd else math.inf
    if kind == "call":
        f, _ = FUNCTIONS[node[1]]
        args = [_eval(a, env) for a in node[2]]
        try:
            return float(f(*args))
        except (ValueError, OverflowError):  # sqrt(-1), log(0): not a number
            return math.nan
    raise AssertionError(kind)  # pragma: no cover


@dataclass(frozen=True)
class Expr:
    """A parsed expression; :meth:`evaluate` takes the values of its names."""

    text: str
    tree: Any

    def names(self) -> list[str]:
        """The names it uses, in order of first appearance (canonical spelling, no blanks)."""
        acc: list[str] = []
        _names(self.tree, acc)
        return acc

    def evaluate(self, env: Mapping[str, float]) -> float:
        """The value (NaN for a domain error such as ``sqrt(-1)``, inf on overflow)."""
        return _eval(self.tree, env)


def parse_expr(text: Any, key: str = "expr") -> Expr:
    """Parse ``text``; :class:`ConfigError` naming ``key`` when it is not an expression."""
    if not isinstance(text, str) or not text.strip():
        raise ConfigError(key, text, "is not an expression (a non-empty string)", _ALLOWED)
    if len(text) > MAX_EXPR_CHARS:
        raise ConfigError(
            key,
            message=f"{key}: {text[:40]!r}...: is {len(text)} characters long; allowed: an expression of at most "
            f"{MAX_EXPR_CHARS} characters",
        )
    tree = _Parser(text, key).parse()
    if _depth(tree) > MAX_EXPR_DEPTH + 1:  # a left-deep chain (a long sum) is not nested in the parser
        raise _too_deep(text, key)
    return Expr(text, tree)
