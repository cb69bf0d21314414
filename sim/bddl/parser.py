"""BDDL text -> `BddlProblem`: LIBERO's problem sections, checked as they are read.

LIBERO's own reader (`bddl_utils.robosuite_parse_problem`) accepts more than it can run and
fails later with a KeyError; this one names the file, the line, the form and the valid options.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from sim.bddl.errors import BddlError
from sim.bddl.model import (
    PREDICATE_ARITY,
    And,
    Atom,
    BddlProblem,
    DroppedRegion,
    Formula,
    Instance,
    InstanceKind,
    Not,
    Or,
    Predicate,
    Rect,
    Region,
    atoms_of,
)
from sim.bddl.sexpr import SExpr, SList, Symbol, parse_sexpr

SECTIONS = (":domain", ":language", ":regions", ":fixtures", ":objects", ":obj_of_interest", ":init", ":goal")
"""The sections a LIBERO problem has, besides `(problem NAME)`."""
OPTIONAL_SECTIONS = (":requirements", ":scene_properties")
"""Sections LIBERO accepts and this reader keeps by name only (they change nothing it maps)."""
REQUIRED_SECTIONS = (":language", ":fixtures", ":objects", ":init", ":goal")
REGION_KEYS = (":target", ":ranges", ":yaw_rotation", ":rgba")
CONNECTIVES = ("And", "Or", "Not")
MAX_FORMULA_DEPTH = 32
_PREDICATES: dict[str, Predicate] = {p.lower(): p for p in PREDICATE_ARITY}


def load_bddl(path: str | Path) -> BddlProblem:
    """Read and parse one BDDL file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise BddlError(f"{p}: cannot read: {err.strerror or err}") from None
    except UnicodeDecodeError:
        raise BddlError(f"{p}: not a UTF-8 text file") from None
    return parse_bddl(text, str(p))


def parse_bddl(text: str, source: str = "<bddl>") -> BddlProblem:
    """Parse BDDL text; `source` names it in errors."""
    return _Reader(source).read(parse_sexpr(text, source))


def _words(node: SList, start: int, source: str, what: str) -> list[Symbol]:
    out: list[Symbol] = []
    for item in node.items[start:]:
        if not isinstance(item, Symbol):
            raise BddlError(f"{source}:{item.line}: {what}: expected a name, found the list {item.render()}")
        out.append(item)
    return out


def _number(sym: SExpr, source: str, what: str) -> float:
    if isinstance(sym, Symbol):
        try:
            value = float(sym.text)
        except ValueError:
            pass
        else:
            if math.isfinite(value):
                return value
    raise BddlError(f"{source}:{sym.line}: {what}: expected a number, found {sym.render()}")


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def err(self, node: SExpr | int, msg: str) -> BddlError:
        line = node if isinstance(node, int) else node.line
        return BddlError(f"{self.source}:{line}: {msg}")

    def read(self, root: SList) -> BddlProblem:
        if root.head != "define":
            raise self.err(root, f"a BDDL problem starts with (define ...), found {root.render(40)}")
        sections: dict[str, SList] = {}
        for node in root.items[1:]:
            if not isinstance(node, SList) or node.head is None:
                raise self.err(node, f"expected a section like (:objects ...), found {node.render(60)}")
            key = node.head
            if key not in ("problem", *SECTIONS, *OPTIONAL_SECTIONS):
                raise self.err(node, f"unknown section {key!r}; valid sections: "
                                     f"{', '.join(('problem', *SECTIONS, *OPTIONAL_SECTIONS))}")
            if key in sections:
                raise self.err(node, f"section {key!r} appears twice (first on line {sections[key].line})")
            sections[key] = node
        missing = [k for k in ("problem", *REQUIRED_SECTIONS) if k not in sections]
        if missing:
            raise self.err(root, f"missing section(s) {', '.join(missing)}")
        name = _words(sections["problem"], 1, self.source, "(problem NAME)")
        if len(name) != 1:
            raise self.err(sections["problem"], "(problem NAME) takes exactly one name")
        domain = "robosuite"
        if ":domain" in sections:
            d = _words(sections[":domain"], 1, self.source, "(:domain NAME)")
            if [s.text for s in d] != ["robosuite"]:
                raise self.err(sections[":domain"], f"unknown domain {sections[':domain'].render()}; "
                                                    f"LIBERO problems use (:domain robosuite)")
        language = " ".join(s.text for s in _words(sections[":language"], 1, self.source, "(:language ...)"))
        if not language:
            raise self.err(sections[":language"], "(:language ...) is empty: the task needs an instruction")
        fixtures = self.typed_list(sections[":fixtures"], "fixture")
        objects = self.typed_list(sections[":objects"], "object")
        seen: dict[str, Instance] = {}
        for inst in fixtures + objects:
            if inst.name in seen:
                raise self.err(sections[":objects"], f"instance {inst.name!r} is declared twice")
            seen[inst.name] = inst
        regions = self.regions(sections[":regions"]) if ":regions" in sections else ()
        interest = tuple(s.text for s in _words(sections[":obj_of_interest"], 1, self.source, "(:obj_of_interest ...)")) \
            if ":obj_of_interest" in sections else ()
        init = tuple(self.atom(node) for node in sections[":init"].items[1:])
        goal_node = sections[":goal"]
        if len(goal_node.items) != 2:
            raise self.err(goal_node, "(:goal ...) takes exactly one formula, e.g. (And (On a b))")
        goal = self.formula(goal_node.items[1])
        kept, dropped = self.resolve_regions(regions, seen, init, goal, interest)
        problem = BddlProblem(
            source=self.source, problem_name=name[0].text, domain=domain, language=language, regions=kept,
            fixtures=fixtures, objects=objects, obj_of_interest=interest, init=init, goal=goal,
            dropped_regions=dropped, extra_sections=tuple(k for k in OPTIONAL_SECTIONS if k in sections))
        self.check_references(problem, sections)
        return problem

    def typed_list(self, node: SList, kind: InstanceKind) -> tuple[Instance, ...]:
        """`a b - type c - type2`: every name needs a type (LIBERO files into a category `object`
        otherwise, which names no model)."""
        words = _words(node, 1, self.source, f"({node.head} ...)")
        out: list[Instance] = []
        pending: list[Symbol] = []
        i = 0
        while i < len(words):
            w = words[i]
            if w.text == "-":
                if i + 1 >= len(words):
                    raise self.err(w, f"({node.head} ...): '-' at the end, expected a type after it")
                if not pending:
                    raise self.err(w, f"({node.head} ...): '- {words[i + 1].text}' types no names")
                out.extend(Instance(p.text, words[i + 1].text, kind) for p in pending)
                pending = []
                i += 2
                continue
            pending.append(w)
            i += 1
        if pending:
            raise self.err(pending[0], f"({node.head} ...): {', '.join(p.text for p in pending)} "
                                       f"has no type; write `NAME - CATEGORY`")
        return tuple(out)

    def regions(self, node: SList) -> tuple[Region, ...]:
        out: list[Region] = []
        for item in node.items[1:]:
            if not isinstance(item, SList) or not item.items or not isinstance(item.items[0], Symbol):
                raise self.err(item, f"(:regions ...): expected (NAME (:target T) ...), found {item.render(60)}")
            out.append(self.region(item))
        names: dict[str, Region] = {}
        for r in out:
            if r.full_name in names:
                raise self.err(r.line, f"region {r.name!r} of {r.target!r} is declared twice "
                                       f"(first on line {names[r.full_name].line})")
            names[r.full_name] = r
        return tuple(out)

    def region(self, node: SList) -> Region:
        name = node.items[0]
        assert isinstance(name, Symbol)
        target: str | None = None
        ranges: list[Rect] = []
        yaw: tuple[float, float] | None = None
        extra: list[tuple[str, tuple[str, ...]]] = []
        where = f"region {name.text!r}"
        for attr in node.items[1:]:
            if not isinstance(attr, SList) or attr.head is None:
                raise self.err(attr, f"{where}: expected (:KEY ...), found {attr.render(60)}; "
                                     f"valid keys: {', '.join(REGION_KEYS)}")
            key = attr.head
            if key == ":target":
                t = _words(attr, 1, self.source, f"{where} (:target NAME)")
                if len(t) != 1:
                    raise self.err(attr, f"{where}: (:target NAME) takes exactly one name")
                target = t[0].text
            elif key == ":ranges":
                ranges.extend(self.rects(attr, where))
            elif key == ":yaw_rotation":
                yaw = self.yaw(attr, where)
            elif key == ":rgba":
                extra.append((key, tuple(s.text for s in _words(attr, 1, self.source, f"{where} (:rgba ...)"))))
            else:
                raise self.err(attr, f"{where}: unknown key {key!r}; valid keys: {', '.join(REGION_KEYS)}")
        if target is None:
            raise self.err(node, f"{where}: no (:target NAME)")
        return Region(name.text, target, tuple(ranges), yaw, tuple(extra), node.line)

    def rects(self, attr: SList, where: str) -> list[Rect]:
        if len(attr.items) != 2 or not isinstance(attr.items[1], SList):
            raise self.err(attr, f"{where}: (:ranges ((x0 y0 x1 y1) ...)) expected, found {attr.render(60)}")
        out: list[Rect] = []
        for rect in attr.items[1].items:
            if not isinstance(rect, SList) or len(rect.items) != 4:
                raise self.err(rect, f"{where}: a range is 4 numbers (x0 y0 x1 y1), found {rect.render(60)}")
            x0, y0, x1, y1 = (_number(v, self.source, f"{where} range") for v in rect.items)
            if x1 < x0 or y1 < y0:
                raise self.err(rect, f"{where}: range {rect.render()} has x1 < x0 or y1 < y0")
            out.append(Rect(x0, y0, x1, y1))
        if not out:
            raise self.err(attr, f"{where}: (:ranges ()) holds no rectangle")
        return out

    def yaw(self, attr: SList, where: str) -> tuple[float, float]:
        if len(attr.items) != 2 or not isinstance(attr.items[1], SList) or len(attr.items[1].items) != 1:
            raise self.err(attr, f"{where}: (:yaw_rotation ((lo hi))) expected, found {attr.render(60)}")
        pair = attr.items[1].items[0]
        if not isinstance(pair, SList) or len(pair.items) != 2:
            raise self.err(attr, f"{where}: a yaw range is 2 numbers in radians (lo hi), found {pair.render(60)}")
        lo, hi = (_number(v, self.source, f"{where} yaw") for v in pair.items)
        return (lo, hi)

    def formula(self, node: SExpr, depth: int = 0) -> Formula:
        if depth > MAX_FORMULA_DEPTH:
            raise self.err(node, f"the goal nests deeper than {MAX_FORMULA_DEPTH} levels")
        if not isinstance(node, SList) or node.head is None:
            raise self.err(node, f"expected a formula like (And (On a b)), found {node.render(60)}")
        head = node.head.lower()
        if head == "and" or head == "or":
            if len(node.items) < 2:
                raise self.err(node, f"({node.head}) needs at least one formula")
            items = tuple(self.formula(i, depth + 1) for i in node.items[1:])
            return And(items) if head == "and" else Or(items)
        if head == "not":
            if len(node.items) != 2:
                raise self.err(node, "(Not ...) takes exactly one formula")
            return Not(self.formula(node.items[1], depth + 1))
        return self.atom(node)

    def atom(self, node: SExpr) -> Atom:
        if not isinstance(node, SList) or node.head is None:
            raise self.err(node, f"expected an atom like (On a b), found {node.render(60)}")
        pred = _PREDICATES.get(node.head.lower())
        if pred is None:
            raise self.err(node, f"unknown predicate {node.head!r} in {node.render(60)}; valid: "
                                 f"{', '.join(PREDICATE_ARITY)} (and {', '.join(CONNECTIVES)} in a goal)")
        args = tuple(s.text for s in _words(node, 1, self.source, f"({node.head} ...)"))
        if len(args) != PREDICATE_ARITY[pred]:
            raise self.err(node, f"{pred} takes {PREDICATE_ARITY[pred]} argument(s), found {len(args)} "
                                 f"in {node.render(60)}")
        return Atom(pred, args, node.line)

    def resolve_regions(self, regions: tuple[Region, ...], instances: dict[str, Instance], init: tuple[Atom, ...],
                        goal: Formula, interest: tuple[str, ...]) -> tuple[tuple[Region, ...], tuple[DroppedRegion, ...]]:
        """A region must belong to a declared fixture or object. One whose target is undeclared is
        an error when anything names it, and dropped (with the reason) when nothing does."""
        used = {a for atom in (*init, *atoms_of(goal)) for a in atom.args} | set(interest)
        kept: list[Region] = []
        dropped: list[DroppedRegion] = []
        for r in regions:
            if r.target in instances:
                kept.append(r)
            elif r.full_name in used:
                raise self.err(r.line, f"region {r.name!r} refers to unknown fixture or object {r.target!r} "
                                       f"(and {r.full_name!r} is used); declared: {', '.join(sorted(instances))}")
            else:
                dropped.append(DroppedRegion(r, f"its target {r.target!r} is not declared and nothing refers to it"))
        return tuple(kept), tuple(dropped)

    def check_references(self, problem: BddlProblem, sections: dict[str, SList]) -> None:
        names = {i.name for i in problem.instances} | {r.full_name for r in problem.regions}
        for section, atoms in ((":init", problem.init), (":goal", problem.goal_atoms)):
            for atom in atoms:
                for arg in atom.args:
                    if arg not in names:
                        raise self.err(atom.line or sections[section], f"{section}: {atom.render()} names "
                                       f"{arg!r}, which is no declared instance or region; valid: "
                                       f"{', '.join(sorted(names))}")
        for name in problem.obj_of_interest:
            if name not in names:
                raise self.err(sections[":obj_of_interest"], f"(:obj_of_interest ...) names {name!r}, which is "
                                                            f"no declared instance or region")


def parse_goal(text: str, source: str = "<goal>") -> Formula:
    """One goal formula on its own, e.g. LIBERO-PRO's new goals: `(And (Open wooden_cabinet_1_top_region))`."""
    return _Reader(source).formula(parse_sexpr(text, source))


def with_goal(problem: BddlProblem, goal: str | Formula, obj_of_interest: tuple[str, ...] | None = None,
              source: str | None = None) -> BddlProblem:
    """The same scene with another goal (LIBERO-PRO's `task` condition); the goal's names are
    checked against the problem's instances and regions, as a file's are."""
    src = source or f"{problem.source} (new goal)"
    formula = parse_goal(goal, src) if isinstance(goal, str) else goal
    names = {i.name for i in problem.instances} | {r.full_name for r in problem.regions}
    interest = problem.obj_of_interest if obj_of_interest is None else tuple(obj_of_interest)
    for atom in atoms_of(formula):
        for arg in atom.args:
            if arg not in names:
                raise BddlError(f"{src}: {atom.render()} names {arg!r}, which is no declared instance or region "
                                f"of {problem.source}; valid: {', '.join(sorted(names))}")
    for name in interest:
        if name not in names:
            raise BddlError(f"{src}: obj_of_interest names {name!r}, which is no declared instance or region")
    return replace(problem, goal=formula, obj_of_interest=interest)
