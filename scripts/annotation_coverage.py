"""Count the functions of a package whose signature is fully annotated.

A function counts as fully annotated when every parameter (positional, keyword-only, ``*args``,
``**kwargs``) has an annotation and so does its return; the first parameter of a method
(``self``, ``cls``) is exempt, as mypy infers it, except on a ``@staticmethod``. Every ``def`` and
``async def`` is counted, nested ones included; lambdas are not.

    python scripts/annotation_coverage.py            # rths/
    python scripts/annotation_coverage.py DIR -v     # DIR, listing the functions that are not
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path


def _is_static(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    return any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in fn.decorator_list)


def _fully_annotated(fn: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> bool:
    a = fn.args
    params = [*a.posonlyargs, *a.args, *a.kwonlyargs]
    if method and not _is_static(fn) and (a.posonlyargs or a.args):
        params = params[1:]
    params += [p for p in (a.vararg, a.kwarg) if p is not None]
    return fn.returns is not None and all(p.annotation is not None for p in params)


def functions(path: Path) -> list[tuple[str, int, bool]]:
    """(qualified name, line, fully annotated) of every function in one file."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, prefix: str, in_class: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                found.append((name, child.lineno, _fully_annotated(child, in_class)))
                visit(child, name + ".", False)
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.", True)
            else:
                visit(child, prefix, in_class)

    visit(tree, "", False)
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", default="rths", help="package folder (default: rths)")
    parser.add_argument("-v", "--verbose", action="store_true", help="list the functions not fully annotated")
    args = parser.parse_args(argv)
    total = annotated = 0
    for path in sorted(Path(args.root).rglob("*.py")):
        if "__pycache__" in path.parts:  # numba's generated loops (rths/blocks/kernels/__pycache__/)
            continue
        for name, line, full in functions(path):
            total += 1
            annotated += full
            if args.verbose and not full:
                print(f"{path}:{line}: {name}")
    share = 100.0 * annotated / total if total else 100.0
    print(f"{args.root}: {annotated} of {total} functions fully annotated ({share:.1f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
