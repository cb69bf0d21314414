"""A small s-expression reader for BDDL: symbols and parenthesised lists, `;` comments.

Every node keeps the line it starts on, so errors can point at the form they are about.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.bddl.errors import BddlError


@dataclass(frozen=True)
class Symbol:
    text: str
    line: int

    def render(self, limit: int = 80, depth: int = 0) -> str:
        return _clip(self.text, limit)


@dataclass(frozen=True)
class SList:
    items: tuple[SExpr, ...]
    line: int

    def render(self, limit: int = 80, depth: int = 0) -> str:
        if depth > 8:
            return "(...)"
        return _clip("(" + " ".join(item.render(limit, depth + 1) for item in self.items) + ")", limit)

    @property
    def head(self) -> str | None:
        """The first item's text when it is a symbol (the form's keyword), else None."""
        first = self.items[0] if self.items else None
        return first.text if isinstance(first, Symbol) else None


SExpr = Symbol | SList


def _clip(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def tokenize(text: str, source: str) -> list[tuple[str, int]]:
    """(token, line) pairs: "(", ")" and symbols; `;` starts a comment to the end of the line."""
    tokens: list[tuple[str, int]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.split(";", 1)[0]
        i, n = 0, len(line)
        while i < n:
            c = line[i]
            if c.isspace():
                i += 1
            elif c in "()":
                tokens.append((c, lineno))
                i += 1
            elif c == '"':
                raise BddlError(f"{source}:{lineno}: quoted strings are not BDDL; write the words bare")
            else:
                j = i
                while j < n and not line[j].isspace() and line[j] not in '();"':
                    j += 1
                tokens.append((line[i:j], lineno))
                i = j
    return tokens


def parse_sexpr(text: str, source: str) -> SList:
    """The single top-level list in `text`. Unbalanced parentheses, a bare symbol at top level or
    more than one top-level form raise BddlError naming the line."""
    tokens = tokenize(text, source)
    if not tokens:
        raise BddlError(f"{source}: empty file; a BDDL problem is one form (define (problem NAME) ...)")
    stack: list[tuple[list[SExpr], int]] = []
    top: list[SExpr] = []
    for tok, line in tokens:
        if tok == "(":
            stack.append(([], line))
        elif tok == ")":
            if not stack:
                raise BddlError(f"{source}:{line}: unbalanced parentheses: a ')' closes nothing")
            items, start = stack.pop()
            node = SList(tuple(items), start)
            (stack[-1][0] if stack else top).append(node)
        else:
            if not stack:
                raise BddlError(f"{source}:{line}: unbalanced parentheses: {tok!r} stands outside any form")
            stack[-1][0].append(Symbol(tok, line))
    if stack:
        raise BddlError(f"{source}:{stack[-1][1]}: unbalanced parentheses: the '(' opened on line "
                        f"{stack[-1][1]} is never closed ({len(stack)} open at the end of the file)")
    if len(top) != 1 or not isinstance(top[0], SList):
        raise BddlError(f"{source}: expected one top-level form (define ...), found {len(top)}")
    return top[0]
