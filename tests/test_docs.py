"""The Markdown a newcomer reads stays readable and true to the repository.

- No Markdown file holds a control character other than newline and tab: text written through a
  non-raw Python string turns ``\\f`` and ``\\v`` of LaTeX into form feed and vertical tab, and
  ``\\frac`` then renders as "rac".
- No Markdown file names an issue number, or points outside the repository.
- No .py, .sql or .toml file of the code folders, nor the top-level configuration, names an
  issue number (its comments and docstrings are read as the docs are).
- Every math span of docs/method.md has balanced braces, paired ``\\left``/``\\right`` and
  ``\\begin``/``\\end``, and no LaTeX command that lost its backslash.
- README.md stays short (at most 200 lines), links only to files of the repository, and names the
  assets, the SQL questions and the paths that exist; the docs' links resolve inside the
  repository; docs/operations.md lists every environment variable; CHANGELOG.md is newest first.
"""

from __future__ import annotations

import json
import re
import subprocess
from datetime import date
from pathlib import Path

import pytest

from assets.environment import VARIABLES

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
METHOD = REPO / "docs" / "method.md"
CHANGELOG = REPO / "CHANGELOG.md"

# control characters other than \t (0x09) and \n (0x0a); \r is one too (no CRLF files)
CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1[ \t]*$", re.S | re.M)
CODE_SPAN = re.compile(r"`([^`\n]+)`")
# LaTeX commands of the method's math that render as text when their backslash is lost (or eaten:
# "\f" + "rac", "\v" + "arphi"); a name is flagged when no backslash stands right before it
COMMANDS = ("frac", "dfrac", "varphi", "varepsilon", "mathrm", "lambda", "gamma", "Delta", "oint")
BARE_COMMAND = re.compile(r"(?<![\\A-Za-z])(?:" + "|".join(COMMANDS) + r"|rac|arphi)(?![A-Za-z])")
# where a path in README or the current docs may name no file: placeholders and generated output
PLACEHOLDERS = ("<", "*", "{", "NAME", "DIR", "FILE")
TOP_FOLDERS = ("docs/", "pipelines/", "assets/", "sql/", "benchmarks/", "scripts/", "tests/")
TOP_FOLDERS += ("cyclebench/", ".ci/")
# the folders (sql/ is a link to assets/storage/sql/) and files whose source and configuration name
# no issue number
SOURCE_FOLDERS = ("assets", "pipelines", "cyclebench", "tests", "benchmarks", "scripts")
SOURCE_SUFFIXES = ("py", "sql", "toml")
TOP_CONFIGURATION = ("pyproject.toml", "Makefile", ".importlinter", ".pre-commit-config.yaml")
# dated records: they name files as they were when the figure or the change was taken
DATED = ("CHANGELOG.md", "docs/benchmarks.md")


def markdown_files() -> list[Path]:
    """Every Markdown file of the repository (git's list; without git, the tree without the
    generated warehouse and landing folders, the environments and hidden folders)."""
    try:
        done = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", "*.md"],
            cwd=REPO,
            capture_output=True,
            check=True,
            timeout=60,
        )
        files = [REPO / name for name in done.stdout.decode().split("\0") if name]
    except (OSError, subprocess.SubprocessError):
        files = [path for path in REPO.rglob("*.md") if not _generated_or_hidden(path)]
    files = sorted(path for path in files if path.is_file())
    assert {README, METHOD, CHANGELOG} <= set(files)
    return files


def source_files() -> list[Path]:
    """The .py, .sql and .toml files of the code folders and the top-level configuration files
    (git's list; without git, the same folders' files on disk but generated and hidden ones)."""
    patterns = [f"{folder}/*.{ext}" for folder in SOURCE_FOLDERS for ext in SOURCE_SUFFIXES]
    listed = ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", "--"]
    try:
        done = subprocess.run(
            [*listed, *patterns], cwd=REPO, capture_output=True, check=True, timeout=60
        )
        files = [REPO / name for name in done.stdout.decode().split("\0") if name]
    except (OSError, subprocess.SubprocessError):
        files = [
            path
            for folder in SOURCE_FOLDERS
            for ext in SOURCE_SUFFIXES
            for path in (REPO / folder).rglob(f"*.{ext}")
            if not _generated_or_hidden(path)
        ]
    files += [REPO / name for name in TOP_CONFIGURATION]
    files = sorted({path for path in files if path.is_file()})
    sql = REPO / "assets" / "storage" / "sql" / "measurements.sql"
    assert {Path(__file__).resolve(), sql} <= set(files)
    return files


def _generated_or_hidden(path: Path) -> bool:
    parts = path.relative_to(REPO).parts
    if any(part.startswith(".") or part in {"landing", "__pycache__"} for part in parts):
        return True
    return parts[0] == "warehouse" and len(parts) > 2  # warehouse/README.md is in git


def without_code(text: str) -> str:
    """The text with fenced code blocks and inline code spans blanked (they hold no math)."""
    text = FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    return CODE_SPAN.sub("``", text)


def math_spans(text: str) -> list[str]:
    """The ``$$...$$`` display spans and the ``$...$`` inline spans of a Markdown text. An inline
    span stays within its paragraph; a paragraph with an odd number of single dollars fails."""
    text = without_code(text)
    display = re.findall(r"\$\$(.+?)\$\$", text, flags=re.S)
    text = re.sub(r"\$\$(.+?)\$\$", " ", text, flags=re.S)
    inline: list[str] = []
    for paragraph in re.split(r"\n[ \t]*\n", text):
        unescaped = re.sub(r"\\\$", "", paragraph)
        assert unescaped.count("$") % 2 == 0, f"a $ without its pair in: {paragraph[:200]!r}"
        inline += re.findall(r"\$([^$]+)\$", unescaped)
    return display + inline


def math_problems(span: str) -> list[str]:
    """What is wrong with one math span: unbalanced braces, unpaired \\left/\\right or
    \\begin/\\end, a command without its backslash."""
    problems = []
    depth = 0
    for token in re.findall(r"\\\\|\\[{}]|[{}]", span):
        if token in ("{", "}"):
            depth += 1 if token == "{" else -1
            if depth < 0:
                problems.append("a } closes nothing")
                break
    if depth > 0:
        problems.append(f"{depth} {{ not closed")
    lefts, rights = (len(re.findall(rf"\\{word}(?![A-Za-z])", span)) for word in ("left", "right"))
    if lefts != rights:
        problems.append("\\left and \\right do not pair")
    environments: list[str] = []
    for kind, name in re.findall(r"\\(begin|end)\{(\w+\*?)\}", span):
        if kind == "begin":
            environments.append(name)
        elif not environments or environments.pop() != name:
            environments.append("?")
            break
    if environments:
        problems.append("\\begin and \\end do not pair")
    problems += [f"'{m.group(0)}' without its backslash" for m in BARE_COMMAND.finditer(span)]
    return problems


def links(path: Path) -> list[str]:
    """The targets of the Markdown links and images of a file, outside code."""
    return LINK.findall(without_code(path.read_text(encoding="utf-8")))


def is_url(target: str) -> bool:
    return re.match(r"[a-z][a-z0-9+.-]*:", target) is not None


# ------------------------------------------------------------------------------ every Markdown file


def test_no_markdown_file_holds_a_control_character() -> None:
    found = []
    for path in markdown_files():
        for number, line in enumerate(path.read_text(encoding="utf-8").split("\n"), start=1):
            for match in CONTROL.finditer(line):
                found.append(
                    f"{path.relative_to(REPO)}:{number}: {match.group(0)!r} in {line[:80]!r}"
                )
    assert not found, "\n".join(found)


def test_no_markdown_file_names_an_issue_number() -> None:
    """The docs say what a change is, not which ticket asked for it ("issue N", "#N")."""
    issue = re.compile(r"\bissues?[ -]?\d+|(?<![\w&/])#\d+\b", re.I)
    found = [
        f"{path.relative_to(REPO)}:{number}: {match.group(0)}"
        for path in markdown_files()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        for match in issue.finditer(line)
    ]
    assert not found, "\n".join(found)


def test_no_source_file_names_an_issue_number() -> None:
    """Comments, docstrings, SQL view descriptions and configuration say what a thing is, not which
    ticket asked for it ("issue N", "issue N §M", "(#N)"): every .py, .sql and .toml file of the
    code folders (sql/ is assets/storage/sql/) and the top-level configuration files."""
    # a quote before "#" is a colour in a string literal ("#999"), not a ticket
    issue = re.compile(r"\bissues?[ -]?\d+|(?<![\w&/\"'])#\d+\b", re.I)
    found = [
        f"{path.relative_to(REPO)}:{number}: {match.group(0)}"
        for path in source_files()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        for match in issue.finditer(line)
    ]
    assert not found, "\n".join(found)


def test_relative_links_of_the_docs_resolve_inside_the_repository() -> None:
    broken = []
    for path in markdown_files():
        for target in links(path):
            if is_url(target) or target.startswith("#"):
                continue
            file = (path.parent / target.split("#")[0]).resolve()
            where = f"{path.relative_to(REPO)}: {target}"
            if not file.is_relative_to(REPO):
                broken.append(f"{where} points outside the repository")
            elif not file.exists():
                broken.append(f"{where} names no file")
    assert not broken, "\n".join(broken)


def test_no_doc_points_outside_the_repository() -> None:
    found = [
        f"{path.relative_to(REPO)}:{number}"
        for path in markdown_files()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        if "../shared" in line
    ]
    assert not found, "\n".join(found)


def test_paths_named_by_the_current_docs_exist() -> None:
    """A repository path in a code span of README.md or docs/*.md names a file or folder that is
    there (the dated records, CHANGELOG.md and docs/benchmarks.md, keep the names of their day)."""
    missing = []
    for path in markdown_files():
        name = path.relative_to(REPO).as_posix()
        if name in DATED or not (name == "README.md" or name.startswith("docs/")):
            continue
        text = FENCE.sub("", path.read_text(encoding="utf-8"))
        for span in CODE_SPAN.findall(text):
            for token in re.split(r"[\s,;()]+", span):
                token = token.split("::")[0].rstrip(".:")
                if token.startswith(TOP_FOLDERS) and not any(p in token for p in PLACEHOLDERS):
                    if not (REPO / token).exists():
                        missing.append(f"{name}: {token}")
    assert not missing, "\n".join(sorted(set(missing)))


# ------------------------------------------------------------------------------ docs/method.md


def test_the_method_has_math_and_every_span_is_well_formed() -> None:
    spans = math_spans(METHOD.read_text(encoding="utf-8"))
    assert len(spans) > 100
    assert any(r"\frac{\mathrm{d}Q_f}{\mathrm{d}\varphi}" in span for span in spans)
    bad = [f"{problems}: ${span[:120]}$" for span in spans if (problems := math_problems(span))]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    ("span", "problem"),
    [
        ("\\frac{a}{b", "1 { not closed"),
        ("\\frac{a}}{b}", "a } closes nothing"),
        ("\\left( x \\Big)", "\\left and \\right do not pair"),
        ("\\begin{aligned} x \\end{cases}", "\\begin and \\end do not pair"),
        ("\\begin{cases} x", "\\begin and \\end do not pair"),
        ("\x0crac{\\mathrm{d}p}{\\mathrm{d}\x0barphi}", "'rac' without its backslash"),
        ("\x0crac{\\mathrm{d}p}{\\mathrm{d}\x0barphi}", "'arphi' without its backslash"),
        ("mathrm{d}Q", "'mathrm' without its backslash"),
    ],
)
def test_the_math_check_finds_each_kind_of_damage(span: str, problem: str) -> None:
    assert problem in math_problems(span)


def test_sound_math_passes_the_check() -> None:
    assert math_problems(r"\begin{a}x\end{a}\begin{b}\left(y\right)\end{b}") == []
    assert (
        math_problems(r"\frac{c_v}{R}\Big(V\frac{\mathrm{d}p}{\mathrm{d}\varphi}\Big) + \{x\}")
        == []
    )
    assert math_spans("a $x$ and `$HOME` and\n\n$$\\oint p\\,\\mathrm{d}V$$ b") == [
        "\\oint p\\,\\mathrm{d}V",
        "x",
    ]


# ------------------------------------------------------------------------------ README.md


def test_the_readme_is_short() -> None:
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines: move detail into docs/"


def test_the_readme_links_only_to_files_of_the_repository() -> None:
    targets = links(README)
    assert len(targets) >= 8  # the docs a newcomer reads on
    for target in targets:
        assert not is_url(target), f"{target}: README links to files of the repository only"
        file = (REPO / target.split("#")[0]).resolve()
        assert file.is_relative_to(REPO) and file.exists(), target
    assert "../" not in README.read_text(encoding="utf-8")
    for doc in sorted((REPO / "docs").glob("*.md")):
        assert f"docs/{doc.name}" in targets, f"README does not point to docs/{doc.name}"


def test_the_readme_names_every_asset_and_every_sql_question() -> None:
    snapshot = json.loads((REPO / "tests/assets/snapshots/definitions.json").read_text())
    text = README.read_text(encoding="utf-8")
    rows = text.split("\n| asset | grain | what it is |\n", 1)[1].split("\n\n", 1)[0]
    table = {m.group(1) for m in re.finditer(r"^\| `(\w+)` \|", rows, flags=re.M)}
    assert set(snapshot["assets"]) <= table, set(snapshot["assets"]) - table
    assert table <= set(snapshot["assets"]), table - set(snapshot["assets"])
    questions = sorted(path.stem for path in (REPO / "sql").glob("*.sql"))
    assert len(questions) >= 10
    assert [q for q in questions if f"`{q}`" not in text] == []
    for job in snapshot["jobs"]:
        assert f"`{job}`" in text


# ------------------------------------------------------------------------------ the other docs


def test_operations_lists_every_environment_variable() -> None:
    text = (REPO / "docs" / "operations.md").read_text(encoding="utf-8")
    assert [name for name in VARIABLES if f"`{name}`" not in text] == []


def test_the_changelog_is_newest_first() -> None:
    text = CHANGELOG.read_text(encoding="utf-8")
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    assert headings[0] == "[Unreleased]"
    dates = [date.fromisoformat(re.search(r"\d{4}-\d{2}-\d{2}", h).group(0)) for h in headings[1:]]
    assert len(dates) >= 3 and dates == sorted(dates, reverse=True)
    assert "used to read `./landing`" in text  # the behaviour changes the README once carried
