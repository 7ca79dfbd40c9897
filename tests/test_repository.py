"""The repository as a user's clone has it: a README that is a landing page, links that lead
somewhere inside the project, and no pointer to a file the clone does not have."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Folders that are not the project's own files (a venv, caches, build output).
SKIP = {".git", ".venv", "build", "__pycache__", ".pytest_cache", ".ruff_cache", "out", "scene"}
TEXT = (".md", ".py", ".toml", ".cpp", ".h", ".sdc", ".lpf", ".cfg", ".txt")


def project_files(suffixes):
    for path in sorted(ROOT.rglob("*")):
        parts = path.relative_to(ROOT).parts
        if (path.is_file() and path.suffix in suffixes and not any(p in SKIP for p in parts)
                and not any(p.endswith(".egg-info") for p in parts)):
            yield path
    yield from (ROOT / ".ci").glob("*")


def anchors(markdown):
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    found = set()
    for heading in re.findall(r"^#{1,6} (.+)$", markdown, re.MULTILINE):
        found.add(re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-"))
    return found


def test_readme_is_a_landing_page():
    text = (ROOT / "README.md").read_text()
    assert len(text) <= 12_000, len(text)
    # .ci/run reads the test command from the line after the marker and the fence.
    lines = text.splitlines()
    at = lines.index("<!-- test-command -->")
    assert lines[at + 1] == "```sh" and "pytest" in lines[at + 2]


@pytest.mark.parametrize("page", [p.relative_to(ROOT) for p in project_files((".md",))],
                         ids=str)
def test_every_link_leads_inside_the_project(page):
    text = (ROOT / page).read_text()
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target):           # an address outside: not checked here
            continue
        path, _, anchor = target.partition("#")
        resolved = ((ROOT / page).parent / path).resolve() if path else ROOT / page
        assert resolved.exists(), f"{page}: {target} leads nowhere"
        assert ROOT in resolved.parents or resolved == ROOT, f"{page}: {target} leaves the project"
        if anchor:
            assert resolved.suffix == ".md", f"{page}: {target}"
            assert anchor in anchors(resolved.read_text()), f"{page}: no heading for {target}"


def test_nothing_points_outside_the_repository():
    # A clone has no design brief and no folder beside it; the issue tracker is not the docs.
    outside = re.compile(r"DESIGN\.md|\.\./shared|shared/(seed|data)")
    issue = re.compile(r"(?i)\bissues? #?\d+\b|\b[\w.-]+/[\w.-]+#\d+(?![\w-])")
    for path in project_files(TEXT):
        if path == Path(__file__):
            continue
        text = path.read_text(errors="replace")
        for pattern in (outside, issue):
            match = pattern.search(text)
            assert match is None, f"{path.relative_to(ROOT)}: {match.group(0)!r}"


#: The sizes a newcomer can read: no module of the package longer, no function longer.
MODULE_LINES, FUNCTION_LINES, SIM_TOP_MODULES = 650, 200, 12


def test_modules_and_functions_stay_readable():
    import ast

    too_long = []
    for package in ("hdl", "sim"):
        for path in sorted((ROOT / package).rglob("*.py")):
            text = path.read_text()
            name = path.relative_to(ROOT)
            if text.count("\n") > MODULE_LINES:
                too_long.append(f"{name}: {text.count(chr(10))} lines")
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    lines = node.end_lineno - node.lineno + 1
                    if lines > FUNCTION_LINES:
                        too_long.append(f"{name}: {node.name} is {lines} lines")
    assert too_long == []
    assert len(list((ROOT / "sim").glob("*.py"))) <= SIM_TOP_MODULES
