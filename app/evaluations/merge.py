"""A QRS agent from a participant's QR and QS files: both functions, their helpers, and every
name the two files both define differently renamed in the QS file, with a record of it.

The files are merged as syntax trees: top-level statements of the QR file, then those of the
QS file that the QR file does not already have (identical imports and helpers are kept once).
A renamed name is renamed everywhere in the QS file (parameters and locals of that name too,
which keeps its meaning). A clash the merge cannot resolve safely (a ``global`` statement, a
star import or a keyword argument touching a clashing name, or names looked up by string) is
reported with the lines involved, and no
file is made.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field

REQUIRED = {"QR": "shaping", "QS": "similar"}
SUFFIX = "_qs"
BY_STRING = {"globals", "locals", "vars", "getattr", "eval", "exec", "__import__"}


@dataclass(frozen=True)
class Clash:
    """A clash the merge could not resolve: the name and the lines of both files involved."""

    name: str
    reason: str
    qr_lines: list[int]
    qs_lines: list[int]

    def describe(self) -> str:
        """The clash in a researcher's words."""
        return (
            f"{self.name!r}: {self.reason} (QR file lines {', '.join(map(str, self.qr_lines)) or 'none'}; "
            f"QS file lines {', '.join(map(str, self.qs_lines)) or 'none'})"
        )


@dataclass(frozen=True)
class Merged:
    """The QRS file, what was renamed in the QS file, and what was kept once."""

    source: str
    renamed: dict[str, str] = field(default_factory=dict)
    shared: list[str] = field(default_factory=list)


class MergeError(ValueError):
    """The two files cannot be merged automatically; ``clashes`` says where."""

    def __init__(self, message: str, clashes: list[Clash] | None = None) -> None:
        super().__init__(message)
        self.clashes = clashes or []


def merge_qrs(qr_source: str, qs_source: str) -> Merged:
    """One QRS file from the QR and QS files, or MergeError naming what stands in the way."""
    qr, qs = parsed(qr_source, "QR"), parsed(qs_source, "QS")
    for tree, condition in ((qr, "QR"), (qs, "QS")):
        if REQUIRED[condition] not in top_level_names(tree):
            raise MergeError(f"the {condition} file defines no {REQUIRED[condition]}()")
    qr_defs, qs_defs = definitions(qr), definitions(qs)
    shared = sorted(name for name in qr_defs.keys() & qs_defs.keys() if same(qr_defs[name], qs_defs[name]))
    clashing = sorted(name for name in qr_defs.keys() & qs_defs.keys() if name not in shared)
    if "similar" in clashing or "shaping" in clashing:
        name = "similar" if "similar" in clashing else "shaping"
        raise MergeError(
            f"both files define {name}() differently",
            [Clash(name, "both files define it", lines_of(qr_defs[name]), lines_of(qs_defs[name]))],
        )
    problems = unresolvable(qr, qs, clashing)
    if problems:
        raise MergeError("the two files cannot be merged automatically", problems)
    renamed = {name: fresh_name(name, qr_defs.keys() | qs_defs.keys()) for name in clashing}
    qs = Renamer(renamed).visit(qs)
    kept = [node for node in qs.body if not duplicate_of(node, qr, shared)]
    module = ast.Module(body=[*docstring_free(qr.body), *docstring_free(kept)], type_ignores=[])
    header = "# QRS: the participant's QR file, then their QS file (merged by the platform).\n"
    if renamed:
        header += "# Renamed in the QS part: " + ", ".join(f"{a} -> {b}" for a, b in renamed.items()) + "\n"
    return Merged(header + ast.unparse(ast.fix_missing_locations(module)) + "\n", renamed, shared)


def parsed(source: str, condition: str) -> ast.Module:
    """The file's syntax tree, or MergeError saying which file does not parse."""
    try:
        return ast.parse(source)
    except SyntaxError as error:
        raise MergeError(f"the {condition} file does not parse: line {error.lineno}: {error.msg}") from None


def top_level_names(tree: ast.Module) -> set[str]:
    """The names the module's top-level statements bind."""
    return set(definitions(tree))


def definitions(tree: ast.Module) -> dict[str, list[ast.stmt]]:
    """Each top-level name with the statements binding it."""
    found: dict[str, list[ast.stmt]] = {}
    for node in tree.body:
        for name in bound_names(node):
            found.setdefault(name, []).append(node)
    return found


def bound_names(node: ast.stmt) -> list[str]:
    """The names a top-level statement binds."""
    if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        return [node.name]
    if isinstance(node, ast.Import | ast.ImportFrom):
        return [(alias.asname or alias.name).split(".")[0] for alias in node.names if alias.name != "*"]
    targets: list[ast.expr] = []
    if isinstance(node, ast.Assign):
        targets = list(node.targets)
    elif isinstance(node, ast.AnnAssign | ast.AugAssign):
        targets = [node.target]
    return [n.id for target in targets for n in ast.walk(target) if isinstance(n, ast.Name)]


def same(first: list[ast.stmt], second: list[ast.stmt]) -> bool:
    """Whether two names' definitions are the same code."""
    return [ast.dump(node) for node in first] == [ast.dump(node) for node in second]


def lines_of(nodes: list[ast.stmt]) -> list[int]:
    """The first lines of the statements."""
    return [node.lineno for node in nodes]


def unresolvable(qr: ast.Module, qs: ast.Module, clashing: list[str]) -> list[Clash]:
    """Clashes a rename cannot fix: star imports, ``global`` of a clashing name, lookups by string."""
    problems = []
    for tree, label in ((qr, "QR"), (qs, "QS")):
        for node in ast.walk(tree):
            lines = [getattr(node, "lineno", 0)]
            where = (lines, []) if label == "QR" else ([], lines)
            if (
                isinstance(node, ast.ImportFrom)
                and any(alias.name == "*" for alias in node.names)
                and clashing
            ):
                problems.append(
                    Clash("*", f"a star import in the {label} file hides which names it binds", *where)
                )
            elif isinstance(node, ast.Global | ast.Nonlocal):
                for name in set(node.names) & set(clashing):
                    problems.append(Clash(name, f"the {label} file rebinds it with global", *where))
            elif isinstance(node, ast.keyword) and node.arg in clashing:
                lines = [getattr(node.value, "lineno", 0)]
                where = (lines, []) if label == "QR" else ([], lines)
                problems.append(Clash(node.arg, f"the {label} file passes it as a keyword argument", *where))
            elif (
                clashing
                and isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in BY_STRING
            ):
                problems.append(Clash(node.func.id, f"the {label} file may look names up by string", *where))
    return problems


def fresh_name(name: str, taken: set[str]) -> str:
    """``name`` with the QS suffix, and a number if that is taken too."""
    candidate, number = f"{name}{SUFFIX}", 2
    while candidate in taken:
        candidate, number = f"{name}{SUFFIX}{number}", number + 1
    return candidate


class Renamer(ast.NodeTransformer):
    """Renames the clashing top-level names wherever the QS file uses them."""

    def __init__(self, renamed: dict[str, str]) -> None:
        self.renamed = renamed

    def visit_Name(self, node: ast.Name) -> ast.Name:
        node.id = self.renamed.get(node.id, node.id)
        return node

    def visit_arg(self, node: ast.arg) -> ast.arg:
        node.arg = self.renamed.get(node.arg, node.arg)
        self.generic_visit(node)
        return node

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.FunctionDef:
        node.name = self.renamed.get(node.name, node.name)
        self.generic_visit(node)
        return node

    def visit_ClassDef(self, node: ast.ClassDef) -> ast.ClassDef:
        node.name = self.renamed.get(node.name, node.name)
        self.generic_visit(node)
        return node

    def visit_alias(self, node: ast.alias) -> ast.alias:
        bound = (node.asname or node.name).split(".")[0]
        if bound in self.renamed and "." not in node.name:
            node.asname = self.renamed[bound]
        return node


def duplicate_of(node: ast.stmt, qr: ast.Module, shared: list[str]) -> bool:
    """Whether a QS statement is already in the QR file (an identical import or helper)."""
    dumped = ast.dump(node)
    if any(ast.dump(other) == dumped for other in qr.body):
        return True
    names = bound_names(node)
    return bool(names) and all(name in shared for name in names)


def docstring_free(body: list[ast.stmt]) -> list[ast.stmt]:
    """The statements without a leading module docstring (each file's own, now misplaced)."""
    first = body[0] if body else None
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        return body[1:]
    return body
