#!/usr/bin/env python3
"""Size limits of the project's Python code (`make lint`): no function over MAX_FUNCTION lines, no
module over MAX_MODULE lines (ruff has no rule for either). Prints each breach; exits 1 if any."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

MAX_FUNCTION = 60
MAX_MODULE = 400
ROOT = Path(__file__).resolve().parents[1]


def python_files() -> list[Path]:
    listed = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "*.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    return [ROOT / name for name in listed if (ROOT / name).is_file()]


def breaches(path: Path) -> list[str]:
    text = path.read_text()
    found, name = [], path.relative_to(ROOT)
    lines = len(text.splitlines())
    if lines > MAX_MODULE:
        found.append(f"{name}: {lines} lines (at most {MAX_MODULE})")
    for node in ast.walk(ast.parse(text, str(path))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            length = node.end_lineno - node.lineno + 1
            if length > MAX_FUNCTION:
                found.append(
                    f"{name}:{node.lineno}: {node.name} has {length} lines "
                    f"(at most {MAX_FUNCTION})"
                )
    return found


def main() -> int:
    found = [breach for path in python_files() for breach in breaches(path)]
    for breach in found:
        print(breach)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
