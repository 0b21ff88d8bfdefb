"""Docs that cannot rot: the CLI reference is the parsers' own --help, every relative link of the
pages leads to a file, and every repository path they name in backticks exists."""

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parents[1]


def pages() -> list[Path]:
    """README.md, BENCHMARKS.md and every page under docs/."""
    top = [ROOT / name for name in ("README.md", "BENCHMARKS.md") if (ROOT / name).exists()]
    return top + sorted((ROOT / "docs").rglob("*.md"))


PAGES = pages()
PAGE_IDS = [str(p.relative_to(ROOT)) for p in PAGES]


# ---------------------------------------------------------------- the CLI reference


def test_cli_reference_is_the_parsers_help():
    from gaitopt.cli.reference import REGENERATE, reference_markdown

    page = ROOT / "docs" / "cli.md"
    expected = reference_markdown()
    assert page.exists(), f"docs/cli.md is missing: generate it with `{REGENERATE}`"
    assert page.read_text() == expected, (
        f"docs/cli.md differs from the parsers' --help: regenerate it with `{REGENERATE}`")


def test_cli_reference_names_an_options_value_once_on_every_python():
    """Python 3.13's argparse prints `-o, --out DIR` where 3.11 prints `-o DIR, --out DIR`; gaitopt's
    formatter prints the first on both, so docs/cli.md (and `--help`) read the same on either."""
    import re

    from gaitopt.cli.reference import reference_markdown

    page = reference_markdown()
    assert "  -o, --out DIR  " in page and "  -o, --output FILE  " in page
    assert not re.search(r"^  -\w [A-Z][A-Z_.]*, --", page, re.MULTILINE)


def test_cli_reference_does_not_depend_on_the_terminal(monkeypatch):
    from gaitopt.cli.reference import reference_markdown

    monkeypatch.setenv("COLUMNS", "40")
    narrow = reference_markdown()
    monkeypatch.setenv("COLUMNS", "250")
    assert reference_markdown() == narrow


def test_cli_reference_has_a_section_with_the_help_of_every_command():
    from gaitopt.cli.main import build_parser
    from gaitopt.cli.reference import REGENERATE, reference_markdown, subcommands

    text = reference_markdown()
    assert text.splitlines()[0].startswith("<!--") and REGENERATE in text.splitlines()[0]
    commands = subcommands(build_parser())
    assert {"model", "walk", "optimize", "verify", "export"} <= set(commands)
    for name in commands:
        assert f"\n## gaitopt {name}\n\n```text\nusage: gaitopt {name} " in text, name


# ---------------------------------------------------------------- links and paths

FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.S | re.M)
INLINE_CODE = re.compile(r"(`+)(.+?)\1", re.S)
HTML_COMMENT = re.compile(r"<!--.*?-->", re.S)
#: [text](target "title") and ![alt](target); the text may hold one level of brackets (a badge's image).
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+[\"'(][^)]*)?\)")
REFERENCE = re.compile(r"^[ ]{0,3}\[[^\]]+\]:[ \t]+<?([^\s>]+)>?(?:[ \t].*)?$", re.M)
HTML_LINK = re.compile(r"<(?:a|img|source)\b[^>]*?\b(?:href|src)\s*=\s*[\"']([^\"']+)[\"']", re.I)
SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def _prose(text: str) -> str:
    """The page without its code blocks, inline code and comments (a link there is not a link)."""
    text = HTML_COMMENT.sub("", FENCE.sub("", text))
    return INLINE_CODE.sub("", text)


def relative_links(text: str) -> list[str]:
    """The targets of the page's relative links and images, anchors and queries stripped; web, mail
    and other scheme links and same-page anchors left out."""
    prose = _prose(text)
    targets = LINK.findall(prose) + REFERENCE.findall(prose) + HTML_LINK.findall(prose)
    found = []
    for target in targets:
        if SCHEME.match(target) or target.startswith(("#", "//")):
            continue
        path = unquote(target.split("#", 1)[0].split("?", 1)[0])
        if path:
            found.append(path)
    return found


def link_resolves(page: Path, target: str) -> bool:
    """Whether `target`, relative to `page` (or to the repository root when it starts with /), exists."""
    base = ROOT if target.startswith("/") else page.parent
    return (base / target.lstrip("/")).exists()


@pytest.mark.parametrize("page", PAGES, ids=PAGE_IDS)
def test_every_relative_link_leads_to_a_file(page):
    broken = [t for t in relative_links(page.read_text()) if not link_resolves(page, t)]
    where = page.relative_to(ROOT)
    assert not broken, f"{where}: {len(broken)} broken link(s):\n" + "\n".join(f"  {where}: {t}" for t in broken)


#: A token in backticks is a repository path when it starts with one of these, or is one of TOP_FILES.
REPO_PREFIXES = ("src/", "benchmarks/", "docs/", "tests/", "configs/", ".ci/")
TOP_FILES = {"Makefile", "pyproject.toml", "requirements.lock", "README.md", "BENCHMARKS.md", "LICENSE",
             "CHANGELOG.md", "CONTRIBUTING.md", "setup.py", "setup.cfg", "tox.ini", "MANIFEST.in", "Dockerfile",
             ".gitignore"}
#: Real names in capitals (not placeholders like RUN_DIR, DIR, FILE).
CAPITAL_NAMES = {"README", "BENCHMARKS", "LICENSE", "CHANGELOG", "CONTRIBUTING", "MANIFEST"}
PLACEHOLDER = re.compile(r"(?<![A-Za-z0-9])[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)*(?![a-z0-9])")
WILDCARD = re.compile(r"[*?\[\]{}<>$%]|\.\.\.|…")
LOCATION = re.compile(r"(::[\w.\[\]-]*|:\d+(?:[-:]\d+)?)$")


def _is_placeholder(token: str) -> bool:
    """Whether the token holds a placeholder in capitals (RUN_DIR, DIR, FILE, N), real names like README.md aside."""
    words = PLACEHOLDER.findall(token)
    return any(w not in CAPITAL_NAMES for w in words if len(w) > 1 or w in ("N", "X"))


def named_repo_paths(text: str) -> list[str]:
    """The repository paths the page names in inline code (`src/...`, `benchmarks/x.py:12`, `Makefile`),
    location suffixes (:line, ::name) stripped; placeholders and wildcards left out. Code blocks are
    commands and their output, not references, and are left out too."""
    found = []
    for _, code in INLINE_CODE.findall(HTML_COMMENT.sub("", FENCE.sub("", text))):
        for token in code.split():
            token = token.strip("'\"()[],;")
            if "=" in token:  # --out=runs/x, PYTHONPATH=src: the value is the path
                token = token.split("=", 1)[1].strip("'\"")
            token = token.rstrip(".,;:")
            if not (token.startswith(REPO_PREFIXES) or LOCATION.sub("", token) in TOP_FILES):
                continue
            if WILDCARD.search(token) or _is_placeholder(token):
                continue
            path = LOCATION.sub("", token)
            if path and path not in found:
                found.append(path)
    return found


@pytest.mark.parametrize("page", PAGES, ids=PAGE_IDS)
def test_every_repository_path_named_in_backticks_exists(page):
    missing = [p for p in named_repo_paths(page.read_text()) if not (ROOT / p).exists()]
    where = page.relative_to(ROOT)
    assert not missing, (f"{where}: {len(missing)} repository path(s) in backticks that do not exist:\n"
                         + "\n".join(f"  {where}: {p}" for p in missing))


def test_the_link_and_path_finders_read_what_they_should():
    """The finders themselves, on a page made up for them (no false positives on output paths)."""
    page = "\n".join([
        "See [the CLI](docs/cli.md#gaitopt-walk), ![a figure](docs/fronts-walking.png \"title\"),",
        "[web](https://example.com/x.md), [mail](mailto:a@b.c), [here](#usage), [min - max]:", "",
        "| a | b |", "[ref]: docs/model.md 'title'",
        '<img src="docs/gaitopt.png" width="300"> and [a <b>b</b>](docs/a%20b.md?plain=1).',
        "`runs/demo/best.json` `gaitopt optimize --out runs/demo` `servo.toml` `best.json` `DIR/verify.json`",
        "`src/gaitopt/cli/main.py:122` `tests/test_cli.py::test_model_json` `--config=configs/example.toml`",
        "`benchmarks/results/*.json` `docs/RUN_DIR/x.md` `src/gaitopt/<name>.py` `Makefile` `README.md`",
        "`python benchmarks/sim_speed.py --quick`, and `.ci/run`.",
        "```sh", "gaitopt walk --params src/never/checked.json  # [not a link](nowhere.md)", "```",
        "`[code](not-a-link.md)`",
    ])
    assert sorted(relative_links(page)) == ["docs/a b.md", "docs/cli.md", "docs/fronts-walking.png", "docs/gaitopt.png",
                                            "docs/model.md"]
    assert named_repo_paths(page) == ["src/gaitopt/cli/main.py", "tests/test_cli.py", "configs/example.toml",
                                      "Makefile", "README.md", "benchmarks/sim_speed.py", ".ci/run"]
