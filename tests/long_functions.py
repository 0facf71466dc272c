"""Functions of the backend longer than a reader can hold at once, counted from the AST.

    python -m tests.long_functions [--limit 80] [--root backend/ddfs]

A function's length is its ``def`` line to its last line (``end_lineno - lineno + 1``; the
decorators and the lines of nested functions included, a nested function also counted on its
own). Each long function is listed with its length and whether its docstring gives a reason to
stay whole: a paragraph that starts ``Long because`` (how the team marks the few that read
better in one piece, e.g. a compiled loop that numba must see whole). A script, not a test:
it reports the count the code-health goal is measured by (at most 5, each with its reason).
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

REASON = "Long because"


def long_functions(root: Path, limit: int) -> list[tuple[int, str, str, bool]]:
    """``(length, "path:line", qualified name, has a reason)`` of every function over ``limit``
    lines under ``root``, longest first."""
    found = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        stack: list[tuple[ast.AST, str]] = [(tree, "")]
        while stack:
            node, prefix = stack.pop()
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    name = f"{prefix}{child.name}"
                    if not isinstance(child, ast.ClassDef):
                        length = child.end_lineno - child.lineno + 1
                        if length > limit:
                            doc = ast.get_docstring(child) or ""
                            has_reason = any(p.strip().startswith(REASON) for p in doc.split("\n\n"))
                            found.append((length, f"{path.relative_to(root.parent)}:{child.lineno}", name, has_reason))
                    stack.append((child, name + "."))
                else:
                    stack.append((child, prefix))
    return sorted(found, key=lambda f: (-f[0], f[1]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--limit", type=int, default=80)
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1] / "backend" / "ddfs")
    args = parser.parse_args(argv)
    found = long_functions(args.root, args.limit)
    for length, where, name, has_reason in found:
        print(f"{length:4d}  {where:55s} {name}{'' if has_reason else '  (no reason in its docstring)'}")
    print(f"{len(found)} functions over {args.limit} lines, {sum(not f[3] for f in found)} without a reason")
    return 0


if __name__ == "__main__":
    sys.exit(main())
