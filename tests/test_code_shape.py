"""Shape of the code: no function of the package or of a job script is over 80 lines."""

import ast

from conftest import REPO

MAX_LINES = 80


def test_no_function_is_over_80_lines():
    long = []
    for root in ("src", "workflow/scripts"):
        for path in sorted((REPO / root).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    lines = node.end_lineno - node.lineno + 1
                    if lines > MAX_LINES:
                        long.append(f"{path.relative_to(REPO)}:{node.lineno} {node.name} ({lines} lines)")
    assert not long, "split these functions:\n" + "\n".join(long)
