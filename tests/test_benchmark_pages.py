"""The results pages say what the committed rows say.

BENCHMARKS.md's "Which design space holds" and "Which optimizer on the default?" sections and
docs/benchmarks/spaces.md are written by benchmarks/spaces_section.py and benchmarks/methods_section.py
from the rows under benchmarks/results/. Remade here from the same rows (nothing walks), each must be on
its page as it is: a figure edited by hand, or a piece committed without re-running its script, fails.
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import methods_section  # noqa: E402
import spaces_section  # noqa: E402


def test_which_design_space_holds_is_remade_from_its_rows():
    rows = spaces_section.load_rows()
    assert spaces_section.wrap(spaces_section.section(rows)) in spaces_section.BENCHMARKS.read_text()


def test_every_seed_page_is_remade_from_its_rows():
    rows = spaces_section.load_rows()
    assert spaces_section.wrap(spaces_section.per_seed_page(rows)) == spaces_section.PER_SEED.read_text()


def test_which_optimizer_on_the_default_is_remade_from_its_rows():
    by_method = methods_section.load_method_rows()
    assert "sao" in by_method
    assert methods_section.wrap(methods_section.section(by_method)) in methods_section.BENCHMARKS.read_text()


def test_the_pages_would_show_a_changed_row():
    """The check above can fail: one row's held share changed changes the section."""
    rows = spaces_section.load_rows()
    before = spaces_section.wrap(spaces_section.section(rows))
    default = next(r for r in rows if r["config"] == spaces_section.DEFAULT_CONFIG)
    default["verified_feasible_rate"] = 0.99
    assert spaces_section.wrap(spaces_section.section(rows)) != before
