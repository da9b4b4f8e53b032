"""The layout's guard-rails: the import contracts of ``.importlinter`` hold (pipelines/
pure science, its stages layered in pipeline order on core, assets/storage/ without Dagster,
pipelines.synthetic only for the CLI, the demo and the tests, no import cycles), each known break they ignore says which edge it is, the type check's
baseline (scripts/typecheck.py, run by make lint, not here) only shrinks, every package
``__init__`` is a docstring that names its modules, every name is imported from the module that
defines it, and no module is over 700 code lines."""

from __future__ import annotations

import ast
import configparser
import importlib.util
import io
import re
import subprocess
import sys
import tokenize
from collections import Counter
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("pipelines", "assets", "cyclebench")
SOURCES = (*PACKAGES, "tests", "benchmarks", "scripts")
MAX_CODE_LINES = 700


def test_import_contracts_are_kept() -> None:
    lint_imports = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run(
        [str(lint_imports), "--no-cache", "--no-logo"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-8000:] + done.stderr[-4000:]
    assert "0 broken" in done.stdout


STAGE_LAYERS = [
    "synthetic | report",
    "measurement",
    "exhaust",
    "combustion",
    "bench",
    "cycle",
    "core",
]
"""The stages of pipelines/, top to bottom (``|``: independent, neither imports the other)."""


def test_the_stages_are_layered_in_pipeline_order_over_core() -> None:
    """The ``pipelines-layers`` contract: every package of pipelines/ in a layer (exhaustive),
    in pipeline order on core, with no exemption."""
    config = configparser.ConfigParser()
    config.read(REPO / ".importlinter")
    contract = config["importlinter:contract:pipelines-layers"]
    assert contract["type"] == "layers"
    assert contract["containers"].split() == ["pipelines"]
    assert contract.getboolean("exhaustive")
    assert "ignore_imports" not in contract
    assert [line.strip() for line in contract["layers"].strip().splitlines()] == STAGE_LAYERS
    packages = {p.parent.name for p in (REPO / "pipelines").glob("*/__init__.py")}
    modules = {p.stem for p in (REPO / "pipelines").glob("*.py")} - {"__init__"}
    assert modules == set(), f"modules at the root of pipelines/, in no stage: {sorted(modules)}"
    assert packages == {name for layer in STAGE_LAYERS for name in layer.split(" | ")}


def test_the_stage_layers_catch_an_upward_import_inside_a_function(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same layers over a toy tree: core importing exhaust inside a function, and the
    synthetic bench importing the report, are both found (grimp, as lint-imports counts them)."""
    import grimp

    root = tmp_path / "toy"
    for name in ("", *(n for layer in STAGE_LAYERS for n in layer.split(" | "))):
        (root / name).mkdir(parents=True, exist_ok=True)
        (root / name / "__init__.py").write_text("")
    (root / "core" / "m.py").write_text("def f():\n    from toy.exhaust import m\n    return m\n")
    (root / "exhaust" / "m.py").write_text("from toy.core import m as core_m\n")
    (root / "synthetic" / "m.py").write_text("from toy.report import m\n")
    (root / "report" / "m.py").write_text("from toy.measurement import m\n")
    (root / "measurement" / "m.py").write_text("from toy.exhaust import m\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    graph = grimp.build_graph("toy", cache_dir=None)
    layers = [grimp.Layer(*layer.split(" | ")) for layer in STAGE_LAYERS]
    found = graph.find_illegal_dependencies_for_layers(layers=layers, containers={"toy"})
    edges = {(d.importer, d.imported) for d in found}
    assert edges == {("toy.core", "toy.exhaust"), ("toy.synthetic", "toy.report")}


def test_every_ignored_import_names_its_edge_in_a_comment() -> None:
    text = (REPO / ".importlinter").read_text()
    config = configparser.ConfigParser(comment_prefixes=("#",), inline_comment_prefixes=None)
    config.read_string(text)
    contracts = [s for s in config.sections() if s.startswith("importlinter:contract:")]
    assert len(contracts) >= 6
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if "->" in line and not line.lstrip().startswith("#"):
            assert lines[i - 1].lstrip().startswith("#"), f"{line.strip()}: no comment above it"


def _typecheck_module():
    spec = importlib.util.spec_from_file_location("typecheck", REPO / "scripts" / "typecheck.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_type_check_baseline_is_in_its_own_format() -> None:
    typecheck = _typecheck_module()
    baseline = typecheck.read_baseline()
    assert baseline and all(n > 0 for n in baseline.values())
    assert typecheck.format_baseline(baseline) == typecheck.BASELINE.read_text()


def test_type_check_fails_on_more_errors_and_on_a_baseline_left_too_large() -> None:
    compare = _typecheck_module().compare
    baseline = Counter({"pipelines/a.py": 2, "pipelines/b.py": 1})
    assert compare(baseline, Counter(baseline)) == ([], [])
    assert compare(baseline, Counter({"pipelines/a.py": 2, "pipelines/b.py": 1, "c.py": 1})) == (
        ["c.py: 0 -> 1"],
        [],
    )
    assert compare(baseline, Counter({"pipelines/a.py": 1})) == (
        [],
        ["pipelines/a.py: 2 -> 1", "pipelines/b.py: 1 -> 0"],
    )


# --- package faces and imports ----------------------------------------------------------------


def _python_files(*tops: str) -> list[Path]:
    skip = {".venv", ".bootstrap", "__pycache__"}
    return sorted(p for top in tops for p in (REPO / top).rglob("*.py") if not skip & set(p.parts))


def _face_problems(init: Path, text: str) -> list[str]:
    """What is wrong with a package's ``__init__``: anything beside its docstring, or a module
    or subpackage of the package that the docstring does not name."""
    body = ast.parse(text).body
    if not body or not (
        isinstance(body[0], ast.Expr)
        and isinstance(body[0].value, ast.Constant)
        and isinstance(body[0].value.value, str)
    ):
        return [f"{init}: no docstring"]
    problems = [f"{init}:{node.lineno}: code beside the docstring" for node in body[1:]]
    doc = body[0].value.value
    for child in sorted(init.parent.iterdir()):
        name = child.stem if child.suffix == ".py" else child.name
        is_module = child.suffix == ".py" and child.name != "__init__.py"
        if (is_module or (child / "__init__.py").is_file()) and not re.search(
            rf"(?<![\w]){re.escape(name)}(?![\w])", doc
        ):
            problems.append(f"{init}: the docstring does not name {name}")
    return problems


def _defined_at_top(tree: ast.Module) -> set[str]:
    names: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                names.add(node.name)
            elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign | ast.For):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for target in targets:
                    names.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
            if isinstance(node, ast.If | ast.Try | ast.For | ast.While | ast.With):
                for block in ("body", "orelse", "finalbody"):
                    visit(getattr(node, block, []) or [])
                for handler in getattr(node, "handlers", []) or []:
                    visit(handler.body)

    visit(tree.body)
    return names


def _import_problems(path: Path, tree: ast.Module, root: Path = REPO) -> list[str]:
    """Imports of a ``pipelines`` name from anywhere but the module that defines it: from a
    package's ``__init__`` (a submodule is fine), or from a module that imports it itself."""
    problems = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or node.level or not node.module:
            continue
        if node.module.split(".")[0] != "pipelines":
            continue
        base = root.joinpath(*node.module.split("."))
        source = base / "__init__.py" if base.is_dir() else base.with_suffix(".py")
        if not source.is_file():
            problems.append(f"{path}:{node.lineno}: no module {node.module}")
            continue
        defined = _defined_at_top(ast.parse(source.read_text()))
        for alias in node.names:
            submodule = base / f"{alias.name}.py", base / alias.name / "__init__.py"
            if base.is_dir() and any(p.is_file() for p in submodule):
                continue
            if alias.name not in defined:
                problems.append(
                    f"{path}:{node.lineno}: {alias.name} is not defined in {node.module}"
                )
    return problems


def test_every_package_init_is_a_docstring_that_names_its_modules() -> None:
    inits = [p for p in _python_files(*PACKAGES) if p.name == "__init__.py"]
    assert len(inits) >= 13
    problems = [q for p in inits for q in _face_problems(p.relative_to(REPO), p.read_text())]
    assert not problems, "\n".join(problems)
    assert not (REPO / "pipelines" / "_exports.py").exists()


def test_every_name_is_imported_from_the_module_that_defines_it() -> None:
    problems = []
    for path in _python_files(*SOURCES):
        problems += _import_problems(path.relative_to(REPO), ast.parse(path.read_text()))
    assert not problems, "\n".join(problems)


def test_the_face_and_import_rules_catch_a_break(tmp_path: Path) -> None:
    package = tmp_path / "pipelines" / "stage"
    package.mkdir(parents=True)
    (package / "model.py").write_text("from pipelines.core.units import PA_PER_BAR\nX = 1\n")
    face = '"""The stage.\n\n- ``model``: X.\n"""\n'
    assert _face_problems(package / "__init__.py", face) == []
    assert _face_problems(package / "__init__.py", '"""The stage."""\n') == [
        f"{package / '__init__.py'}: the docstring does not name model"
    ]
    assert len(_face_problems(package / "__init__.py", face + "from .model import X\n")) == 1
    (package / "__init__.py").write_text(face)

    def problems(line: str) -> list[str]:
        return _import_problems(Path("t.py"), ast.parse(line), tmp_path)

    assert problems("from pipelines.stage import model\nfrom pipelines.stage.model import X") == []
    assert len(problems("from pipelines.stage import X")) == 1  # from the package face
    assert len(problems("from pipelines.stage.model import PA_PER_BAR")) == 1  # re-imported
    assert len(problems("from pipelines.stage.gone import X")) == 1


def _code_lines(text: str) -> int:
    """Lines with code: not blank, not only a comment, not part of a docstring."""
    tree = ast.parse(text)
    docstrings: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            first = node.body[0] if node.body else None
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                docstrings.update(range(first.lineno, (first.end_lineno or first.lineno) + 1))
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT}
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type not in skip and tok.type != tokenize.ENDMARKER:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return len(lines - docstrings)


def test_no_module_is_over_700_code_lines() -> None:
    assert _code_lines('"""Doc\nstring."""\n\n# note\nx = 1  # one\ny = (\n    2\n)\n') == 4
    sizes = {p.relative_to(REPO): _code_lines(p.read_text()) for p in _python_files(*SOURCES)}
    over = {str(p): n for p, n in sizes.items() if n > MAX_CODE_LINES}
    assert not over, over
